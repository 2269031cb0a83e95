"""Exact minimum enclosing ball (Welzl's algorithm, iterative form) and minimum enclosing circle."""

from __future__ import annotations

import numpy as np
from numba import njit

from ..geometry.shapes import Sphere
from ._kernels import copy_into
from .prepare import PointSet

_REL = 1e-12

# Scalar kernels (balls as (cx, cy, cz, r²), points by row index): numba compiles scalar code
# in a fraction of the time np.linalg and array expressions take.


@njit(cache=True, nogil=True)
def _outside(p: np.ndarray, i: int, c: np.ndarray, r2: float) -> bool:
    """Whether row ``i`` of ``p`` (K, d) lies outside the ball (``c`` (d,), ``r2``) beyond rounding."""
    d = 0.0
    for k in range(p.shape[1]):
        t = p[i, k] - c[k]
        d += t * t
    return d > r2 * (1.0 + _REL) + 1e-300


@njit(cache=True, nogil=True)
def _ball2(p: np.ndarray, i: int, j: int, c: np.ndarray) -> float:
    """Ball with rows ``i`` and ``j`` of ``p`` (K, d) as diameter: centre into ``c`` (d,), returns r²."""
    r2 = 0.0
    for k in range(p.shape[1]):
        c[k] = 0.5 * (p[i, k] + p[j, k])
        t = p[i, k] - c[k]
        r2 += t * t
    return r2


@njit(cache=True, nogil=True)
def _ball2_max(p: np.ndarray, i: int, j: int, m: int, c: np.ndarray) -> float:
    """The largest of the three diameter balls of rows ``i``, ``j``, ``m`` (collinear points)."""
    tmp = np.empty(p.shape[1])
    best = _ball2(p, i, j, c)
    for a, b in ((i, m), (j, m)):
        rr = _ball2(p, a, b, tmp)
        if rr > best:
            best = rr
            copy_into(c, tmp)
    return best


@njit(cache=True, nogil=True)
def _ball3(p: np.ndarray, i: int, j: int, m: int, c: np.ndarray) -> float:
    """Smallest ball with rows ``i``, ``j``, ``m`` of ``p`` (K, 3) on its boundary (their
    circumcircle); centre into ``c`` (3,), returns r²."""
    ux, uy, uz = p[j, 0] - p[i, 0], p[j, 1] - p[i, 1], p[j, 2] - p[i, 2]
    vx, vy, vz = p[m, 0] - p[i, 0], p[m, 1] - p[i, 1], p[m, 2] - p[i, 2]
    wx, wy, wz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    ww = wx * wx + wy * wy + wz * wz
    uu = ux * ux + uy * uy + uz * uz
    vv = vx * vx + vy * vy + vz * vz
    if ww <= 1e-24 * max(uu * vv, 1e-300):  # collinear: the ball of the farthest pair
        return _ball2_max(p, i, j, m, c)
    sx, sy, sz = uu * vx - vv * ux, uu * vy - vv * uy, uu * vz - vv * uz
    h = 2.0 * ww
    ox, oy, oz = (sy * wz - sz * wy) / h, (sz * wx - sx * wz) / h, (sx * wy - sy * wx) / h
    c[0] = p[i, 0] + ox
    c[1] = p[i, 1] + oy
    c[2] = p[i, 2] + oz
    return ox * ox + oy * oy + oz * oz


@njit(cache=True, nogil=True)
def _inside_all(p: np.ndarray, idx: tuple[int, int, int, int], c: np.ndarray, r2: float) -> bool:
    for k in range(4):
        if _outside(p, idx[k], c, r2):
            return False
    return True


