"""Convex meshes that enclose an ellipsoid or an elliptical capsule, with a stated tolerance.

Circumscribed tessellation: the vertices of a subdivided icosahedron lie on the unit sphere; they
are scaled by ``1 / r_in``, where ``r_in`` is the smallest distance from the origin to a face
plane, so that every face lies outside the unit sphere and the polyhedron ``P`` contains the unit
ball. ``P`` lies inside the ball of radius ``1 / r_in``, so it is within ``1 / r_in - 1`` of the
unit ball. The linear map ``diag(a, b, c)`` carries the unit ball onto the ellipsoid and ``P`` onto
a polyhedron that contains the ellipsoid and lies within ``max(a, b, c) · (1 / r_in - 1)`` of it
(a linear map stretches distances by at most its largest singular value). An elliptical capsule is
the ellipsoid swept along ``±length/2`` on its z axis: the convex hull of the two shifted copies of
the polyhedron encloses it with the same tolerance.

==============  ========  =======  =====================
subdivisions    vertices  faces    tolerance / max radius
==============  ========  =======  =====================
1               42        80       0.0705
2               162       320      0.0181
3 (default)     642       1280     0.00455
4               2562      5120     0.00114
==============  ========  =======  =====================
"""

from __future__ import annotations

import functools

import numpy as np

from ..errors import InvalidValueError
from ..geometry.shapes import Ellipsoid, EllipticalCapsule, Shape

DEFAULT_SUBDIVISIONS = 3


@functools.cache
def _unit_polyhedron(subdivisions: int) -> tuple[np.ndarray, np.ndarray, float]:
    """``(vertices (V, 3), faces (F, 3) int, excess)``: a polyhedron containing the unit ball,
    within ``excess`` of it; faces counter-clockwise seen from outside."""
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=subdivisions)
    v = np.asarray(mesh.vertices, dtype=np.float64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    f = np.asarray(mesh.faces, dtype=np.int64)
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    r_in = float(np.abs(np.einsum("ij,ij->i", n, v[f[:, 0]])).min())
    v = v / r_in
    v.flags.writeable = False
    f.flags.writeable = False
    return v, f, 1.0 / r_in - 1.0


def _check_subdivisions(subdivisions: object) -> int:
    if isinstance(subdivisions, bool) or not isinstance(subdivisions, (int, np.integer)) or not 1 <= subdivisions <= 5:
        raise InvalidValueError("subdivisions", subdivisions, "an integer from 1 to 5")
    return int(subdivisions)


def enclosing_tolerance(shape: Shape, subdivisions: int = DEFAULT_SUBDIVISIONS) -> float:
    """Metres: the enclosing mesh of ``shape`` lies within this distance of the shape."""
    _, _, excess = _unit_polyhedron(_check_subdivisions(subdivisions))
    _, _, radii, _ = shape._frame()
    return float(max(radii) * excess)


def enclosing_mesh(shape: Shape, subdivisions: int = DEFAULT_SUBDIVISIONS) -> tuple[np.ndarray, np.ndarray, float]:
    """A convex triangle mesh enclosing an ellipsoid or elliptical capsule, in the shape's own frame.

    The shape's own frame has its centre at the origin and its axes along x, y, z (place the mesh
    with the shape's ``rotation`` and ``center``).

    Returns
    -------
    vertices : (V, 3) float64, metres.
    faces : (F, 3) int64, counter-clockwise seen from outside.
    tolerance : float, metres: every point of the mesh is within it of the shape, and the shape
        lies inside the mesh.
    """
    if not isinstance(shape, (Ellipsoid, EllipticalCapsule)):
        raise InvalidValueError("shape", type(shape).__name__, "an ellipsoid or an elliptical capsule")
    unit, faces, excess = _unit_polyhedron(_check_subdivisions(subdivisions))
    _, _, radii, half = shape._frame()
    verts = unit * np.asarray(radii)
    if half > 0:
        import trimesh

        pts = np.vstack([verts + [0.0, 0.0, half], verts - [0.0, 0.0, half]])
        hull = trimesh.convex.convex_hull(pts)
        verts, faces = np.asarray(hull.vertices, dtype=np.float64), np.asarray(hull.faces, dtype=np.int64)
    return verts, np.array(faces), float(max(radii) * excess)


def obj_text(vertices: np.ndarray, faces: np.ndarray) -> str:
    """A triangle mesh as Wavefront OBJ text (vertices (V, 3) metres, faces (F, 3) 0-based)."""
    lines = [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    return "\n".join(lines) + "\n"
