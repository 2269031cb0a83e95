"""Compiled signed-distance kernels on packed shapes (the narrow phase of elcaps).

Kind codes: 0 sphere, 1 capsule, 2 ellipsoid, 3 elliptical capsule; packed parameters ``(16,)``
``[center(3), rotation row-major(9), a, b, c, half_length]`` in one common (world) frame.

Methods per unordered pair (the order of the arguments is free; outputs are swapped back):

==========================  ===============================================================
sphere–sphere               closed form
sphere–capsule              closed form (point–segment)
capsule–capsule             closed form (robust segment–segment, :mod:`.segment`)
sphere–ellipsoid            Eberly's point–ellipsoid bisection (:mod:`.ellipse`), exact inside/out
all other pairs             GJK on the support functions (:mod:`.gjk`); spheres and capsules use
                            their point/segment core and subtract the radius afterwards; EPA
                            (:mod:`.epa`) when the cores intersect
==========================  ===============================================================

Tolerances: GJK stops when its duality gap is ≤ 1e-11 m (cap 256 iterations); EPA stops when the
gap between its lower bound (face offset) and upper bound (support value) is ≤ 1e-11 m (cap 400
polytope vertices).  An EPA that ends without that certificate returns its upper bound of the depth (a
signed distance never above the true one).

Numba's on-disk cache keys each function on its own file only: after a change to a callee in
another file (``epa.py``, ``segment.py``), delete the ``__pycache__/*.nbi``/``*.nbc`` files, or the
cached callers keep the old code.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...kernel_memory import stack_empty_1d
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
from .ellipse import closest_point_ellipsoid
from .epa import epa
from .gjk import gjk, gjk_overlap
from .newton import axis_start, newton_distance, newton_flat_caps, separation_bound
from .paper import paper_details
from .segment import any_perpendicular, axis_segment, point_segment_param, segment_segment_params
from .support import ShapeData, support_of

SPHERE, CAPSULE, ELLIPSOID, ELLIPTICAL_CAPSULE = 0, 1, 2, 3


@njit(cache=True, error_model="numpy")
def _finish(cax, cay, caz, cbx, cby, cbz, ra, rb, fx, fy, fz, wa, wb, normal):
    """Witnesses and normal from the closest core points; (fx, fy, fz) is the fallback normal."""
    vx, vy, vz = cbx - cax, cby - cay, cbz - caz
    d = math.sqrt(vx * vx + vy * vy + vz * vz)
    if d > 1e-300 and d > 1e-15 * (ra + rb):
        nx, ny, nz = vx / d, vy / d, vz / d
    else:
        nx, ny, nz = fx, fy, fz
    normal[0], normal[1], normal[2] = nx, ny, nz
    wa[0], wa[1], wa[2] = cax + ra * nx, cay + ra * ny, caz + ra * nz
    wb[0], wb[1], wb[2] = cbx - rb * nx, cby - rb * ny, cbz - rb * nz
    return d - ra - rb


@njit(cache=True, error_model="numpy")
def _sphere_sphere(pa, pb, wa, wb, normal):
    return _finish(pa[P_CX], pa[P_CY], pa[P_CZ], pb[P_CX], pb[P_CY], pb[P_CZ], pa[P_A], pb[P_A], 0.0, 0.0, 1.0,
                   wa, wb, normal)


@njit(cache=True, error_model="numpy")
def _sphere_capsule(pa, pb, wa, wb, normal):
    qx, qy, qz, dx, dy, dz = axis_segment(pb)
    t = point_segment_param(pa[P_CX], pa[P_CY], pa[P_CZ], qx, qy, qz, dx, dy, dz)
    fx, fy, fz = any_perpendicular(pb[P_AXIS_X], pb[P_AXIS_Y], pb[P_AXIS_Z])
    return _finish(pa[P_CX], pa[P_CY], pa[P_CZ], qx + t * dx, qy + t * dy, qz + t * dz, pa[P_A], pb[P_A],
                   fx, fy, fz, wa, wb, normal)


@njit(cache=True, error_model="numpy")
def _capsule_capsule(pa, pb, wa, wb, normal):
    p0x, p0y, p0z, d1x, d1y, d1z = axis_segment(pa)
    q0x, q0y, q0z, d2x, d2y, d2z = axis_segment(pb)
    s, t = segment_segment_params(p0x, p0y, p0z, d1x, d1y, d1z, q0x, q0y, q0z, d2x, d2y, d2z)
    # fallback normal when the axes meet: the common perpendicular, else any perpendicular
    nx = pa[P_R12] * pb[P_R22] - pa[P_R22] * pb[P_R12]
    ny = pa[P_R22] * pb[P_R02] - pa[P_R02] * pb[P_R22]
    nz = pa[P_R02] * pb[P_R12] - pa[P_R12] * pb[P_R02]
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    if nn > 1e-12:
        fx, fy, fz = nx / nn, ny / nn, nz / nn
    else:
        fx, fy, fz = any_perpendicular(pa[P_AXIS_X], pa[P_AXIS_Y], pa[P_AXIS_Z])
    return _finish(p0x + s * d1x, p0y + s * d1y, p0z + s * d1z,
                   q0x + t * d2x, q0y + t * d2y, q0z + t * d2z, pa[P_A], pb[P_A], fx, fy, fz,
                   wa, wb, normal)


@njit(cache=True, error_model="numpy")
def _sphere_ellipsoid(pa, pb, wa, wb, normal):
    """Sphere A against ellipsoid B by Eberly's point–ellipsoid distance."""
    rx, ry, rz = pa[P_CX] - pb[P_CX], pa[P_CY] - pb[P_CY], pa[P_CZ] - pb[P_CZ]
    y0 = pb[P_R00] * rx + pb[P_R10] * ry + pb[P_R20] * rz
    y1 = pb[P_R01] * rx + pb[P_R11] * ry + pb[P_R21] * rz
    y2 = pb[P_R02] * rx + pb[P_R12] * ry + pb[P_R22] * rz
    a, b, c = pb[P_A], pb[P_B], pb[P_C]
    x0, x1, x2, sd = closest_point_ellipsoid(a, b, c, y0, y1, y2)
    g0, g1, g2 = x0 / (a * a), x1 / (b * b), x2 / (c * c)
    gn = math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
    g0, g1, g2 = g0 / gn, g1 / gn, g2 / gn
    # normal from A to B = minus the outward normal of B at the closest point
    nx = -(pb[P_R00] * g0 + pb[P_R01] * g1 + pb[P_R02] * g2)
    ny = -(pb[P_R10] * g0 + pb[P_R11] * g1 + pb[P_R12] * g2)
    nz = -(pb[P_R20] * g0 + pb[P_R21] * g1 + pb[P_R22] * g2)
    normal[0], normal[1], normal[2] = nx, ny, nz
    ra = pa[P_A]
    wa[0], wa[1], wa[2] = pa[P_CX] + ra * nx, pa[P_CY] + ra * ny, pa[P_CZ] + ra * nz
    wb[0] = pb[P_CX] + pb[P_R00] * x0 + pb[P_R01] * x1 + pb[P_R02] * x2
    wb[1] = pb[P_CY] + pb[P_R10] * x0 + pb[P_R11] * x1 + pb[P_R12] * x2
    wb[2] = pb[P_CZ] + pb[P_R20] * x0 + pb[P_R21] * x1 + pb[P_R22] * x2
    return sd - ra


