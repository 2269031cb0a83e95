"""Cheap certificates for a pair of shapes, before any GJK (compiled, scalar, inlined).

Every shape of :mod:`elcaps.geometry.shapes` is an axis segment swept by an ellipsoid (packed
``(16,)`` form, ``P_*`` slots), so it has a closed-form support function and inside test. Three
certificates follow, each exact up to a relative 1e-9 (1e-12 for the balls) kept on the safe side:

- **bounding balls** (:func:`ball_buffer`, :func:`pose_balls`, :func:`balls_apart`): a ball about
  the axis segment's midpoint, radius half the axis length plus the outer radius; apart balls ⇒
  apart shapes;
- **a separating plane** (:func:`cheap_verdict`): normal to the centres' offset, then to the offset of
  the axis segments' closest points, judged by the support functions;
- **an interior point** (:func:`cheap_verdict`): each of those closest points lies on its own shape's
  axis, so inside it; if it is inside the other shape too, the shapes overlap; so do they if the two
  shapes' ellipsoids centred at those points reach each other along the line between them
  (:func:`_reach_across`), or if one shape's support point towards the other (along the closest
  points' offset, then the centres') is inside the other (:func:`_support_inside`). On the Talos
  auto fit's lead pair (torso_2–arm_right_2, 20,000 random configurations) these certify 87 % of the
  configurations, and GJK is left 7 % (55 % with the two interior points alone).

Used by the exact tier's filter (:mod:`elcaps.check.overlap`) and the checker's ``in_collision``
(:func:`elcaps.check.kernels._general_overlap`); ``tests/test_overlap_verdicts.py`` checks them against
the narrow phase's signed distance.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..geometry.shapes import P_A, P_B, P_C, P_CENTER, P_HALF, P_ROT
from .layout import SEG_D, SEG_LEN2, SEG_P0, SEG_R_OUTER


@nb.njit(cache=True, inline="always")
def ball_buffer(seg):
    """``(4, S)`` per-shape bounding balls for :func:`pose_balls`: rows 0–2 the centre (set per
    configuration), row 3 the radius (half the axis length plus the outer radius, grown by a relative
    1e-12 so that rounding stays on the safe side), set here from the static rows of ``seg``."""
    ns = seg.shape[1]
    ball = np.empty((4, ns))
    for s in range(ns):
        ball[3, s] = (0.5 * math.sqrt(seg[SEG_LEN2, s]) + seg[SEG_R_OUTER, s]) * (1.0 + 1e-12)
    return ball


@nb.njit(cache=True, inline="always")
def pose_balls(seg, ns, ball):
    """Centres ``ball[0:3, s]`` of the first ``ns`` shapes' bounding balls: their axis segment's
    midpoint in the world (``seg`` posed)."""
    for s in range(ns):
        ball[0, s] = seg[SEG_P0, s] + 0.5 * seg[SEG_D, s]
        ball[1, s] = seg[SEG_P0 + 1, s] + 0.5 * seg[SEG_D + 1, s]
        ball[2, s] = seg[SEG_P0 + 2, s] + 0.5 * seg[SEG_D + 2, s]


@nb.njit(cache=True, inline="always")
def balls_apart(ball, a, b, cutoff) -> bool:
    """Whether the bounding balls of shapes ``a``, ``b`` are at least ``cutoff`` apart: then the shapes are."""
    dx = ball[0, a] - ball[0, b]
    dy = ball[1, a] - ball[1, b]
    dz = ball[2, a] - ball[2, b]
    rr = ball[3, a] + ball[3, b] + cutoff
    return dx * dx + dy * dy + dz * dz >= rr * rr


@nb.njit(cache=True, inline="always")
def _support_norm(w, nx, ny, nz) -> float:
    """Support of a packed shape ``w (16,)`` (centre at 0) in direction ``n`` (not normalised): the
    segment ``±w[P_HALF] z`` plus the ellipsoid of radii ``w[P_A], w[P_B], w[P_C]`` on the axes ``x, y, z``
    (columns of the rotation at ``P_ROT``, row-major) — every kind of :mod:`elcaps.geometry.shapes` has this form."""
    ux = w[P_ROT] * nx + w[P_ROT + 3] * ny + w[P_ROT + 6] * nz
    uy = w[P_ROT + 1] * nx + w[P_ROT + 4] * ny + w[P_ROT + 7] * nz
    uz = w[P_ROT + 2] * nx + w[P_ROT + 5] * ny + w[P_ROT + 8] * nz
    return w[P_HALF] * abs(uz) + math.sqrt((w[P_A] * ux) ** 2 + (w[P_B] * uy) ** 2 + (w[P_C] * uz) ** 2)


@nb.njit(cache=True, inline="always")
def _apart_along(wa, wb, nx, ny, nz) -> bool:
    """Whether a plane normal to ``n`` separates the packed shapes ``wa``, ``wb`` (support functions;
    a relative margin of 1e-9 keeps rounding on the safe side)."""
    gap = ((wb[P_CENTER] - wa[P_CENTER]) * nx + (wb[P_CENTER + 1] - wa[P_CENTER + 1]) * ny
           + (wb[P_CENTER + 2] - wa[P_CENTER + 2]) * nz)
    reach = _support_norm(wa, nx, ny, nz) + _support_norm(wb, nx, ny, nz)
    return gap > 0.0 and reach < gap * (1.0 - 1e-9)


@nb.njit(cache=True, inline="always")
def _clamp01(t: float) -> float:
    return 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)


APART, OVERLAP, UNDECIDED = 0, 1, 2  # verdicts of :func:`cheap_verdict`
INSIDE_MARGIN = 1e-9  # a point certifies overlap only if its ellipsoidal norm² is below 1 - this


@nb.njit(cache=True, inline="always")
def _inside(w, x, y, z) -> bool:
    """Whether the point ``(x, y, z)`` lies inside the packed shape ``w (16,)`` with a relative margin:
    the shape is its axis segment ``c ± h z`` swept by the ellipsoid of radii ``a, b, c``, so the point
    is inside iff its ellipsoidal norm from the segment's nearest point along ``z`` is at most 1."""
    px, py, pz = x - w[P_CENTER], y - w[P_CENTER + 1], z - w[P_CENTER + 2]
    ux = w[P_ROT] * px + w[P_ROT + 3] * py + w[P_ROT + 6] * pz
    uy = w[P_ROT + 1] * px + w[P_ROT + 4] * py + w[P_ROT + 7] * pz
    uz = w[P_ROT + 2] * px + w[P_ROT + 5] * py + w[P_ROT + 8] * pz
    h = w[P_HALF]
    dz = uz - h if uz > h else (uz + h if uz < -h else 0.0)
    return (ux / w[P_A]) ** 2 + (uy / w[P_B]) ** 2 + (dz / w[P_C]) ** 2 < 1.0 - INSIDE_MARGIN


