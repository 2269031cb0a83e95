"""Certified Newton solver for the distance between two separated packed shapes.

Every packed shape is the ellipsoid ``E = {R diag(a, b, c) u : |u| ≤ 1}`` swept along the segment
``center ± h z``; its support function is ``h(n) = center·n + h |z·n| + σ(n)`` with
``σ(n) = |diag(a, b, c) Rᵀ n|``. For any unit ``n`` the separation of A and B along ``n``,

    L(n) = (c_B − c_A)·n − h_A |z_A·n| − h_B |z_B·n| − σ_A(n) − σ_B(n),

is a lower bound of the signed distance, and any two points of A and B give an upper bound ``U`` of
the distance. At the optimum the witness difference ``v = w_B − w_A`` is parallel to ``n``. This
module solves that optimality system by Newton's method on the unit sphere (tangent-plane steps,
two unknowns) with an active set for the kinks ``z·n = 0`` of the segment terms (a witness in the
interior of a shape's segment: its segment parameter becomes an unknown and ``z·n = 0`` a
constraint), and returns only when the result is *certified*:

    L(n) > 0   and   U − L(n) ≤ NEWTON_TOL (1e-11 m),

the same duality-gap rule GJK uses. Otherwise (not converged within :data:`NEWTON_MAX_ITER`
iterations, or ``L`` not positive: the shapes may overlap) it reports failure and the caller runs
GJK / EPA. All scalar code: no allocation. With ``signed``, overlapping shapes are solved too
(``max L`` is minus the penetration depth) and certified by :mod:`.penetration`'s lower bound of
the depth instead of ``U``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..shapes import (
    P_A,
    P_AXIS_X,
    P_AXIS_Y,
    P_AXIS_Z,
    P_B,
    P_C,
    P_CX,
    P_CY,
    P_CZ,
    P_HALF,
    P_R00,
    P_R01,
    P_R02,
    P_R10,
    P_R11,
    P_R12,
    P_R20,
    P_R21,
    P_R22,
)
from .penetration import depth_lower_bound
from .segment import axis_segment
from .segment import segment_segment_params as _seg_params  # (the one segment–segment kernel)

NEWTON_TOL = 1e-11
NEWTON_MAX_ITER = 12
PEN_STEP = 1e-4  # last Newton step (radians) below which an overlapping pair's depth bound is tried
FLAT_CAP = 0.02  # c / min(a, b) below which an end cap counts as flat (see newton_flat_caps)


@njit(cache=True, inline="always", error_model="numpy")
def _ell(p, nx, ny, nz):
    """``(z·n, σ(n), e(n))`` with ``e = M n / σ`` the ellipsoid's support point (world, centred)."""
    l0 = p[P_R00] * nx + p[P_R10] * ny + p[P_R20] * nz
    l1 = p[P_R01] * nx + p[P_R11] * ny + p[P_R21] * nz
    l2 = p[P_R02] * nx + p[P_R12] * ny + p[P_R22] * nz
    s0 = p[P_A] * p[P_A] * l0
    s1 = p[P_B] * p[P_B] * l1
    s2 = p[P_C] * p[P_C] * l2
    sig = math.sqrt(s0 * l0 + s1 * l1 + s2 * l2)
    isig = 1.0 / sig
    ex = (p[P_R00] * s0 + p[P_R01] * s1 + p[P_R02] * s2) * isig
    ey = (p[P_R10] * s0 + p[P_R11] * s1 + p[P_R12] * s2) * isig
    ez = (p[P_R20] * s0 + p[P_R21] * s1 + p[P_R22] * s2) * isig
    return l2, sig, ex, ey, ez


