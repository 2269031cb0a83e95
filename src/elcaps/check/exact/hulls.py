"""Convex hulls of a robot's collision geometry, packed for the compiled kernels.

Every geometry object of every link with collision geometry gets the convex hull of the vertices
:func:`elcaps.robot.primitives.geometry_vertices` gives it (a mesh's own vertices; a box's corners; a
cylinder's circumscribed prism, a sphere's circumscribed polytope), computed with qhull
(``scipy.spatial.ConvexHull``). Only the hull's vertices are kept, expressed in the frame of the
Pinocchio *joint* the geometry hangs on (``geometry.placement`` applied), so one joint placement
poses them.

Flat layout (``G`` geometries, ``V`` hull vertices in all):

- ``vertices`` (V, 3): the hull vertices of geometry ``g`` are ``vertices[offsets[g]:offsets[g + 1]]``;
- ``offsets`` (G + 1,) int64;
- ``joint`` (G,) int64: Pinocchio joint index of each geometry (0 = the universe);
- ``center`` (G, 3), ``radius`` (G,): a bounding sphere of each hull, joint frame;
- ``geometry_ids`` (G,) int64: index of each geometry in ``robot.collision_model.geometryObjects``;
- ``neighbors`` (E + 96 G,) int64, ``neighbor_offsets`` (V + 1,) int64: the vertices sharing a hull
  edge (of qhull's triangulated facets) with vertex ``i`` are ``neighbors[neighbor_offsets[i]:
  neighbor_offsets[i + 1]]`` (global rows of ``vertices``). Hulls of fewer than
  :data:`MIN_CLIMB` vertices, and flat ones, get no neighbours: their support scans every vertex.
  After the E neighbour entries, each geometry ``g`` has its **support directory**,
  ``neighbors[E + 96 g : E + 96 (g + 1)]`` (``E = neighbor_offsets[V]``): the vertex of greatest
  support in each of the 96 cell-centre directions of a cube map (6 faces × 4 × 4 cells,
  :func:`directory_directions`), where a support's hill climb starts (:func:`elcaps.check.exact.kernels.hull_support`).
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ...robot.model import Robot
from ...robot.primitives import geometry_vertices
from .kernels import CELLS as DIRECTORY_CELLS
from .kernels import DIRECTORY as DIRECTORY_SIZE

MIN_CLIMB = 24  # hulls with at least this many vertices are searched by hill climbing


def directory_directions() -> np.ndarray:
    """(96, 3) the unit cell-centre directions of the support directory, in its lookup's order: face
    ``2 axis + (0 if positive else 1)``, then the cell of the other two coordinates (in increasing axis
    order) over the dominant one's magnitude, 4 cells of [-1, 1] each."""
    centres = -1.0 + (2.0 * np.arange(DIRECTORY_CELLS) + 1.0) / DIRECTORY_CELLS
    out = []
    for axis in range(3):
        others = [a for a in range(3) if a != axis]
        for sign in (1.0, -1.0):
            for u in centres:
                for v in centres:
                    d = np.zeros(3)
                    d[axis], d[others[0]], d[others[1]] = sign, u, v
                    out.append(d / np.linalg.norm(d))
    return np.array(out)


@dataclass(frozen=True, eq=False)
class Hulls:
    """The packed convex hulls of a robot's collision geometries (see the module notes)."""

    vertices: np.ndarray
    offsets: np.ndarray
    joint: np.ndarray
    center: np.ndarray
    radius: np.ndarray
    geometry_ids: np.ndarray
    neighbors: np.ndarray
    neighbor_offsets: np.ndarray

    @property
    def n_geometries(self) -> int:
        return len(self.geometry_ids)

    def index_of(self, geometry_id: int) -> int:
        """Position in these arrays of the collision model's geometry ``geometry_id``."""
        return int(np.flatnonzero(self.geometry_ids == geometry_id)[0])

    def hull_vertices(self, g: int) -> np.ndarray:
        """(K, 3) hull vertices of packed geometry ``g``, joint frame."""
        return self.vertices[self.offsets[g]:self.offsets[g + 1]]


