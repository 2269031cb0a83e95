"""Shapes that cover a link's MESH, not its convex hull (``fit(robot, cover="mesh")``).

coal treats a collision mesh as its triangles (a surface) and a primitive (box, cylinder, sphere)
as a solid. A union of convex shapes contains that geometry when every **piece** lies inside one
shape of the union: a triangle whose three vertices are in one convex shape lies in it, and so
does a primitive whose covering vertices (:func:`elcaps.robot.primitives.geometry_vertices`) are
in one shape. So a non-convex link may be covered by several shapes that follow the mesh and leave
its concavities empty; the union no longer contains the link's convex hull.

Pieces are grouped by recursive bisection: the group whose shape is largest is cut by a plane
normal to one of its principal axes (or by 2-means on the piece centroids), each piece going to
the side of its centroid; a cut is kept when it lowers the half-space violation (clearance and
separator half-spaces, as in :mod:`.multi`) or the summed volume by at least :data:`MIN_GAIN`.
Then each group drops the pieces that another shape already contains and is refitted (it can only
shrink), and :func:`certify_pieces` grows a shape for any piece left without one, until every
piece is owned. :func:`uncovered_pieces` is the certificate: it is checked on every triangle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..geometry.shapes import Shape
from ..robot.primitives import geometry_vertices
from .capsule import principal_axes
from .multi import VIOLATION_TOL, _cell_hull, best_shape
from .verify import enclose, normalised_radius, union_violation

COVERS = ("hull", "mesh")
MIN_GAIN = 0.10  # a cut must lower the summed volume by this fraction (or lower the violation)
PRUNE_ROUNDS = 2


@dataclass(frozen=True)
class Pieces:
    """A link's collision geometry as pieces that must each lie inside one convex shape.

    ``vertices`` (K, 3) is the link's vertex array (``robot.vertices(link)``, link frame);
    ``triangles`` (T, 3) vertex indices of the mesh triangles (a vertex no triangle uses is a
    degenerate triangle ``(i, i, i)``); ``solids`` the vertex indices of each primitive (a box's 8
    corners, ...), each of which must lie in a single shape as a whole.
    """

    vertices: np.ndarray
    triangles: np.ndarray
    solids: tuple[np.ndarray, ...]

    @property
    def count(self) -> int:
        return len(self.triangles) + len(self.solids)

    def members(self, i: int) -> np.ndarray:
        """Vertex indices of piece ``i`` (triangles first, then solids)."""
        t = len(self.triangles)
        return self.triangles[i] if i < t else self.solids[i - t]

    def centroids(self) -> np.ndarray:
        """(count, 3) centroid of each piece's vertices."""
        c = self.vertices[self.triangles].mean(axis=1)
        if not self.solids:
            return c
        return np.vstack([c, np.array([self.vertices[s].mean(axis=0) for s in self.solids])])

    def vertex_indices(self, group: np.ndarray) -> np.ndarray:
        """Unique vertex indices used by the pieces ``group`` (indices into the pieces)."""
        t = len(self.triangles)
        tri = group[group < t]
        parts = [self.triangles[tri].ravel()] + [self.solids[i - t] for i in group[group >= t]]
        return np.unique(np.concatenate(parts)) if parts else np.zeros(0, dtype=np.int64)


def link_pieces(robot: Any, link: str) -> Pieces:
    """The pieces of ``link`` (see :class:`Pieces`), indexed into ``robot.vertices(link)``."""
    vertices = np.asarray(robot.vertices(link), dtype=np.float64)
    tris, solids, offset = [], [], 0
    for gid in robot.geometry_ids(link):
        geom = robot.collision_model.geometryObjects[gid].geometry
        n = len(geometry_vertices(geom))
        if hasattr(geom, "tri_indices") and geom.num_tris > 0:
            t = np.array([[tr[0], tr[1], tr[2]] for tr in (geom.tri_indices(i) for i in range(geom.num_tris))],
                         dtype=np.int64)
            unused = np.setdiff1d(np.arange(n), t.ravel())
            tris += [t + offset, np.repeat(unused[:, None] + offset, 3, axis=1)]
        else:
            solids.append(np.arange(offset, offset + n, dtype=np.int64))
        offset += n
    if offset != len(vertices):  # pragma: no cover - the robot's vertex array is built the same way
        raise RuntimeError(f"{link}: pieces index {offset} vertices, the link has {len(vertices)}")
    triangles = np.vstack(tris) if tris else np.zeros((0, 3), dtype=np.int64)
    return Pieces(vertices, triangles, tuple(solids))


def _inside(shapes: Sequence[Shape], pieces: Pieces) -> np.ndarray:
    """(S, count) bool: piece i lies inside shape s (every vertex of it does)."""
    t = len(pieces.triangles)
    out = np.zeros((len(shapes), pieces.count), dtype=bool)
    for s, shape in enumerate(shapes):
        v = shape.contains(pieces.vertices)  # the verdict on the whole array (see multi.certify_union)
        out[s, :t] = v[pieces.triangles].all(axis=1)
        for j, solid in enumerate(pieces.solids):
            out[s, t + j] = bool(v[solid].all())
    return out


def uncovered_pieces(shapes: Sequence[Shape], pieces: Pieces) -> np.ndarray:
    """Indices of the pieces that no single shape of ``shapes`` contains (empty: certified)."""
    if not shapes:
        return np.arange(pieces.count)
    return np.flatnonzero(~_inside(shapes, pieces).any(axis=0))