@njit(cache=True, inline="always", error_model="numpy")
def newton_value(pa, pb):
    """Certified Newton distance of separated shapes started at their axes' closest points.

    Returns ``(ok, distance, wa (3 scalars), wb (3 scalars))``; ``ok`` False when the axes meet or
    Newton could not certify (then GJK / EPA decide). See :mod:`.newton`.
    """
    ok, nx, ny, nz, sa, act_a, sb, act_b = axis_start(pa, pb)
    if not ok:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    r = newton_distance(pa, pb, nx, ny, nz, sa, act_a, sb, act_b, bool(True), bool(False))  # noqa: UP018
    if not r[0]:
        r = newton_flat_caps(pa, pb, bool(True))  # noqa: UP018
    return r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7]


@njit(cache=True, error_model="numpy")
def _general(kind_a, pa, kind_b, pb, wa, wb, normal):
    """The certified Newton solver (:mod:`.newton`) for separated shapes and, where its depth bound
    certifies, overlapping ones; else GJK / EPA."""
    ok, d, wax, way, waz, wbx, wby, wbz = newton_value(pa, pb)
    if ok:
        wa[0], wa[1], wa[2] = wax, way, waz
        wb[0], wb[1], wb[2] = wbx, wby, wbz
        vx, vy, vz = wbx - wax, wby - way, wbz - waz
        g = math.sqrt(vx * vx + vy * vy + vz * vz)
        if g > 0.0:  # (w_B - w_A = d n: the normal from A to B, unit)
            g = g if d > 0.0 else -g
            normal[0], normal[1], normal[2] = vx / g, vy / g, vz / g
            return d
    return _gjk_epa(kind_a, pa, kind_b, pb, wa, wb, normal)


