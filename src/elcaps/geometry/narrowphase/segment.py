"""Closest points between points and segments (compiled, allocation free).

All functions take scalars and return scalar tuples so that numba inlines them into the batched
kernels without creating arrays.

Robustness (segment–segment): the line–line parameters are computed from the cross product
``n = d1 × d2`` (``s* = ((q0 - p0) × d2)·n / |n|²``), whose error grows like ``ε/sin θ`` instead of
the ``ε/sin² θ`` of the textbook ``(b f - c e)/(a e - b²)``; the segments are treated as parallel
only when ``|n|² ≤ 1e-24 · |d1|² |d2|²`` (``sin θ ≤ 1e-12``), a threshold relative to the segment
lengths, and then the exact parallel rule (project an end point, clamp, re-project) is used. A
segment is a point when its squared length is below ``1e-30 m²``. Compared with the textbook form,
the cross products cost the checker's capsule distances about 12 % (Talos, 887 pairs, one thread:
6.0 -> 6.8 µs per configuration).
"""

from __future__ import annotations

import math

from numba import njit

from ..shapes import P_CX, P_CY, P_CZ, P_HALF, P_R02, P_R12, P_R22

PARALLEL_SIN2 = 1e-24
DEGENERATE_LEN2 = 1e-30


@njit(cache=True, inline="always", error_model="numpy")
def axis_segment(p):
    """The axis segment of a packed shape ``p`` (16,): first end point and full axis vector
    ``(p0x, p0y, p0z, dx, dy, dz)``, ``p0 = center - h z``, ``d = 2 h z``."""
    h = p[P_HALF]
    return (p[P_CX] - h * p[P_R02], p[P_CY] - h * p[P_R12], p[P_CZ] - h * p[P_R22],
            2.0 * h * p[P_R02], 2.0 * h * p[P_R12], 2.0 * h * p[P_R22])


@njit(cache=True, inline="always", error_model="numpy")
def _clamp01(x: float) -> float:
    return min(max(x, 0.0), 1.0)


@njit(cache=True, inline="always", error_model="numpy")
def point_segment_param(px, py, pz, ax, ay, az, dx, dy, dz) -> float:
    """Parameter t in [0, 1] of the point of segment ``a + t d`` closest to ``p``."""
    dd = dx * dx + dy * dy + dz * dz
    if dd <= DEGENERATE_LEN2:
        return 0.0
    return _clamp01(((px - ax) * dx + (py - ay) * dy + (pz - az) * dz) / dd)


@njit(cache=True, inline="always", error_model="numpy")
def inverse_len2(a: float) -> float:
    """``1 / a`` for a squared segment length ``a``, 0 for a point (``a <= 1e-30 m²``)."""
    return 1.0 / a if a > DEGENERATE_LEN2 else 0.0


@njit(cache=True, inline="always", error_model="numpy")
def segment_params_core(rx, ry, rz, d1x, d1y, d1z, d2x, d2y, d2z, a, e, inv_a, inv_e):
    """Closest-point parameters ``(s, t)`` given ``r = p0 - q0``, the squared lengths ``a``, ``e``
    and their inverses from :func:`inverse_len2`; branch free (selects only), so that the
    checker's loop over pairs is SIMD-vectorised. This is the one segment–segment kernel of elcaps:
    :func:`segment_segment_params` and the checker's round pairs (:mod:`elcaps.check.kernels`) both call it.

    A segment is a point when its squared length is ``<= 1e-30 m²`` (its inverse is then 0, which
    gives it the parameter 0); the segments are parallel when ``|d1 × d2|² <= 1e-24 |d1|² |d2|²``
    (then s starts at 0, and the two clamped steps give the exact parallel minimiser). Otherwise ``s`` starts at
    the lines' stationary point from cross products. Then t = clamp(t(s)), s = clamp(s(t)), an
    exact coordinate-descent step that reaches the minimiser over the unit square from the
    lines' optimum (Ericson's clamping cases, without branches).
    """
    b = d1x * d2x + d1y * d2y + d1z * d2z
    c = d1x * rx + d1y * ry + d1z * rz
    f = d2x * rx + d2y * ry + d2z * rz
    nx = d1y * d2z - d1z * d2y
    ny = d1z * d2x - d1x * d2z
    nz = d1x * d2y - d1y * d2x
    nn = nx * nx + ny * ny + nz * nz
    # s* = ((q0 - p0) x d2) . n / |n|^2  with q0 - p0 = -r
    wx = ry * d2z - rz * d2y
    wy = rz * d2x - rx * d2z
    wz = rx * d2y - ry * d2x
    ok = nn > PARALLEL_SIN2 * a * e
    s = -(wx * nx + wy * ny + wz * nz) / nn if ok else 0.0
    s = min(max(s, 0.0), 1.0)
    t = min(max((b * s + f) * inv_e, 0.0), 1.0)
    s = min(max((b * t - c) * inv_a, 0.0), 1.0)
    return s, t


@njit(cache=True, inline="always", error_model="numpy")
def segment_segment_params(p0x, p0y, p0z, d1x, d1y, d1z, q0x, q0y, q0z, d2x, d2y, d2z):
    """Parameters ``(s, t)`` in [0, 1]² of the closest points ``p0 + s d1`` and ``q0 + t d2``.

    Exact minimiser of the convex quadratic over the unit square (:func:`segment_params_core`).
    """
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    return segment_params_core(p0x - q0x, p0y - q0y, p0z - q0z, d1x, d1y, d1z, d2x, d2y, d2z,
                               a, e, inverse_len2(a), inverse_len2(e))


@njit(cache=True, error_model="numpy")
def any_perpendicular(ux, uy, uz):
    """A unit vector perpendicular to ``u`` (any non-zero ``u``; (1, 0, 0) for ``u = 0``)."""
    if abs(ux) < 0.57735:
        px, py, pz = 0.0, uz, -uy
    else:
        px, py, pz = -uz, 0.0, ux
    n = math.sqrt(px * px + py * py + pz * pz)
    if n == 0.0:
        return 1.0, 0.0, 0.0
    return px / n, py / n, pz / n