@njit(cache=True, inline="always", error_model="numpy")
def _tangent_hess(p, sig, ex, ey, ez, t1x, t1y, t1z, t2x, t2y, t2z):
    """Tangent-plane entries ``(h11, h22, h12)`` of ``De = (M − e eᵀ) / σ``, ``M = R diag(r²) Rᵀ``."""
    u0 = p[P_R00] * t1x + p[P_R10] * t1y + p[P_R20] * t1z
    u1 = p[P_R01] * t1x + p[P_R11] * t1y + p[P_R21] * t1z
    u2 = p[P_R02] * t1x + p[P_R12] * t1y + p[P_R22] * t1z
    w0 = p[P_R00] * t2x + p[P_R10] * t2y + p[P_R20] * t2z
    w1 = p[P_R01] * t2x + p[P_R11] * t2y + p[P_R21] * t2z
    w2 = p[P_R02] * t2x + p[P_R12] * t2y + p[P_R22] * t2z
    a2, b2, c2 = p[P_A] * p[P_A], p[P_B] * p[P_B], p[P_C] * p[P_C]
    e1 = ex * t1x + ey * t1y + ez * t1z
    e2 = ex * t2x + ey * t2y + ez * t2z
    isig = 1.0 / sig
    h11 = (a2 * u0 * u0 + b2 * u1 * u1 + c2 * u2 * u2 - e1 * e1) * isig
    h22 = (a2 * w0 * w0 + b2 * w1 * w1 + c2 * w2 * w2 - e2 * e2) * isig
    h12 = (a2 * u0 * w0 + b2 * u1 * w1 + c2 * u2 * w2 - e1 * e2) * isig
    return h11, h22, h12


@njit(cache=True, inline="always", error_model="numpy")
def separation_bound(pa, pb, nx, ny, nz) -> float:
    """``L(n)`` for a unit ``n`` (from A towards B): a lower bound of the signed distance."""
    la, siga, _, _, _ = _ell(pa, nx, ny, nz)
    lb, sigb, _, _, _ = _ell(pb, nx, ny, nz)
    return ((pb[P_CX] - pa[P_CX]) * nx + (pb[P_CY] - pa[P_CY]) * ny + (pb[P_CZ] - pa[P_CZ]) * nz
            - pa[P_HALF] * abs(la) - pb[P_HALF] * abs(lb) - siga - sigb)


@njit(cache=True, inline="always", error_model="numpy")
def _perp(nx, ny, nz):
    if abs(nx) <= abs(ny) and abs(nx) <= abs(nz):
        px, py, pz = 0.0, -nz, ny
    elif abs(ny) <= abs(nz):
        px, py, pz = nz, 0.0, -nx
    else:
        px, py, pz = -ny, nx, 0.0
    m = 1.0 / math.sqrt(px * px + py * py + pz * pz)
    return px * m, py * m, pz * m


@njit(cache=True, inline="always", error_model="numpy")
def _apply(nx, ny, nz, sa, act_a, sb, act_b, hla, hlb, a1, a2, wa_, wb_, t1x, t1y, t1z, t2x, t2y,
           t2z):
    """State after a (possibly shortened) step from an accepted state."""
    nx += a1 * t1x + a2 * t2x
    ny += a1 * t1y + a2 * t2y
    nz += a1 * t1z + a2 * t2z
    m = 1.0 / math.sqrt(nx * nx + ny * ny + nz * nz)
    nx, ny, nz = nx * m, ny * m, nz * m
    if act_a:
        sa += wa_ / hla
        if sa > 1.0 or sa < -1.0:
            sa = 1.0 if sa > 0.0 else -1.0
            act_a = False
    if act_b:
        sb += wb_ / hlb
        if sb > 1.0 or sb < -1.0:
            sb = 1.0 if sb > 0.0 else -1.0
            act_b = False
    return nx, ny, nz, sa, act_a, sb, act_b