@njit(cache=True, error_model="numpy")
def _gjk_epa(kind_a, pa, kind_b, pb, wa, wb, normal):
    """GJK (separated cores) or EPA (intersecting cores) with radii of sphere/capsule cores."""
    core_a = kind_a <= CAPSULE
    core_b = kind_b <= CAPSULE
    ra = pa[P_A] if core_a else 0.0
    rb = pb[P_A] if core_b else 0.0
    inter, d, _ = gjk(pa, core_a, pb, core_b, wa, wb)
    if not inter:
        nx, ny, nz = (wb[0] - wa[0]) / d, (wb[1] - wa[1]) / d, (wb[2] - wa[2]) / d
        sd = d - ra - rb
    else:
        depth, _, _ = epa(pa, core_a, pb, core_b, wa, wb, normal)
        nx, ny, nz = normal[0], normal[1], normal[2]
        sd = -depth - ra - rb
    normal[0], normal[1], normal[2] = nx, ny, nz
    for k in range(3):
        wa[k] += ra * normal[k]
        wb[k] -= rb * normal[k]
    return sd


@njit(cache=True, error_model="numpy")
def _ordered(kind_a, pa, kind_b, pb, wa, wb, normal):
    if kind_a == SPHERE:
        if kind_b == SPHERE:
            return _sphere_sphere(pa, pb, wa, wb, normal)
        if kind_b == CAPSULE:
            return _sphere_capsule(pa, pb, wa, wb, normal)
        if kind_b == ELLIPSOID:
            return _sphere_ellipsoid(pa, pb, wa, wb, normal)
    elif kind_a == CAPSULE and kind_b == CAPSULE:
        return _capsule_capsule(pa, pb, wa, wb, normal)
    return _general(kind_a, pa, kind_b, pb, wa, wb, normal)


@njit(cache=True, error_model="numpy")
def signed_distance(kind_a, pa, kind_b, pb, wa, wb, normal):
    """Exact signed distance between two packed shapes, with witnesses and normal.

    Parameters
    ----------
    kind_a, kind_b : int
        Kind codes (0 sphere, 1 capsule, 2 ellipsoid, 3 elliptical capsule).
    pa, pb : (16,) float64
        Packed world-frame parameters.
    wa, wb : (3,) float64
        Output: witness points on the surfaces of A and B.
    normal : (3,) float64
        Output: unit normal from A towards B, ``d(distance)/d(translation of B)``;
        ``wb - wa = distance * normal``.

    Returns
    -------
    float
        Signed distance: positive separation, negative penetration depth (m).
    """
    if kind_a > kind_b:
        d = _ordered(kind_b, pb, kind_a, pa, wb, wa, normal)
        normal[0] = -normal[0]
        normal[1] = -normal[1]
        normal[2] = -normal[2]
        return d
    return _ordered(kind_a, pa, kind_b, pb, wa, wb, normal)