def certify_pieces(shapes: list[Shape], pieces: Pieces) -> list[Shape]:
    """Grow shapes until every piece lies inside one of them; each orphan piece goes to the shape
    that needs the least growth for it (normalised radius of its farthest vertex)."""
    out = list(shapes)
    tiny = 1e-12 * max(float(np.ptp(pieces.vertices, axis=0).max()), 1e-9)
    for attempt in range(12):
        orphans = uncovered_pieces(out, pieces)
        if len(orphans) == 0:
            return out
        need = np.empty((len(out), len(orphans)))
        for s, shape in enumerate(out):
            rho = normalised_radius(shape, pieces.vertices)
            need[s] = [rho[pieces.members(int(i))].max() for i in orphans]
        owner = need.argmin(axis=0)
        for s in np.unique(owner):
            idx = pieces.vertex_indices(orphans[owner == s])
            grown = enclose(out[s], pieces.vertices[idx])
            out[s] = grown if grown is not out[s] else grown.inflated(tiny * 10.0 ** attempt)
    raise RuntimeError("mesh cover could not be certified")  # pragma: no cover - would be a bug


def _fit_group(pieces: Pieces, group: np.ndarray, kinds: Sequence[str], planes: np.ndarray | None,
               full: bool = False) -> Shape:
    pts = pieces.vertices[pieces.vertex_indices(group)]
    return best_shape(_cell_hull(pts), kinds, planes, full=full)


def _score(shapes: Sequence[Shape], planes: np.ndarray | None) -> tuple[float, float]:
    v = union_violation(list(shapes), planes)
    return (v if v > VIOLATION_TOL else 0.0, float(sum(s.volume for s in shapes)))


def _cuts(pieces: Pieces, group: np.ndarray, centroids: np.ndarray) -> list[np.ndarray]:
    """Candidate bisections of ``group``: boolean masks (one side) over the group's pieces."""
    c = centroids[group]
    out = []
    for axis in principal_axes(pieces.vertices[pieces.vertex_indices(group)]):
        p = c @ axis
        for cut in (0.5 * (p.min() + p.max()), float(np.median(p))):
            out.append(p <= cut)
    # 2-means on the centroids, started from the two ends of the main axis
    p = c @ principal_axes(c)[0]
    m = np.stack([c[int(np.argmin(p))], c[int(np.argmax(p))]])
    for _ in range(20):
        side = np.linalg.norm(c - m[0], axis=1) <= np.linalg.norm(c - m[1], axis=1)
        if side.all() or not side.any():
            break
        m_new = np.stack([c[side].mean(axis=0), c[~side].mean(axis=0)])
        if np.allclose(m_new, m):
            break
        m = m_new
    out.append(side)
    return [s for s in out if 0 < s.sum() < len(s)]


def _prune(shapes: list[Shape], groups: list[np.ndarray], pieces: Pieces, kinds: Sequence[str],
           planes: np.ndarray | None) -> None:
    """Each group drops the pieces another shape already contains and is refitted on the rest."""
    for _ in range(PRUNE_ROUNDS):
        changed = False
        for g in range(len(groups)):
            others = [s for k, s in enumerate(shapes) if k != g]
            if not others:
                return
            owned = _inside(others, pieces).any(axis=0)
            keep = groups[g][~owned[groups[g]]]
            if len(keep) == len(groups[g]) or len(keep) == 0:
                continue
            shape = _fit_group(pieces, keep, kinds, planes)
            if _score([shape], planes) <= _score([shapes[g]], planes):
                groups[g], shapes[g] = keep, shape
                changed = True
        if not changed:
            return


def fit_mesh_cover(pieces: Pieces, kinds: Sequence[str], max_shapes: int,
                   planes: np.ndarray | None = None) -> list[Shape]:
    """Shapes (at most ``max_shapes``) whose union contains every piece of ``pieces``.

    ``planes`` (P, 4) half-spaces ``n·x ≤ o`` (link frame) the shapes should keep to, as in
    :func:`.multi.fit_link_shapes`. The result is certified on every piece (every triangle).
    """
    everything = np.arange(pieces.count)
    centroids = pieces.centroids()
    groups = [everything]
    shapes = [_fit_group(pieces, everything, kinds, planes, full=True)]
    final = [False]
    while len(shapes) < max_shapes:
        open_ = [g for g in range(len(groups)) if not final[g] and len(groups[g]) > 1]
        if not open_:
            break
        g = max(open_, key=lambda k: (union_violation([shapes[k]], planes) > VIOLATION_TOL, shapes[k].volume))
        parent = _score([shapes[g]], planes)
        best: tuple[tuple[float, float], list[np.ndarray], list[Shape]] | None = None
        for side in _cuts(pieces, groups[g], centroids):
            parts = [groups[g][side], groups[g][~side]]
            cand = [_fit_group(pieces, p, kinds, planes) for p in parts]
            score = _score(cand, planes)
            if best is None or score < best[0]:
                best = (score, parts, cand)
        if best is None:
            final[g] = True
            continue
        (viol, vol), parts, cand = best
        if viol < parent[0] - VIOLATION_TOL or (viol <= parent[0] + VIOLATION_TOL
                                                and vol < (1.0 - MIN_GAIN) * parent[1]):
            groups[g:g + 1], shapes[g:g + 1], final[g:g + 1] = parts, cand, [False, False]
        else:
            final[g] = True
    _prune(shapes, groups, pieces, kinds, planes)
    return certify_pieces(shapes, pieces)


def check_cover(value: object) -> str:
    """Validate a ``cover`` argument (``"hull"`` or ``"mesh"``)."""
    from ..errors import InvalidValueError

    if not isinstance(value, str) or value not in COVERS:
        raise InvalidValueError("cover", value, "'hull' or 'mesh'")
    return value
