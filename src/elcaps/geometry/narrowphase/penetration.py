"""A certified lower bound of the penetration depth at an optimum of :mod:`.newton`'s direction.

For overlapping shapes the signed distance is still ``max_n L(n)`` (:func:`.newton.separation_bound`):
any unit ``n`` gives ``L(n) <= -depth``, so Newton's iterate bounds the depth from above. What EPA
adds is the other side: a set inside ``K = B - A`` that contains a ball about the origin. This module
builds one tangent to ``K`` at Newton's witness difference ``v = w_B - w_A``, so that at the optimum
the two bounds meet:

- ``K - c'`` (``c' = c_B - c_A``) is the Minkowski sum of four ellipsoids, two of them flat: ``S_A(ball)``,
  ``S_B(ball)`` with ``S = R diag(a, b, c) Rᵀ``, and the segments ``T(ball)``, ``T = h z zᵀ``. For any
  rotations ``Q_C`` the ellipsoid ``E' = {Σ_C S_C Q_C u : |u| <= 1}`` lies in that sum. Each ``Q_C`` is
  the smallest rotation taking A's support parameter ``u_A = S_A n / |S_A n|`` to the component's own
  (for a segment: the unit vector with ``z·y = s`` at the witness), so that ``c' + E'`` passes through
  ``v`` with the same supporting plane as ``K`` there.
- With ``L = Σ_C S_C Q_C``, the depth of ``c' + E'`` is ``min_{|u| = 1} |c' + L u|``, a trust-region
  problem. For any ``μ`` with ``A - μ I`` positive definite (``A = LᵀL``, ``b = Lᵀc'``),

      |c' + L u|² >= φ(μ) = μ + |c'|² - bᵀ (A - μ I)⁻¹ b   for every unit u,

  and ``φ`` reaches the depth² at the optimum's multiplier ``μ = u*ᵀ(A u* + b)``, ``u* = -u_A``.

So ``sqrt(φ(μ))`` is a certified lower bound of the depth (when the origin lies inside ``c' + E'``),
and it is within rounding of Newton's upper bound when Newton has found the deepest direction. Where
it is not (a local, not global, optimum; ``E'`` thinner than ``K`` somewhere else), the gap stays
open and the caller runs EPA. Four small arrays a call, off the separated pairs' path (Newton calls it
only on an overlapping iterate after a step below :data:`.newton.PEN_STEP`).
"""

from __future__ import annotations

import math

from numba import njit

from ...kernel_memory import stack_empty_1d, stack_empty_2d
from ..shapes import P_A, P_AXIS_X, P_AXIS_Y, P_AXIS_Z, P_B, P_C, P_CX, P_CY, P_CZ, P_HALF, P_ROT

# Smallest Cholesky pivot of A - μI, relative to trace(A), that the bound accepts. The solve is
# backward stable (an error of about 3e-16 trace(A) in A - μI), so bᵀ(A - μI)⁻¹b is off by at most
# about 3e-16 / PIVOT_FLOOR of itself: 3e-12 here, some 1e-14 m² on shapes of 0.1 m, far inside the
# 1e-11 m gap of the certificate. (At 1e-9 it could reach 1e-7 m.) The random and Talos overlaps
# certified at 1e-4 are the same as at 1e-9.
PIVOT_FLOOR = 1e-4


@njit(cache=True, inline="always", error_model="numpy")
def _ellipsoid_root(p, S):
    """``S (3, 3)``: the symmetric root ``R diag(a, b, c) Rᵀ`` of the shape's ellipsoid."""
    for i in range(3):
        for j in range(3):
            ri, rj = P_ROT + 3 * i, P_ROT + 3 * j
            S[i, j] = p[ri] * p[P_A] * p[rj] + p[ri + 1] * p[P_B] * p[rj + 1] + p[ri + 2] * p[P_C] * p[rj + 2]


