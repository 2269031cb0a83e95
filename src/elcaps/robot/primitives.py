"""Vertex sets whose convex hull contains a coal collision primitive.

Enclosing these vertices therefore encloses the primitive: boxes give their 8 corners,
cylinders a circumscribed prism, spheres / capsules / ellipsoids a circumscribed polytope.
"""

from __future__ import annotations

import functools

import coal
import numpy as np
from scipy.spatial import ConvexHull

from ..errors import InvalidValueError

_PRISM_SIDES = 48
_SPHERE_POINTS = 200


@functools.lru_cache(maxsize=1)
def _unit_sphere_cover() -> np.ndarray:
    """(K, 3) points whose convex hull contains the unit ball (inradius ≥ 1)."""
    k = np.arange(_SPHERE_POINTS) + 0.5
    z = 1 - 2 * k / _SPHERE_POINTS
    phi = np.pi * (1 + 5**0.5) * k
    rho = np.sqrt(1 - z * z)
    pts = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])
    inradius = -ConvexHull(pts).equations[:, 3].max()  # facets n·x + d = 0 with d < 0
    return pts / inradius


def _prism(radius: float, half_length: float) -> np.ndarray:
    ang = 2 * np.pi * np.arange(_PRISM_SIDES) / _PRISM_SIDES
    r = radius / np.cos(np.pi / _PRISM_SIDES)  # circumscribed polygon
    ring = np.column_stack([r * np.cos(ang), r * np.sin(ang)])
    return np.vstack([np.column_stack([ring, np.full(_PRISM_SIDES, z)]) for z in (-half_length, half_length)])


def geometry_vertices(geometry: coal.CollisionGeometry) -> np.ndarray:
    """(K, 3) vertices, in the geometry's own frame, whose convex hull contains ``geometry``."""
    if isinstance(geometry, coal.BVHModelBase):
        return np.array(geometry.vertices(), dtype=np.float64).reshape(-1, 3)
    if isinstance(geometry, coal.ConvexBase):
        return np.array(geometry.points(), dtype=np.float64).reshape(-1, 3)
    if isinstance(geometry, coal.Box):
        h = np.asarray(geometry.halfSide, dtype=np.float64)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
        return signs * h
    if isinstance(geometry, coal.Cylinder):
        return _prism(geometry.radius, geometry.halfLength)
    if isinstance(geometry, coal.Sphere):
        return _unit_sphere_cover() * geometry.radius
    if isinstance(geometry, coal.Ellipsoid):
        return _unit_sphere_cover() * np.asarray(geometry.radii, dtype=np.float64)
    if isinstance(geometry, coal.Capsule):
        ball = _unit_sphere_cover() * geometry.radius
        shift = np.array([0.0, 0.0, geometry.halfLength])
        return np.vstack([ball - shift, ball + shift])
    if isinstance(geometry, coal.Cone):
        base = _prism(geometry.radius, geometry.halfLength)[:_PRISM_SIDES]
        return np.vstack([base, [[0.0, 0.0, geometry.halfLength]]])
    raise InvalidValueError("collision geometry type", type(geometry).__name__,
                            "a mesh, convex, box, cylinder, sphere, ellipsoid, capsule or cone")


def coal_convex(points: np.ndarray) -> coal.Convex:
    """A ``coal.Convex`` for the convex hull of ``points`` (K, 3) (coal's own qhull call; raises on a
    degenerate point set)."""
    vec = coal.StdVec_Vec3s()
    vec.extend(list(np.asarray(points, dtype=np.float64).reshape(-1, 3)))
    return coal.Convex.convexHull(vec, False, None)