@njit(cache=True, inline="always", error_model="numpy")
def capsule_capsule_value(pa, pb) -> float:
    """Signed distance of two capsules (also spheres: half length 0), no witnesses."""
    p0x, p0y, p0z, d1x, d1y, d1z = axis_segment(pa)
    q0x, q0y, q0z, d2x, d2y, d2z = axis_segment(pb)
    s, t = segment_segment_params(p0x, p0y, p0z, d1x, d1y, d1z, q0x, q0y, q0z, d2x, d2y, d2z)
    ex = p0x + s * d1x - q0x - t * d2x
    ey = p0y + s * d1y - q0y - t * d2y
    ez = p0z + s * d1z - q0z - t * d2z
    return math.sqrt(ex * ex + ey * ey + ez * ez) - pa[P_A] - pb[P_A]


@njit(cache=True, error_model="numpy")
def _value_general(kind_a, ta, kind_b, tb, newton_failed=False) -> float:
    # takes tuples, not arrays: an array argument here would cost the inlined closed forms
    # ~15-40 ns per call in reference counting even when this branch is not taken
    pa = stack_empty_1d(16)  # (on the stack: no allocation, elcaps/kernel_memory.py)
    pb = stack_empty_1d(16)
    for k in range(16):
        pa[k] = ta[k]
        pb[k] = tb[k]
    wa = stack_empty_1d(3)
    wb = stack_empty_1d(3)
    n = stack_empty_1d(3)
    if newton_failed:  # what signed_distance does next for this pair (same order of arguments)
        if kind_a > kind_b:
            return _gjk_epa(kind_b, pb, kind_a, pa, wb, wa, n)
        return _gjk_epa(kind_a, pa, kind_b, pb, wa, wb, n)
    return signed_distance(kind_a, pa, kind_b, pb, wa, wb, n)


@njit(cache=True, inline="always", error_model="numpy")
def _as_tuple(p):  # every slot of the packed row, in order
    return (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12], p[13], p[14], p[15])


@njit(cache=True, inline="always", error_model="numpy")
def signed_distance_value(kind_a, pa, kind_b, pb) -> float:
    """Signed distance only (no witnesses); allocation-free and inlined for sphere/capsule pairs.

    Same value as :func:`signed_distance`. Any pair of spheres and capsules runs the segment–segment
    closed form inline (a sphere is a capsule of half length 0, handled by the degenerate-segment
    rule, which is the point–segment formula); other pairs call :func:`signed_distance` with
    scratch arrays (through tuples, so that the fast path stays free of reference counting).
    """
    if kind_a <= CAPSULE and kind_b <= CAPSULE:
        return capsule_capsule_value(pa, pb)
    return general_value(kind_a, pa, kind_b, pb)


@njit(cache=True, error_model="numpy")
def general_value(kind_a, pa, kind_b, pb) -> float:
    """Signed distance of a pair with an ellipsoid or elliptical capsule, same value as
    :func:`signed_distance`: the certified Newton solver without allocation when it succeeds
    (separated pairs), else the full :func:`signed_distance` (GJK / EPA)."""
    return general_value_bounded(kind_a, pa, kind_b, pb, np.inf)


