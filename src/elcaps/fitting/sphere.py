"""Exact minimum enclosing ball (Welzl's algorithm, iterative form) and minimum enclosing circle."""

from __future__ import annotations

import numpy as np
from numba import njit

from ..geometry.shapes import Sphere
from .prepare import PointSet

_REL = 1e-12


@njit(cache=True)
def _outside(p: np.ndarray, c: np.ndarray, r2: float) -> bool:
    d = 0.0
    for k in range(p.shape[0]):
        t = p[k] - c[k]
        d += t * t
    return d > r2 * (1.0 + _REL) + 1e-300


@njit(cache=True)
def _ball2(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    c = 0.5 * (a + b)
    return c, float(np.sum((a - c) ** 2))


@njit(cache=True)
def _ball3(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, float]:
    """Smallest ball with a, b, c on its boundary (circumcircle in their plane), 3-D points."""
    u = b - a
    v = c - a
    w = np.cross(u, v)
    ww = float(w @ w)
    uu = float(u @ u)
    vv = float(v @ v)
    if ww <= 1e-24 * max(uu * vv, 1e-300):  # collinear: the ball of the farthest pair
        best_c, best_r2 = _ball2(a, b)
        for p, q in ((a, c), (b, c)):
            cc, rr = _ball2(p, q)
            if rr > best_r2:
                best_c, best_r2 = cc, rr
        return best_c, best_r2
    off = np.cross(uu * v - vv * u, w) / (2.0 * ww)
    return a + off, float(off @ off)


@njit(cache=True)
def _ball4(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, float]:
    """Circumsphere of four points; for (nearly) coplanar ones the smallest ball of the four."""
    m = np.empty((3, 3))
    rhs = np.empty(3)
    for i, p in enumerate((b, c, d)):
        q = p - a
        m[i] = 2.0 * q
        rhs[i] = q @ q
    scale = max(np.abs(m).max(), 1e-300)
    if abs(np.linalg.det(m)) > 1e-12 * scale**3:
        off = np.linalg.solve(m, rhs)
        return a + off, float(off @ off)
    pts = (a, b, c, d)
    best_c = a.copy()
    best_r2 = np.inf
    for i in range(4):
        for j in range(i + 1, 4):
            cc, rr = _ball2(pts[i], pts[j])
            ok = True
            for k in range(4):
                if _outside(pts[k], cc, rr):
                    ok = False
            if ok and rr < best_r2:
                best_c, best_r2 = cc, rr
            for k in range(j + 1, 4):
                cc, rr = _ball3(pts[i], pts[j], pts[k])
                ok = True
                for l in range(4):
                    if _outside(pts[l], cc, rr):
                        ok = False
                if ok and rr < best_r2:
                    best_c, best_r2 = cc, rr
    if not np.isfinite(best_r2):  # cannot happen in exact arithmetic; stay finite anyway
        best_c = 0.25 * (a + b + c + d)
        best_r2 = 0.0
        for p in pts:
            best_r2 = max(best_r2, float(np.sum((p - best_c) ** 2)))
    return best_c, best_r2


@njit(cache=True)
def min_ball(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Minimum enclosing ball of ``points`` (K, 3) (shuffle them first for expected O(K)).

    Returns (center (3,), radius) with the radius the largest distance from the center.
    """
    p = points
    k = p.shape[0]
    c = p[0].copy()
    r2 = 0.0
    for i in range(1, k):
        if not _outside(p[i], c, r2):
            continue
        c = p[i].copy()
        r2 = 0.0
        for j in range(i):
            if not _outside(p[j], c, r2):
                continue
            c, r2 = _ball2(p[i], p[j])
            for m in range(j):
                if not _outside(p[m], c, r2):
                    continue
                c, r2 = _ball3(p[i], p[j], p[m])
                for n in range(m):
                    if _outside(p[n], c, r2):
                        c, r2 = _ball4(p[i], p[j], p[m], p[n])
    r2 = 0.0
    for i in range(k):
        r2 = max(r2, float(np.sum((p[i] - c) ** 2)))
    return c, np.sqrt(r2)


@njit(cache=True)
def _circle3(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, float]:
    bx, by = b[0] - a[0], b[1] - a[1]
    cx, cy = c[0] - a[0], c[1] - a[1]
    d = 2.0 * (bx * cy - by * cx)
    scale = max(bx * bx + by * by, cx * cx + cy * cy, 1e-300)
    if abs(d) <= 1e-12 * scale:
        best_c, best_r2 = _ball2(a, b)
        for p, q in ((a, c), (b, c)):
            cc, rr = _ball2(p, q)
            if rr > best_r2:
                best_c, best_r2 = cc, rr
        return best_c, best_r2
    b2 = bx * bx + by * by
    c2 = cx * cx + cy * cy
    ux = (cy * b2 - by * c2) / d
    uy = (bx * c2 - cx * b2) / d
    out = np.empty(2)
    out[0] = a[0] + ux
    out[1] = a[1] + uy
    return out, ux * ux + uy * uy


@njit(cache=True)
def min_circle(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Minimum enclosing circle of ``points`` (K, 2): (center (2,), radius)."""
    p = points
    k = p.shape[0]
    c = p[0].copy()
    r2 = 0.0
    for i in range(1, k):
        if not _outside(p[i], c, r2):
            continue
        c = p[i].copy()
        r2 = 0.0
        for j in range(i):
            if not _outside(p[j], c, r2):
                continue
            c, r2 = _ball2(p[i], p[j])
            for m in range(j):
                if _outside(p[m], c, r2):
                    c, r2 = _circle3(p[i], p[j], p[m])
    r2 = 0.0
    for i in range(k):
        r2 = max(r2, float(np.sum((p[i] - c) ** 2)))
    return c, np.sqrt(r2)


def _shuffled(points: np.ndarray, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.ascontiguousarray(points[rng.permutation(len(points))])


def sphere_search(ps: PointSet) -> Sphere:
    """Minimum enclosing sphere of a prepared point set (world frame), radius reaching every input point."""
    c, _ = min_ball(ps.hull)
    center = ps.to_world(c)
    radius = float(np.sqrt(np.max(np.sum((ps.points - center) ** 2, axis=1))))
    return Sphere(center, max(radius, ps.tiny))