@njit(cache=True, error_model="numpy")
def newton_distance(pa, pb, nx, ny, nz, sa, act_a, sb, act_b, signed, apart_only):
    """Certified distance of separated shapes A, B (16,) from a start direction ``n`` (A → B).

    ``sa`` / ``sb``: start segment parameters in [−1, 1] (A's witness ``c_A + h_A s_a z_A``, B's
    ``c_B − h_B s_b z_B``), ``act_*``: whether they start as free unknowns (witness inside the
    segment). Returns ``(ok, distance, wax, way, waz, wbx, wby, wbz, iterations)``; when ``ok`` the
    witnesses lie in A and B, ``|w_B − w_A| = distance`` and ``distance − L(n) ≤ NEWTON_TOL``.
    When not ``ok`` the last support points are returned (distance 0): on overlapping shapes
    Newton moves towards the penetration witnesses, which often lie inside the other shape.

    ``apart_only`` (a collision test's question, "are they apart?"): return ``ok`` as soon as an
    iterate's ``L(n) > 0`` certifies that they are, with ``L(n)`` as the distance (a lower bound,
    not converged) and that iterate's support points. On the Talos auto fit's lead pair
    (torso_2–arm_right_2), 3,000 random configurations: where it is apart, 1.2 iterations instead of
    3.8 on average (at most 2 instead of 10).

    ``signed``: overlapping shapes too. Newton then maximises ``L`` past zero (the multiplier ``λ``
    negative), and returns ``ok`` with the signed distance ``L(n) < 0`` (a lower bound: the depth is
    never understated) and the deepest points ``w_A``, ``w_B`` when the tangent-ellipsoid bound
    (:func:`.penetration.depth_lower_bound`) is within :data:`NEWTON_TOL` of it, as EPA's rule.
    """
    dx, dy, dz = pb[P_CX] - pa[P_CX], pb[P_CY] - pa[P_CY], pb[P_CZ] - pa[P_CZ]
    hla, hlb = pa[P_HALF], pb[P_HALF]
    zax, zay, zaz = pa[P_AXIS_X], pa[P_AXIS_Y], pa[P_AXIS_Z]
    zbx, zby, zbz = pb[P_AXIS_X], pb[P_AXIS_Y], pb[P_AXIS_Z]
    if hla <= 0.0:
        act_a = False
        sa = 0.0
    if hlb <= 0.0:
        act_b = False
        sb = 0.0
    m = math.sqrt(nx * nx + ny * ny + nz * nz)
    nx, ny, nz = nx / m, ny / m, nz / m
    # accepted state (p*) and the last step, for backtracking
    pnx, pny, pnz, psa, pact_a, psb, pact_b = nx, ny, nz, sa, act_a, sb, act_b
    plow = -np.inf
    a1 = a2 = wa_ = wb_ = 0.0
    t1x = t1y = t1z = t2x = t2y = t2z = 0.0
    wax = way = waz = wbx = wby = wbz = 0.0
    last_step = np.inf
    for it in range(NEWTON_MAX_ITER):
        l2a, siga, eax, eay, eaz = _ell(pa, nx, ny, nz)
        l2b, sigb, ebx, eby, ebz = _ell(pb, nx, ny, nz)
        flip_a = False
        flip_b = False
        if not act_a and hla > 0.0:
            sg = 1.0 if l2a >= 0.0 else -1.0
            if it > 0 and sg != sa:
                act_a = True  # crossed the kink: the witness enters the segment's interior
                flip_a = True
            else:
                sa = sg
        if not act_b and hlb > 0.0:
            sg = 1.0 if l2b >= 0.0 else -1.0
            if it > 0 and sg != sb:
                act_b = True
                flip_b = True
            else:
                sb = sg
        csa = min(max(sa, -1.0), 1.0)
        csb = min(max(sb, -1.0), 1.0)
        wax = pa[P_CX] + hla * csa * zax + eax
        way = pa[P_CY] + hla * csa * zay + eay
        waz = pa[P_CZ] + hla * csa * zaz + eaz
        wbx = pb[P_CX] - hlb * csb * zbx - ebx
        wby = pb[P_CY] - hlb * csb * zby - eby
        wbz = pb[P_CZ] - hlb * csb * zbz - ebz
        vx, vy, vz = wbx - wax, wby - way, wbz - waz
        u = math.sqrt(vx * vx + vy * vy + vz * vz)
        low = nx * dx + ny * dy + nz * dz - hla * abs(l2a) - hlb * abs(l2b) - siga - sigb
        if low > 0.0 and (apart_only or u - low <= NEWTON_TOL):
            return True, low if apart_only else u, wax, way, waz, wbx, wby, wbz, it
        if signed and low < 0.0 and last_step < PEN_STEP:
            lower = depth_lower_bound(pa, pb, nx, ny, nz, csa, csb)
            if lower >= 0.0 and -low - lower <= NEWTON_TOL:
                return True, low, wax, way, waz, wbx, wby, wbz, it
        if low < plow and ((flip_a and not pact_a) or (flip_b and not pact_b)):
            # the step crossed a kink and got worse: redo it from the accepted state with that
            # kink as a constraint (its segment parameter free)
            nx, ny, nz, sa, sb = pnx, pny, pnz, psa, psb
            act_a = pact_a or flip_a
            act_b = pact_b or flip_b
            pact_a, pact_b = act_a, act_b
            plow = -np.inf
            continue
        if low < plow:  # the separation got worse: halve the step from the accepted state
            a1 *= 0.5
            a2 *= 0.5
            wa_ *= 0.5
            wb_ *= 0.5
            nx, ny, nz, sa, act_a, sb, act_b = _apply(pnx, pny, pnz, psa, pact_a, psb, pact_b, hla,
                                                      hlb, a1, a2, wa_, wb_, t1x, t1y, t1z, t2x,
                                                      t2y, t2z)
            continue
        pnx, pny, pnz, psa, pact_a, psb, pact_b, plow = nx, ny, nz, sa, act_a, sb, act_b, low
        # residual with the (unclamped) segment unknowns
        rx = dx - hla * sa * zax - hlb * sb * zbx - eax - ebx
        ry = dy - hla * sa * zay - hlb * sb * zby - eay - eby
        rz = dz - hla * sa * zaz - hlb * sb * zbz - eaz - ebz
        lam = rx * nx + ry * ny + rz * nz
        if lam <= 0.0 and it >= 2 and not signed:
            return False, 0.0, wax, way, waz, wbx, wby, wbz, it
        if not (signed and low < 0.0):
            lam = max(lam, 0.0)
        t1x, t1y, t1z = _perp(nx, ny, nz)
        t2x, t2y, t2z = ny * t1z - nz * t1y, nz * t1x - nx * t1z, nx * t1y - ny * t1x
        # tangent Hessian K = Tᵀ (De_a + De_b) T + λ I, De = (M − e eᵀ) / σ
        ha11, ha22, ha12 = _tangent_hess(pa, siga, eax, eay, eaz, t1x, t1y, t1z, t2x, t2y, t2z)
        hb11, hb22, hb12 = _tangent_hess(pb, sigb, ebx, eby, ebz, t1x, t1y, t1z, t2x, t2y, t2z)
        k11 = ha11 + hb11 + lam
        k22 = ha22 + hb22 + lam
        k12 = ha12 + hb12
        r1 = rx * t1x + ry * t1y + rz * t1z
        r2 = rx * t2x + ry * t2y + rz * t2z
        za1 = zax * t1x + zay * t1y + zaz * t1z
        za2 = zax * t2x + zay * t2y + zaz * t2z
        zb1 = zbx * t1x + zby * t1y + zbz * t1z
        zb2 = zbx * t2x + zby * t2y + zbz * t2z
        wa_ = 0.0
        wb_ = 0.0
        det_k = k11 * k22 - k12 * k12
        if lam < 0.0 and not (det_k > 0.0 and k11 > 0.0):  # far from a penetration optimum: λ = 0 ascends
            k11 -= lam
            k22 -= lam
            det_k = k11 * k22 - k12 * k12
        if det_k <= 0.0:
            return False, 0.0, wax, way, waz, wbx, wby, wbz, it
        idet = 1.0 / det_k
        ia11, ia22, ia12 = k22 * idet, k11 * idet, -k12 * idet
        both = act_a and act_b
        if both:
            dz2 = za1 * zb2 - za2 * zb1
            if abs(dz2) <= 1e-9:  # parallel axes: B's parameter stays as it is
                both = False
        if both:
            # the two kink constraints fix the tangent step; the equations give the multipliers
            a1 = (-l2a * zb2 + l2b * za2) / dz2
            a2 = (-za1 * l2b + zb1 * l2a) / dz2
            g1 = r1 - (k11 * a1 + k12 * a2)
            g2 = r2 - (k12 * a1 + k22 * a2)
            wa_ = (g1 * zb2 - g2 * zb1) / dz2
            wb_ = (za1 * g2 - za2 * g1) / dz2
        elif act_a or act_b:
            if act_a:
                c1, c2, l2 = za1, za2, l2a
            else:
                c1, c2, l2 = zb1, zb2, l2b
            kc1 = ia11 * c1 + ia12 * c2
            kc2 = ia12 * c1 + ia22 * c2
            den = c1 * kc1 + c2 * kc2
            if den <= 1e-12:
                return False, 0.0, wax, way, waz, wbx, wby, wbz, it
            kr1 = ia11 * r1 + ia12 * r2
            kr2 = ia12 * r1 + ia22 * r2
            w = (c1 * kr1 + c2 * kr2 + l2) / den
            a1 = kr1 - kc1 * w
            a2 = kr2 - kc2 * w
            if act_a:
                wa_ = w
            else:
                wb_ = w
        else:
            a1 = ia11 * r1 + ia12 * r2
            a2 = ia12 * r1 + ia22 * r2
        step = math.sqrt(a1 * a1 + a2 * a2)
        last_step = step
        if step > 0.5:  # trust region on the sphere
            f = 0.5 / step
            a1 *= f
            a2 *= f
            wa_ *= f
            wb_ *= f
        nx, ny, nz, sa, act_a, sb, act_b = _apply(nx, ny, nz, sa, act_a, sb, act_b, hla, hlb, a1, a2,
                                                  wa_, wb_, t1x, t1y, t1z, t2x, t2y, t2z)
    return False, 0.0, wax, way, waz, wbx, wby, wbz, NEWTON_MAX_ITER