@njit(cache=True, inline="always", error_model="numpy")
def general_value_bounded(kind_a, pa, kind_b, pb, bound) -> float:
    """:func:`general_value`, or any lower bound of it that exceeds ``bound``.

    The separation along the direction between the axes' closest points (a certified lower bound,
    :func:`.newton.separation_bound`) is returned as is when it exceeds ``bound``: callers that
    take ``min(current, value)`` with ``current <= bound`` (a link pair's minimum, a cutoff) get the
    same result as with the exact distance.
    """
    lo = min(kind_a, kind_b)
    hi = max(kind_a, kind_b)
    if not (lo == SPHERE and hi == ELLIPSOID):
        if kind_a > kind_b:
            qa, qb = pb, pa
        else:
            qa, qb = pa, pb
        ok, nx, ny, nz, sa, act_a, sb, act_b = axis_start(qa, qb)
        if ok:
            if bound < np.inf:  # (the bound costs two support evaluations: skip it when useless)
                low = separation_bound(qa, qb, nx, ny, nz)
                if low > bound:
                    return low
            r = newton_distance(qa, qb, nx, ny, nz, sa, act_a, sb, act_b, bool(True), bool(False))  # noqa: UP018
            if r[0]:
                return r[1]
            r = newton_flat_caps(qa, qb, bool(True))  # noqa: UP018
            if r[0]:
                return r[1]
            return _value_general(kind_a, _as_tuple(pa), kind_b, _as_tuple(pb), bool(True))  # noqa: UP018
    # (bool(...): one compiled specialisation, not one per literal or omitted flag)
    return _value_general(kind_a, _as_tuple(pa), kind_b, _as_tuple(pb), bool(False))  # noqa: UP018


@njit(cache=True, inline="always", error_model="numpy")
def _inside(p, x, y, z) -> bool:
    """Whether the point lies strictly inside the packed shape ``p`` (any kind)."""
    rx, ry, rz = x - p[P_CX], y - p[P_CY], z - p[P_CZ]
    y0 = (p[P_R00] * rx + p[P_R10] * ry + p[P_R20] * rz) / p[P_A]
    y1 = (p[P_R01] * rx + p[P_R11] * ry + p[P_R21] * rz) / p[P_B]
    y2 = max(abs(p[P_R02] * rx + p[P_R12] * ry + p[P_R22] * rz) - p[P_HALF], 0.0)
    if y2 > 0.0:
        if not p[P_C] > 0.0:
            return False  # (c > 0 for valid shapes; guards the division)
        y2 /= p[P_C]
    return y0 * y0 + y1 * y1 + y2 * y2 < 1.0


@njit(cache=True, error_model="numpy")
def overlap_fast(kind_a, pa, kind_b, pb) -> bool:
    """Collision decision of a pair with an ellipsoid or elliptical capsule, mostly without GJK.

    In order: a point of A's axis (closest to B's axis) strictly inside B, the converse, or their
    midpoint inside both ⇒ overlap; the separation along the axes' closest-point direction ``n`` ≥ 0
    ⇒ no overlap; B's support point along ``-n`` strictly inside A, or A's along ``n`` inside B ⇒
    overlap; a Newton iterate (:mod:`.newton`, ``apart_only``: it stops at the first) whose separation
    is positive ⇒ no overlap; a support point of Newton's last iterate strictly inside the other
    shape ⇒ overlap; otherwise :func:`overlap` (GJK with early exit).
    """
    p0x, p0y, p0z, d1x, d1y, d1z = axis_segment(pa)
    q0x, q0y, q0z, d2x, d2y, d2z = axis_segment(pb)
    s, t = segment_segment_params(p0x, p0y, p0z, d1x, d1y, d1z, q0x, q0y, q0z, d2x, d2y, d2z)
    ax, ay, az = p0x + s * d1x, p0y + s * d1y, p0z + s * d1z
    bx, by, bz = q0x + t * d2x, q0y + t * d2y, q0z + t * d2z
    if _inside(pb, ax, ay, az) or _inside(pa, bx, by, bz):
        return True
    mx, my, mz = 0.5 * (ax + bx), 0.5 * (ay + by), 0.5 * (az + bz)
    if _inside(pa, mx, my, mz) and _inside(pb, mx, my, mz):
        return True
    nx, ny, nz = bx - ax, by - ay, bz - az
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    if nn > 1e-12:
        nx, ny, nz = nx / nn, ny / nn, nz / nn
        if separation_bound(pa, pb, nx, ny, nz) >= 0.0:
            return False
        # the point of each shape deepest towards the other, strictly inside it ⇒ overlap (before Newton,
        # which an overlapping pair can only fail)
        sx, sy, sz, _h = support_of(ShapeData(pb, False), -nx, -ny, -nz, -1)
        if _inside(pa, sx, sy, sz):
            return True
        sx, sy, sz, _h = support_of(ShapeData(pa, False), nx, ny, nz, -1)
        if _inside(pb, sx, sy, sz):
            return True
        r = newton_distance(pa, pb, nx, ny, nz, 2.0 * s - 1.0, 0.0 < s < 1.0, 1.0 - 2.0 * t,
                            0.0 < t < 1.0, bool(False), bool(True))  # noqa: UP018
        if r[0]:
            return False
        # Newton's last support points: one strictly inside the other shape ⇒ overlap
        if _inside(pb, r[2], r[3], r[4]) or _inside(pa, r[5], r[6], r[7]):
            return True
    return overlap(kind_a, pa, kind_b, pb)