@nb.njit(cache=True, inline="always")
def cheap_verdict(seg, a, b, wa, wb) -> int:
    """What cheap tests say of shapes ``a``, ``b`` (``seg`` columns, world params ``wa``, ``wb``):
    :data:`APART` if a plane separates them (tried normal to the centres' offset, then along the offset
    of their axis segments' closest points: approximate closest points are fine, any normal gives a
    certified answer); :data:`OVERLAP` if a point of one shape is inside the other (the closest points,
    which lie on their own shape's axis; the points the two ellipsoids reach along their offset; the
    support points: see the module notes); else :data:`UNDECIDED`."""
    cx, cy, cz = wb[P_CENTER] - wa[P_CENTER], wb[P_CENTER + 1] - wa[P_CENTER + 1], wb[P_CENTER + 2] - wa[P_CENTER + 2]
    if _apart_along(wa, wb, cx, cy, cz):
        return APART
    dax, day, daz = seg[SEG_D, a], seg[SEG_D + 1, a], seg[SEG_D + 2, a]
    dbx, dby, dbz = seg[SEG_D, b], seg[SEG_D + 1, b], seg[SEG_D + 2, b]
    rx, ry = seg[SEG_P0, a] - seg[SEG_P0, b], seg[SEG_P0 + 1, a] - seg[SEG_P0 + 1, b]
    rz = seg[SEG_P0 + 2, a] - seg[SEG_P0 + 2, b]
    aa, bb = seg[SEG_LEN2, a], seg[SEG_LEN2, b]
    ab = dax * dbx + day * dby + daz * dbz
    ar = dax * rx + day * ry + daz * rz
    br = dbx * rx + dby * ry + dbz * rz
    den = aa * bb - ab * ab
    t = _clamp01((ab * br - ar * bb) / den) if den > 1e-300 else 0.0
    u = _clamp01((ab * t + br) / bb) if bb > 0.0 else 0.0
    t = _clamp01((ab * u - ar) / aa) if aa > 0.0 else 0.0
    pax, pay, paz = seg[SEG_P0, a] + t * dax, seg[SEG_P0 + 1, a] + t * day, seg[SEG_P0 + 2, a] + t * daz
    pbx, pby, pbz = seg[SEG_P0, b] + u * dbx, seg[SEG_P0 + 1, b] + u * dby, seg[SEG_P0 + 2, b] + u * dbz
    if _apart_along(wa, wb, pbx - pax, pby - pay, pbz - paz):
        return APART
    nx, ny, nz = pbx - pax, pby - pay, pbz - paz
    if (_inside(wb, pax, pay, paz) or _inside(wa, pbx, pby, pbz) or _reach_across(wa, wb, nx, ny, nz)
            or _support_inside(wa, wb, nx, ny, nz) or _support_inside(wb, wa, -nx, -ny, -nz)
            or _support_inside(wa, wb, cx, cy, cz) or _support_inside(wb, wa, -cx, -cy, -cz)):
        return OVERLAP
    return UNDECIDED


