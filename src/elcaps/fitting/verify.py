"""Enclosure certificate and tightness measures of fitted shapes.

* :func:`enclose` checks a shape against every point with the shape's exact inside test and, if
  a point is outside, grows the shape by the smallest amount of its kind that brings every
  point inside (radius for spheres and capsules, a uniform scale of the semi-axes for the
  ellipsoidal shapes). Nothing is ever ignored.
* :func:`overshoot` is how far a convex shape stands outside a convex hull: the largest distance
  from a point of the shape to the hull, ``max_d h_S(d) - h_H(d)`` over unit directions ``d``
  (support functions), evaluated on a dense direction set and refined locally.
"""

from __future__ import annotations

import functools

import numpy as np

from ..geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Shape, Sphere
from ._kernels import fibonacci_directions

_SAFETY = 1e-12  # relative extra growth so that rounding cannot leave a point on the wrong side


def normalised_radius(shape: Shape, points: np.ndarray) -> np.ndarray:
    """(K,) for each point: the factor by which the semi-axes must be scaled to reach it.

    ``≤ 1`` exactly for points inside. For spheres and capsules this is ``distance / radius``.
    """
    center, rot, (a, b, c), half = shape._frame()
    y = (np.asarray(points, dtype=np.float64) - center) @ rot
    y[:, 2] -= np.clip(y[:, 2], -half, half)
    return np.sqrt((y[:, 0] / a) ** 2 + (y[:, 1] / b) ** 2 + (y[:, 2] / c) ** 2)


def _grow(shape: Shape, points: np.ndarray) -> Shape:
    if isinstance(shape, Sphere):
        d = np.linalg.norm(points - shape.center, axis=1).max()
        return Sphere(shape.center, max(shape.radius, d * (1 + _SAFETY) + 1e-300))
    if isinstance(shape, Capsule):
        sd = shape.signed_distance_bound(points).max()
        return Capsule(shape.p0, shape.p1, (shape.radius + max(sd, 0.0)) * (1 + _SAFETY) + 1e-300)
    rho = normalised_radius(shape, points).max() * (1 + _SAFETY)
    if isinstance(shape, Ellipsoid):
        return Ellipsoid(shape.center, shape.rotation, np.asarray(shape.radii) * rho)
    if isinstance(shape, EllipticalCapsule):
        return EllipticalCapsule(shape.center, shape.rotation, shape.a * rho, shape.b * rho, shape.c * rho,
                                 shape.length)
    raise TypeError(type(shape).__name__)


def enclose(shape: Shape, points: np.ndarray) -> Shape:
    """``shape`` if it contains every point of ``points`` (K, 3), else the smallest growth of it that does."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    for _ in range(8):
        if bool(np.all(shape.contains(pts))):
            return shape
        shape = _grow(shape, pts)
    if not bool(np.all(shape.contains(pts))):  # pragma: no cover - would be a bug
        raise RuntimeError("enclosure could not be certified")
    return shape


def support_many(shape: Shape, dirs: np.ndarray) -> np.ndarray:
    """Support points (M, 3) of ``shape`` for each direction of ``dirs`` (M, 3)."""
    center, rot, semi_axes, half = shape._frame()
    radii = np.asarray(semi_axes, dtype=np.float64)
    local = dirs @ rot
    scaled = local * radii
    n = np.linalg.norm(scaled, axis=1, keepdims=True)
    ell = radii * scaled / np.where(n > 0, n, 1.0)
    ell[:, 2] += half * np.where(local[:, 2] >= 0, 1.0, -1.0)
    return center + ell @ rot.T


@functools.lru_cache(maxsize=4)
def _directions(n: int) -> np.ndarray:
    return fibonacci_directions(n, False)


def overshoot(shape: Shape, hull: np.ndarray, n_directions: int = 500) -> float:
    """Largest distance (m) from a point of ``shape`` to the convex hull of ``hull`` (H, 3).

    Computed as ``max_d h_shape(d) - h_hull(d)`` (support functions) over ``n_directions``
    nearly uniform directions, then refined around the worst few; zero if the shape lies inside.
    """
    hull = np.asarray(hull, dtype=np.float64)
    dirs = _directions(n_directions)

    def gap(d: np.ndarray) -> np.ndarray:
        return np.einsum("ij,ij->i", support_many(shape, d), d) - (d @ hull.T).max(axis=1)

    g = gap(dirs)
    best = float(g.max())
    rng = np.random.default_rng(0)
    for i in np.argsort(g)[-2:]:  # local refinement: shrinking random perturbations
        d0, g0 = dirs[i], g[i]
        for sigma in (0.08, 0.03, 0.01, 0.003):
            d = d0 + rng.normal(scale=sigma, size=(24, 3))
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            gd = gap(d)
            j = int(np.argmax(gd))
            if gd[j] > g0:
                d0, g0 = d[j], gd[j]
        best = max(best, float(g0))
    return max(best, 0.0)


def plane_violation(shape: Shape, planes: np.ndarray | None) -> float:
    """Sum over half-spaces ``planes`` (P, 4) rows ``(n, o)`` of ``max(0, h_shape(n) - o)`` (m)."""
    if planes is None or len(planes) == 0:
        return 0.0
    pl = np.asarray(planes, dtype=np.float64).reshape(-1, 4)
    h = np.einsum("ij,ij->i", support_many(shape, pl[:, :3]), pl[:, :3])
    return float(np.maximum(h - pl[:, 3], 0.0).sum())


def union_violation(shapes: list[Shape], planes: np.ndarray | None) -> float:
    """Violation of the half-spaces ``planes`` (P, 4) by the union of ``shapes``: the sum over
    half-spaces of ``max(0, max_s h_s(n) - o)`` (m); a half-space crossed by two shapes counts once."""
    if planes is None or len(planes) == 0 or not shapes:
        return 0.0
    pl = np.asarray(planes, dtype=np.float64).reshape(-1, 4)
    h = np.max([np.einsum("ij,ij->i", support_many(s, pl[:, :3]), pl[:, :3]) for s in shapes], axis=0)
    return float(np.maximum(h - pl[:, 3], 0.0).sum())