@njit(cache=True, inline="always", error_model="numpy")
def axis_start(pa, pb):
    """Start of :func:`newton_distance` from the closest points of the two axis segments.

    Returns ``(ok, nx, ny, nz, sa, act_a, sb, act_b)``; ``ok`` is False when the axes meet.
    """
    p0x, p0y, p0z, d1x, d1y, d1z = axis_segment(pa)
    q0x, q0y, q0z, d2x, d2y, d2z = axis_segment(pb)
    s, t = _seg_params(p0x, p0y, p0z, d1x, d1y, d1z, q0x, q0y, q0z, d2x, d2y, d2z)
    nx = q0x + t * d2x - p0x - s * d1x
    ny = q0y + t * d2y - p0y - s * d1y
    nz = q0z + t * d2z - p0z - s * d1z
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    if not nn > 1e-12:
        return False, 0.0, 0.0, 1.0, 0.0, False, 0.0, False
    return (True, nx / nn, ny / nn, nz / nn, 2.0 * s - 1.0, 0.0 < s < 1.0, 1.0 - 2.0 * t,
            0.0 < t < 1.0)



@njit(cache=True, error_model="numpy")
def newton_flat_caps(pa, pb, signed):
    """:func:`newton_distance` started on the axis of each nearly flat-capped shape.

    An elliptical capsule whose cap height ``c`` is much smaller than ``a, b`` (the fitter makes
    such near-cylinders for box-like links) has a support function that bends within an angle of
    about ``c / a`` of its axis: when the closest point lies on the end face, the optimal direction
    is that close to the axis, and the start from the axes' closest points may not reach it
    within :data:`NEWTON_MAX_ITER` iterations. Started on the axis (pointing from A towards B),
    Newton converges. Tries A's axis, then B's; returns the first certified result, else the last
    failure (``ok`` False), in the format of :func:`newton_distance` (``signed`` as there: on a
    penetrating face contact the deepest direction is as close to the axis).
    """
    dx, dy, dz = pb[P_CX] - pa[P_CX], pb[P_CY] - pa[P_CY], pb[P_CZ] - pa[P_CZ]
    r = (False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0)
    for side in range(2):
        p = pa if side == 0 else pb
        if not (p[P_HALF] > 0.0 and p[P_C] < FLAT_CAP * min(p[P_A], p[P_B])):
            continue
        zx, zy, zz = p[P_AXIS_X], p[P_AXIS_Y], p[P_AXIS_Z]
        g = 1.0 if zx * dx + zy * dy + zz * dz >= 0.0 else -1.0
        # (bool(False), not False: a literal would compile newton_distance a second time)
        no = bool(False)  # noqa: UP018
        r = newton_distance(pa, pb, g * zx, g * zy, g * zz, 0.0, no, 0.0, no, signed, no)
        if r[0]:
            return r
    return r