@nb.njit(cache=True, inline="always")
def _ellipsoid_norm(w, nx, ny, nz) -> float:
    """``|diag(a, b, c)⁻¹ Rᵀ n|`` of the packed shape ``w``: ``|n|`` over the ellipsoid's radius along ``n``."""
    ux = w[P_ROT] * nx + w[P_ROT + 3] * ny + w[P_ROT + 6] * nz
    uy = w[P_ROT + 1] * nx + w[P_ROT + 4] * ny + w[P_ROT + 7] * nz
    uz = w[P_ROT + 2] * nx + w[P_ROT + 5] * ny + w[P_ROT + 8] * nz
    return math.sqrt((ux / w[P_A]) ** 2 + (uy / w[P_B]) ** 2 + (uz / w[P_C]) ** 2)


@nb.njit(cache=True, inline="always")
def _support_inside(wa, wb, nx, ny, nz) -> bool:
    """Whether ``a``'s support point in direction ``n`` (its farthest point along ``n``: the end of its axis
    segment on that side plus its ellipsoid's support point, drawn in by the relative margin
    :data:`INSIDE_MARGIN`) is inside ``b``: a point of both."""
    ux = wa[P_ROT] * nx + wa[P_ROT + 3] * ny + wa[P_ROT + 6] * nz
    uy = wa[P_ROT + 1] * nx + wa[P_ROT + 4] * ny + wa[P_ROT + 7] * nz
    uz = wa[P_ROT + 2] * nx + wa[P_ROT + 5] * ny + wa[P_ROT + 8] * nz
    ex, ey, ez = wa[P_A] * ux, wa[P_B] * uy, wa[P_C] * uz
    norm = math.sqrt(ex * ex + ey * ey + ez * ez)
    if norm == 0.0:
        return False
    f = (1.0 - INSIDE_MARGIN) / norm
    vx, vy = f * wa[P_A] * ex, f * wa[P_B] * ey  # the ellipsoid's support point, in a's frame
    vz = f * wa[P_C] * ez + (wa[P_HALF] if uz >= 0.0 else -wa[P_HALF])
    x = wa[P_CENTER] + wa[P_ROT] * vx + wa[P_ROT + 1] * vy + wa[P_ROT + 2] * vz
    y = wa[P_CENTER + 1] + wa[P_ROT + 3] * vx + wa[P_ROT + 4] * vy + wa[P_ROT + 5] * vz
    z = wa[P_CENTER + 2] + wa[P_ROT + 6] * vx + wa[P_ROT + 7] * vy + wa[P_ROT + 8] * vz
    return _inside(wb, x, y, z)


@nb.njit(cache=True, inline="always")
def _reach_across(wa, wb, nx, ny, nz) -> bool:
    """Whether the shapes overlap on the line from a point ``p_a`` of ``a``'s axis to a point ``p_b = p_a + n``
    of ``b``'s: each shape contains its ellipsoid centred at any point of its axis, so ``a`` reaches
    ``|n| / |D_a⁻¹ R_aᵀ n|`` from ``p_a`` towards ``p_b`` and ``b`` likewise back; if the two reaches add
    up to more than ``|n|`` (with the relative margin :data:`INSIDE_MARGIN`), a point between them is
    inside both. ``n = 0``: ``p_a`` is on both axes."""
    qa = _ellipsoid_norm(wa, nx, ny, nz)
    qb = _ellipsoid_norm(wb, nx, ny, nz)
    if qa == 0.0 or qb == 0.0:
        return nx == 0.0 and ny == 0.0 and nz == 0.0
    return 1.0 / qa + 1.0 / qb > 1.0 + INSIDE_MARGIN


__all__ = ["APART", "INSIDE_MARGIN", "OVERLAP", "UNDECIDED", "ball_buffer", "balls_apart", "cheap_verdict",
           "pose_balls"]