@njit(cache=True, inline="always", error_model="numpy")
def _unit_image(S, nx, ny, nz):
    """``S n / |S n|`` (3 scalars): the support parameter of the ellipsoid ``S(ball)`` along ``n``."""
    u0 = S[0, 0] * nx + S[0, 1] * ny + S[0, 2] * nz
    u1 = S[1, 0] * nx + S[1, 1] * ny + S[1, 2] * nz
    u2 = S[2, 0] * nx + S[2, 1] * ny + S[2, 2] * nz
    m = 1.0 / math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    return u0 * m, u1 * m, u2 * m


@njit(cache=True, inline="always", error_model="numpy")
def _add_rotated(S, x0, x1, x2, y0, y1, y2, L) -> bool:
    """``L += S Q`` with ``Q`` the smallest rotation taking unit ``x`` to unit ``y`` (Rodrigues);
    False (``L`` unchanged) when they are more than 120° apart."""
    k0 = x1 * y2 - x2 * y1
    k1 = x2 * y0 - x0 * y2
    k2 = x0 * y1 - x1 * y0
    c = x0 * y0 + x1 * y1 + x2 * y2
    if not c > -0.5:
        return False
    f = 1.0 / (1.0 + c)
    Q = ((1.0 - (k1 * k1 + k2 * k2) * f, -k2 + k0 * k1 * f, k1 + k0 * k2 * f),
         (k2 + k0 * k1 * f, 1.0 - (k0 * k0 + k2 * k2) * f, -k0 + k1 * k2 * f),
         (-k1 + k0 * k2 * f, k0 + k1 * k2 * f, 1.0 - (k0 * k0 + k1 * k1) * f))
    for i in range(3):
        for j in range(3):
            L[i, j] += S[i, 0] * Q[0][j] + S[i, 1] * Q[1][j] + S[i, 2] * Q[2][j]
    return True


@njit(cache=True, inline="always", error_model="numpy")
def _add_segment(p, s, x0, x1, x2, S, L) -> bool:
    """``L += T Q`` for the shape's segment ``T = h z zᵀ`` (the set ``T(ball)`` is the segment), ``Q``
    taking ``x`` to the unit ``y`` with ``z·y = s`` nearest ``x``, so that ``T Q x = h s z``."""
    h = p[P_HALF]
    if not h > 0.0:
        return True
    z0, z1, z2 = p[P_AXIS_X], p[P_AXIS_Y], p[P_AXIS_Z]
    for i in range(3):
        zi = (z0, z1, z2)[i]
        S[i, 0], S[i, 1], S[i, 2] = h * zi * z0, h * zi * z1, h * zi * z2
    zx = z0 * x0 + z1 * x1 + z2 * x2
    p0, p1, p2 = x0 - zx * z0, x1 - zx * z1, x2 - zx * z2
    pp = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
    r = math.sqrt(max(1.0 - s * s, 0.0))
    if pp > 0.0:
        p0, p1, p2 = p0 / pp, p1 / pp, p2 / pp
    elif r > 0.0:
        return False
    return _add_rotated(S, x0, x1, x2, s * z0 + r * p0, s * z1 + r * p1, s * z2 + r * p2, L)