@njit(cache=True, error_model="numpy")
def paper_defined(kind_a, kind_b) -> bool:
    """Whether the paper's Section III defines a test for this pair of kinds (any order)."""
    lo = min(kind_a, kind_b)
    hi = max(kind_a, kind_b)
    return lo <= CAPSULE and hi >= CAPSULE


@njit(cache=True, error_model="numpy")
def paper_collide(kind_a, pa, kind_b, pb):
    """The paper's collision test (method="paper"): ``(collision, distance)``.

    Circular capsule P against circular capsule, elliptical capsule or ellipsoid Q (Section III,
    steps 1–8, critical points eqs 3–13, sphere tests eqs 14–24, ``d_m = r_p + r_q`` or ``r_p``),
    and sphere against capsule, ellipsoid or elliptical capsule (III.C). ``distance`` is the
    paper's estimate ``min(valid d_i) - d_m`` (see :mod:`elcaps.geometry.narrowphase.paper` for what is done
    where the paper is silent). Pairs the paper does not define (sphere–sphere, ellipsoid or
    elliptical capsule against ellipsoid or elliptical capsule) return the exact signed distance
    and its sign (``collision = distance < 0``).
    """
    if not paper_defined(kind_a, kind_b):
        d = signed_distance_value(kind_a, pa, kind_b, pb)
        return d < 0.0, d
    if kind_a > kind_b:
        r = paper_details(kind_b, pb, kind_a, pa)
    else:
        r = paper_details(kind_a, pa, kind_b, pb)
    return r[0], r[1]


@njit(cache=True, error_model="numpy")
def _overlap_general(kind_a, ta, kind_b, tb) -> bool:
    pa = stack_empty_1d(16)
    pb = stack_empty_1d(16)
    for k in range(16):
        pa[k] = ta[k]
        pb[k] = tb[k]
    core_a = kind_a <= CAPSULE
    core_b = kind_b <= CAPSULE
    margin = (pa[P_A] if core_a else 0.0) + (pb[P_A] if core_b else 0.0)
    return gjk_overlap(pa, core_a, pb, core_b, margin)


@njit(cache=True, inline="always", error_model="numpy")
def overlap(kind_a, pa, kind_b, pb) -> bool:
    """Collision decision ``signed distance < 0`` without computing the distance.

    Sphere/capsule pairs: the inlined closed form. Other pairs: GJK on the cores with early exit
    (:func:`.gjk.gjk_overlap`), no EPA. Equals
    ``signed_distance_value(...) < 0`` except within the GJK tolerance (1e-11 m) of contact.
    """
    if kind_a <= CAPSULE and kind_b <= CAPSULE:
        return capsule_capsule_value(pa, pb) < 0.0
    return _overlap_general(kind_a, _as_tuple(pa), kind_b, _as_tuple(pb))