def hull_points(points: np.ndarray) -> np.ndarray:
    """(K, 3) the vertices of the convex hull of ``points`` (M, 3).

    A flat or degenerate point set (qhull cannot build a 3-D hull) keeps all its distinct points:
    the support function over them is still the one of their hull.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    try:
        return np.ascontiguousarray(points[np.sort(ConvexHull(points).vertices)])
    except (QhullError, ValueError):
        return np.ascontiguousarray(np.unique(points, axis=0))


def hull_graph(points: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """Hull vertices (K, 3) of ``points`` (M, 3) and, per vertex, its neighbours' rows (in 0..K-1).

    The neighbour lists are empty for a flat or degenerate point set and for fewer than
    :data:`MIN_CLIMB` vertices.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        verts = np.ascontiguousarray(np.unique(points, axis=0))
        return verts, [np.zeros(0, dtype=np.int64)] * len(verts)
    keep = np.sort(hull.vertices)
    verts = np.ascontiguousarray(points[keep])
    if len(keep) < MIN_CLIMB:
        return verts, [np.zeros(0, dtype=np.int64)] * len(verts)
    position = np.full(len(points), -1, dtype=np.int64)
    position[keep] = np.arange(len(keep))
    tri = position[hull.simplices]
    edges = np.vstack([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    edges = np.unique(np.vstack([edges, edges[:, ::-1]]), axis=0)
    starts = np.searchsorted(edges[:, 0], np.arange(len(keep) + 1))
    return verts, [edges[starts[i]:starts[i + 1], 1] for i in range(len(keep))]


def build_hulls(robot: Robot) -> Hulls:
    """Convex hulls of every collision geometry of ``robot``'s links (``robot.links`` order).

    Returns
    -------
    Hulls with ``G`` = the number of geometry objects of the links in ``robot.links``.
    """
    ids = [g for link in robot.links for g in robot.geometry_ids(link)]
    blocks: list[np.ndarray] = []
    joints: list[int] = []
    centers: list[np.ndarray] = []
    radii: list[float] = []
    nbrs: list[np.ndarray] = []
    base = 0
    for gid in ids:
        obj = robot.collision_model.geometryObjects[gid]
        local, graph = hull_graph(geometry_vertices(obj.geometry))
        nbrs.extend(g + base for g in graph)
        base += len(local)
        m = obj.placement  # geometry frame in its parent joint's frame
        verts = np.ascontiguousarray(local @ np.asarray(m.rotation).T + np.asarray(m.translation))
        lo, hi = verts.min(axis=0), verts.max(axis=0)
        c = 0.5 * (lo + hi)
        # a little slack so that rounding never makes the sphere test reject a touching pair
        r = float(np.sqrt(((verts - c) ** 2).sum(axis=1)).max()) * (1 + 1e-12) + 1e-12
        blocks.append(verts)
        joints.append(int(obj.parentJoint))
        centers.append(c)
        radii.append(r)
    offsets = np.zeros(len(ids) + 1, dtype=np.int64)
    offsets[1:] = np.cumsum([len(b) for b in blocks])
    nbr_offsets = np.zeros(base + 1, dtype=np.int64)
    nbr_offsets[1:] = np.cumsum([len(g) for g in nbrs])
    directions = directory_directions()
    directory = [offsets[g] + np.argmax(b @ directions.T, axis=0) for g, b in enumerate(blocks)]
    nbrs.extend(directory)
    return Hulls(
        vertices=np.ascontiguousarray(np.vstack(blocks)) if blocks else np.zeros((0, 3)),
        offsets=offsets,
        joint=np.array(joints, dtype=np.int64),
        center=np.array(centers, dtype=np.float64).reshape(-1, 3),
        radius=np.array(radii, dtype=np.float64),
        geometry_ids=np.array(ids, dtype=np.int64),
        neighbors=np.concatenate(nbrs).astype(np.int64) if nbrs else np.zeros(0, dtype=np.int64),
        neighbor_offsets=nbr_offsets,
    )


def coal_convex(points: np.ndarray) -> coal.Convex:
    """A ``coal.Convex`` for the convex hull of ``points`` (K, 3) (coal's own qhull call)."""
    vec = coal.StdVec_Vec3s()
    vec.extend(list(np.asarray(points, dtype=np.float64).reshape(-1, 3)))
    return coal.Convex.convexHull(vec, False, None)


def coal_hulls(hulls: Hulls) -> list[coal.Convex]:
    """One ``coal.Convex`` per packed geometry, in its joint's frame (the test and bench oracle)."""
    return [coal_convex(hulls.hull_vertices(g)) for g in range(hulls.n_geometries)]


__all__ = ["DIRECTORY_SIZE", "MIN_CLIMB", "Hulls", "build_hulls", "coal_convex", "coal_hulls", "directory_directions",
           "hull_graph", "hull_points"]