@njit(cache=True, nogil=True)
def _ball4(p: np.ndarray, i: int, j: int, m: int, n: int, c: np.ndarray) -> float:
    """Circumsphere of rows ``i``, ``j``, ``m``, ``n`` of ``p`` (K, 3) (Cramer's rule); for (nearly)
    coplanar ones the smallest ball of the four. Centre into ``c`` (3,), returns r²."""
    a = np.empty((3, 3))
    rhs = np.empty(3)
    scale = 1e-300
    for r, k in enumerate((j, m, n)):
        qq = 0.0
        for t in range(3):
            q = p[k, t] - p[i, t]
            a[r, t] = 2.0 * q
            qq += q * q
            scale = max(scale, abs(a[r, t]))
        rhs[r] = qq
    c0 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c1 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c2 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    det = a[0, 0] * c0 + a[0, 1] * c1 + a[0, 2] * c2
    if abs(det) > 1e-12 * scale**3:
        # x = adj(a) rhs / det
        ox = (c0 * rhs[0] + (a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]) * rhs[1]
              + (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) * rhs[2]) / det
        oy = (c1 * rhs[0] + (a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]) * rhs[1]
              + (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) * rhs[2]) / det
        oz = (c2 * rhs[0] + (a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]) * rhs[1]
              + (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) * rhs[2]) / det
        c[0] = p[i, 0] + ox
        c[1] = p[i, 1] + oy
        c[2] = p[i, 2] + oz
        return ox * ox + oy * oy + oz * oz
    idx = (i, j, m, n)
    tmp = np.empty(3)
    best = np.inf
    for s in range(4):
        for t in range(s + 1, 4):
            rr = _ball2(p, idx[s], idx[t], tmp)
            if rr < best and _inside_all(p, idx, tmp, rr):
                best = rr
                copy_into(c, tmp)
            for u in range(t + 1, 4):
                rr = _ball3(p, idx[s], idx[t], idx[u], tmp)
                if rr < best and _inside_all(p, idx, tmp, rr):
                    best = rr
                    copy_into(c, tmp)
    if not np.isfinite(best):  # cannot happen in exact arithmetic; stay finite anyway
        best = 0.0
        for t in range(3):
            c[t] = 0.25 * (p[i, t] + p[j, t] + p[m, t] + p[n, t])
        for k in idx:
            rr = 0.0
            for t in range(3):
                rr += (p[k, t] - c[t]) ** 2
            best = max(best, rr)
    return best


@njit(cache=True, nogil=True)
def _circle3(p: np.ndarray, i: int, j: int, m: int, c: np.ndarray) -> float:
    """Circumcircle of rows ``i``, ``j``, ``m`` of ``p`` (K, 2) (the largest diameter circle when
    collinear); centre into ``c`` (2,), returns r²."""
    bx, by = p[j, 0] - p[i, 0], p[j, 1] - p[i, 1]
    cx, cy = p[m, 0] - p[i, 0], p[m, 1] - p[i, 1]
    d = 2.0 * (bx * cy - by * cx)
    scale = max(bx * bx + by * by, cx * cx + cy * cy, 1e-300)
    if abs(d) <= 1e-12 * scale:
        return _ball2_max(p, i, j, m, c)
    b2 = bx * bx + by * by
    c2 = cx * cx + cy * cy
    ux = (cy * b2 - by * c2) / d
    uy = (bx * c2 - cx * b2) / d
    c[0] = p[i, 0] + ux
    c[1] = p[i, 1] + uy
    return ux * ux + uy * uy


@njit(cache=True, nogil=True)
def _welzl(p: np.ndarray) -> np.ndarray:
    """Welzl's move-to-front-free iterative form on ``p`` (K, d), d = 2 (circle) or 3 (ball).

    Returns (d + 1,): the centre and the radius (the largest distance from the centre).
    """
    k, dim = p.shape
    c = np.empty(dim)
    for t in range(dim):
        c[t] = p[0, t]
    r2 = 0.0
    for i in range(1, k):
        if not _outside(p, i, c, r2):
            continue
        for t in range(dim):
            c[t] = p[i, t]
        r2 = 0.0
        for j in range(i):
            if not _outside(p, j, c, r2):
                continue
            r2 = _ball2(p, i, j, c)
            for m in range(j):
                if not _outside(p, m, c, r2):
                    continue
                if dim == 2:
                    r2 = _circle3(p, i, j, m, c)
                    continue
                r2 = _ball3(p, i, j, m, c)
                for n in range(m):
                    if _outside(p, n, c, r2):
                        r2 = _ball4(p, i, j, m, n, c)
    r2 = 0.0
    for i in range(k):
        d = 0.0
        for t in range(dim):
            d += (p[i, t] - c[t]) ** 2
        r2 = max(r2, d)
    out = np.empty(dim + 1)
    for t in range(dim):
        out[t] = c[t]
    out[dim] = np.sqrt(r2)
    return out


def min_ball(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Minimum enclosing ball of ``points`` (K, 3) (shuffle them first for expected O(K)).

    Returns (center (3,), radius) with the radius the largest distance from the center.
    """
    out = _welzl(np.ascontiguousarray(points, dtype=np.float64))
    return out[:3], float(out[3])


def min_circle(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Minimum enclosing circle of ``points`` (K, 2): (center (2,), radius)."""
    out = _welzl(np.ascontiguousarray(points, dtype=np.float64))
    return out[:2], float(out[2])


def _shuffled(points: np.ndarray, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.ascontiguousarray(points[rng.permutation(len(points))])


def sphere_search(ps: PointSet) -> Sphere:
    """Minimum enclosing sphere of a prepared point set (world frame), radius reaching every input point."""
    c, _ = min_ball(ps.hull)
    center = ps.to_world(c)
    radius = float(np.sqrt(np.max(np.sum((ps.points - center) ** 2, axis=1))))
    return Sphere(center, max(radius, ps.tiny))