@njit(cache=True, error_model="numpy")
def depth_lower_bound(pa, pb, nx, ny, nz, sa, sb) -> float:
    """A certified lower bound of the penetration depth of packed shapes A, B (16,), or -1.0.

    ``n`` (unit, A → B): Newton's direction; ``sa``, ``sb`` in [-1, 1]: its witnesses' segment
    parameters (A's witness ``c_A + h_A s_a z_A + e_A``, B's ``c_B - h_B s_b z_B - e_B``). Returns -1.0
    when the bound does not apply (the origin not inside the tangent ellipsoid, or ``A - μI`` not
    safely positive definite); the bound is tight when ``n`` is the deepest direction.
    """
    S = stack_empty_2d(3, 3)  # (on the stack: no allocation, elcaps/kernel_memory.py)
    L = stack_empty_2d(3, 3)
    _ellipsoid_root(pa, L)  # the reference component: Q = I, parameter u_A = S_A n / |S_A n|
    u0, u1, u2 = _unit_image(L, nx, ny, nz)
    _ellipsoid_root(pb, S)
    v0, v1, v2 = _unit_image(S, nx, ny, nz)
    if not (_add_rotated(S, u0, u1, u2, v0, v1, v2, L) and _add_segment(pa, sa, u0, u1, u2, S, L)
            and _add_segment(pb, sb, u0, u1, u2, S, L)):
        return -1.0
    # E' = L(ball) lies in K - c' (K = B - A, c' = c_B - c_A), and L(-ua) = -(e_A + e_B + h_A s_a z_A + h_B s_b z_B)
    c0 = pb[P_CX] - pa[P_CX]
    c1 = pb[P_CY] - pa[P_CY]
    c2 = pb[P_CZ] - pa[P_CZ]
    # the origin strictly inside c' + E': |L⁻¹ c'| < 1 (Cramer's rule)
    det = (L[0, 0] * (L[1, 1] * L[2, 2] - L[1, 2] * L[2, 1]) - L[0, 1] * (L[1, 0] * L[2, 2] - L[1, 2] * L[2, 0])
           + L[0, 2] * (L[1, 0] * L[2, 1] - L[1, 1] * L[2, 0]))
    if det == 0.0:
        return -1.0
    y0 = (c0 * (L[1, 1] * L[2, 2] - L[1, 2] * L[2, 1]) - L[0, 1] * (c1 * L[2, 2] - L[1, 2] * c2)
          + L[0, 2] * (c1 * L[2, 1] - L[1, 1] * c2)) / det
    y1 = (L[0, 0] * (c1 * L[2, 2] - L[1, 2] * c2) - c0 * (L[1, 0] * L[2, 2] - L[1, 2] * L[2, 0])
          + L[0, 2] * (L[1, 0] * c2 - c1 * L[2, 0])) / det
    y2 = (L[0, 0] * (L[1, 1] * c2 - c1 * L[2, 1]) - L[0, 1] * (L[1, 0] * c2 - c1 * L[2, 0])
          + c0 * (L[1, 0] * L[2, 1] - L[1, 1] * L[2, 0])) / det
    if not y0 * y0 + y1 * y1 + y2 * y2 < 1.0:
        return -1.0
    # μ at u* = -u_A: (L u*)·(L u* + c')
    lu0 = -(L[0, 0] * u0 + L[0, 1] * u1 + L[0, 2] * u2)
    lu1 = -(L[1, 0] * u0 + L[1, 1] * u1 + L[1, 2] * u2)
    lu2 = -(L[2, 0] * u0 + L[2, 1] * u1 + L[2, 2] * u2)
    mu = lu0 * (lu0 + c0) + lu1 * (lu1 + c1) + lu2 * (lu2 + c2)
    # M = LᵀL - μI and b = Lᵀc'
    M = stack_empty_2d(3, 3)
    b = stack_empty_1d(3)
    for i in range(3):
        b[i] = L[0, i] * c0 + L[1, i] * c1 + L[2, i] * c2
        for j in range(3):
            M[i, j] = L[0, i] * L[0, j] + L[1, i] * L[1, j] + L[2, i] * L[2, j]
    floor = PIVOT_FLOOR * (M[0, 0] + M[1, 1] + M[2, 2])
    for i in range(3):
        M[i, i] -= mu
    # Cholesky M = G Gᵀ (lower G in M's lower triangle), every pivot safely positive
    for j in range(3):
        d = M[j, j]
        for k in range(j):
            d -= M[j, k] * M[j, k]
        if not d > floor:
            return -1.0
        g = math.sqrt(d)
        M[j, j] = g
        for i in range(j + 1, 3):
            s = M[i, j]
            for k in range(j):
                s -= M[i, k] * M[j, k]
            M[i, j] = s / g
    # bᵀ M⁻¹ b = |G⁻¹ b|²
    z0 = b[0] / M[0, 0]
    z1 = (b[1] - M[1, 0] * z0) / M[1, 1]
    z2 = (b[2] - M[2, 0] * z0 - M[2, 1] * z1) / M[2, 2]
    phi = mu + c0 * c0 + c1 * c1 + c2 * c2 - (z0 * z0 + z1 * z1 + z2 * z2)
    return math.sqrt(max(phi, 0.0))
