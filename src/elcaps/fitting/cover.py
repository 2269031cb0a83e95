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
from .refine import GAP_SHARE, MIN_MARGIN
from .verify import enclose, normalised_radius, support_many

COVERS = ("hull", "mesh")
MIN_GAIN = 0.10  # a cut must lower the summed volume by this fraction ...
CROSSING_GAIN = 1e-3  # ... or the half-spaces' crossing by this much (metres, weighted)
CROSSING_CUTS = 3  # cuts along the most crossed half-spaces tried per split
BITE_RADIUS = 0.06  # metres: the part of a group near a half-space's contact point, cut off alone
MAX_GROWTH = 1.10  # a cut may not raise the summed volume more than this factor
BLOAT = 1.5  # a group's shape keeps to its half-spaces only if that costs less volume than this factor
PRUNE_ROUNDS = 2
MAX_EDGE = 0.02  # metres: longer triangle edges are split (a split triangle may straddle two shapes)
SUBDIVISIONS = 12  # rounds of edge splitting at most (each halves the longest edge)


@dataclass(frozen=True)
class Pieces:
    """A link's collision geometry as pieces that must each lie inside one convex shape.

    ``vertices`` (K, 3) is the link's vertex array (``robot.vertices(link)``, link frame, then the
    midpoints added by :func:`subdivide`);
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

    def all_of(self, flags: np.ndarray) -> np.ndarray:
        """(count,) bool per piece: all its vertices have ``flags`` (K,) set."""
        out = flags[self.triangles].all(axis=1)
        if not self.solids:
            return out
        return np.concatenate([out, [bool(flags[s].all()) for s in self.solids]])

    def vertex_indices(self, group: np.ndarray) -> np.ndarray:
        """Unique vertex indices used by the pieces ``group`` (indices into the pieces)."""
        t = len(self.triangles)
        tri = group[group < t]
        parts = [self.triangles[tri].ravel()] + [self.solids[i - t] for i in group[group >= t]]
        return np.unique(np.concatenate(parts)) if parts else np.zeros(0, dtype=np.int64)


def link_pieces(robot: Any, link: str, max_edge: float = MAX_EDGE) -> Pieces:
    """The pieces of ``link`` (see :class:`Pieces`): its triangles (indices into
    ``robot.vertices(link)``), long ones split by :func:`subdivide`, and its primitives."""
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
    vertices, triangles = subdivide(vertices, triangles, max_edge)
    return Pieces(vertices, triangles, tuple(solids))


def subdivide(vertices: np.ndarray, triangles: np.ndarray, max_edge: float = MAX_EDGE
              ) -> tuple[np.ndarray, np.ndarray]:
    """Split every triangle (T, 3) with an edge longer than ``max_edge`` at that edge's midpoint,
    until none is: the halves cover the triangle exactly, so a union of convex shapes that holds
    each half in one shape holds the triangle. Midpoints are appended to ``vertices`` (K, 3)."""
    verts = [vertices]
    count = len(vertices)
    done = []
    for _ in range(SUBDIVISIONS):
        p = np.concatenate(verts)[triangles]  # (T, 3, 3)
        edges = np.stack([np.linalg.norm(p[:, 1] - p[:, 0], axis=1), np.linalg.norm(p[:, 2] - p[:, 1], axis=1),
                          np.linalg.norm(p[:, 0] - p[:, 2], axis=1)], axis=1)
        longest = edges.argmax(axis=1)
        split = edges.max(axis=1) > max_edge
        done.append(triangles[~split])
        if not split.any():
            break
        t = triangles[split]
        k = longest[split]
        # rotate each triangle so that its longest edge is (v0, v1)
        i0 = t[np.arange(len(t)), k]
        i1 = t[np.arange(len(t)), (k + 1) % 3]
        i2 = t[np.arange(len(t)), (k + 2) % 3]
        all_v = np.concatenate(verts)
        mids = 0.5 * (all_v[i0] + all_v[i1])
        im = np.arange(count, count + len(t))
        verts.append(mids)
        count += len(t)
        triangles = np.vstack([np.column_stack([i0, im, i2]), np.column_stack([im, i1, i2])])
    else:
        done.append(triangles)
    return np.concatenate(verts), np.vstack(done) if done else triangles


def _inside(shapes: Sequence[Shape], pieces: Pieces) -> np.ndarray:
    """(S, count) bool: piece i lies inside shape s (every vertex of it does)."""
    out = np.zeros((len(shapes), pieces.count), dtype=bool)
    for s, shape in enumerate(shapes):
        # the verdict on the whole array (see multi.certify_union)
        out[s] = pieces.all_of(np.asarray(shape.contains(pieces.vertices), dtype=bool))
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


class _Planes:
    """Half-spaces for a mesh cover: rows ``(n, o)`` (P, 4) and their contact points (P, 3),
    NaN for a half-space that concerns every piece (clearance and separator planes, which contain
    the link's hull). A half-space *binds* a group whose pieces all lie in it; it *concerns* a
    group with a piece within :data:`.mesh_refine.CONTACT_RADIUS` of its contact point."""

    def __init__(self, planes: np.ndarray | None) -> None:
        arr = np.zeros((0, 8)) if planes is None else np.asarray(planes, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] not in (4, 8):
            raise ValueError(f"planes of shape {arr.shape}, expected (P, 4) or (P, 8)")
        if arr.shape[1] == 4:
            arr = np.column_stack([arr, np.full((len(arr), 4), np.nan)])
        self.rows = arr[:, :4]
        self.contacts = arr[:, 4:7]
        self.local = ~np.isnan(self.contacts[:, 0])
        # a mesh half-space binds a group with at least this room over the group's own support
        # (as :func:`.refine.reduce_planes` floors the margins: no smooth shape hugs closer)
        self.floor = np.where(self.local, np.minimum(MIN_MARGIN, GAP_SHARE * np.nan_to_num(arr[:, 7])), 0.0)

    def binding(self, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(bound (P,) bool, rows (P, 4) with each bound mesh half-space moved out to the floor)."""
        if not len(self):
            return np.zeros(0, dtype=bool), self.rows
        n = self.rows[:, :3]
        h = (vertices @ n.T).max(axis=0)
        bound = h <= self.rows[:, 3] + 1e-12
        rows = self.rows.copy()
        scale = np.linalg.norm(n, axis=1)
        rows[:, 3] = np.maximum(rows[:, 3], h + scale * self.floor)
        return bound, rows

    def __len__(self) -> int:
        return len(self.rows)

    def near(self, centroids: np.ndarray) -> np.ndarray:
        """(P,) bool: the half-space concerns pieces with these centroids (C, 3)."""
        from .mesh_refine import CONTACT_RADIUS

        out = np.ones(len(self), dtype=bool)
        if self.local.any() and len(centroids):
            c = self.contacts[self.local]
            d2 = ((centroids[:, None, :] - c[None, :, :]) ** 2).sum(axis=-1).min(axis=0)
            out[self.local] = d2 <= CONTACT_RADIUS ** 2
        return out


@dataclass
class _Group:
    pieces: np.ndarray  # indices into the link's pieces
    shape: Shape
    crossing: np.ndarray  # (P,) how far the shape crosses each half-space that concerns the group
    volume: float
    final: bool = False


def _fit_group(pieces: Pieces, group: np.ndarray, kinds: Sequence[str], planes: _Planes,
               centroids: np.ndarray, full: bool = False) -> _Group:
    pts = pieces.vertices[pieces.vertex_indices(group)]
    bound, rows = planes.binding(pts)
    hull = _cell_hull(pts)
    shape = best_shape(hull, kinds, None, full=full)
    if bound.any():  # keeping to the half-spaces may cost volume, but not much more (else no use)
        kept = best_shape(hull, kinds, rows[bound], full=full)
        if kept.volume <= BLOAT * shape.volume:
            shape = kept
        else:
            bound = np.zeros_like(bound)
    return _measure(shape, group, bound, rows, planes, centroids)


def _measure(shape: Shape, group: np.ndarray, bound: np.ndarray, rows: np.ndarray, planes: _Planes,
             centroids: np.ndarray) -> _Group:
    crossing = np.zeros(len(planes))
    if len(planes):
        n = planes.rows[:, :3]
        h = np.einsum("ij,ij->i", support_many(shape, n), n)
        offset = np.where(bound, rows[:, 3], planes.rows[:, 3])
        crossing = np.where(planes.near(centroids[group]), np.maximum(h - offset, 0.0), 0.0)
    return _Group(group, shape, crossing, float(shape.volume))


def cover_score(shapes: Sequence[Shape], pieces: Pieces, planes: np.ndarray | None) -> tuple[float, float]:
    """(half-space crossing, summed volume) of ``shapes`` that cover ``pieces``, each shape judged
    on the pieces it owns (the first shape containing each): lower is better."""
    pl = _Planes(planes)
    centroids = pieces.centroids()
    owner = _inside(shapes, pieces).argmax(axis=0)
    groups = []
    for s, shape in enumerate(shapes):
        group = np.flatnonzero(owner == s)
        if len(group) == 0:
            groups.append(_Group(group, shape, np.zeros(len(pl)), float(shape.volume)))
            continue
        bound, rows = pl.binding(pieces.vertices[pieces.vertex_indices(group)])
        groups.append(_measure(shape, group, bound, rows, pl, centroids))
    return _score(groups)


def _score(groups: Sequence[_Group]) -> tuple[float, float]:
    """(crossing of the union, summed volume); a half-space crossed by two groups counts once."""
    cross = float(np.max([g.crossing for g in groups], axis=0).sum()) if len(groups[0].crossing) else 0.0
    return (cross if cross > VIOLATION_TOL else 0.0, float(sum(g.volume for g in groups)))


def _cuts(pieces: Pieces, group: _Group, centroids: np.ndarray, planes: _Planes) -> list[np.ndarray]:
    """Candidate bisections of ``group``: boolean masks (one side) over the group's pieces."""
    c = centroids[group.pieces]
    out = []
    for axis in principal_axes(pieces.vertices[pieces.vertex_indices(group.pieces)]):
        p = c @ axis
        for cut in (0.5 * (p.min() + p.max()), float(np.median(p))):
            out.append(p <= cut)
    # 2-means on the centroids, started from the two ends of the main axis
    p = c @ principal_axes(c)[0]
    m = np.stack([c[int(np.argmin(p))], c[int(np.argmax(p))]])
    side = np.ones(len(c), dtype=bool)
    for _ in range(20):
        side = np.linalg.norm(c - m[0], axis=1) <= np.linalg.norm(c - m[1], axis=1)
        if side.all() or not side.any():
            break
        m_new = np.stack([c[side].mean(axis=0), c[~side].mean(axis=0)])
        if np.allclose(m_new, m):
            break
        m = m_new
    out.append(side)
    # the pieces inside a half-space the group crosses, apart from the others (the inside part can
    # then keep to it); the most crossed half-spaces first
    for k in np.argsort(group.crossing)[::-1][:CROSSING_CUTS]:
        if group.crossing[k] <= VIOLATION_TOL:
            break
        n, o = planes.rows[k, :3], planes.rows[k, 3]
        inside = pieces.all_of(pieces.vertices @ n <= o + 1e-12)[group.pieces]
        out.append(inside)
        if planes.local[k]:  # the part near the contact point, alone (a bite off the link's end)
            near = np.linalg.norm(c - planes.contacts[k], axis=1) <= BITE_RADIUS
            out += [near, near & inside]
    return [s for s in out if 0 < s.sum() < len(s)]


def _prune(groups: list[_Group], pieces: Pieces, kinds: Sequence[str], planes: _Planes,
           centroids: np.ndarray) -> None:
    """Each group drops the pieces another shape already contains and is refitted on the rest."""
    for _ in range(PRUNE_ROUNDS):
        changed = False
        for g in range(len(groups)):
            others = [x.shape for k, x in enumerate(groups) if k != g]
            if not others:
                return
            owned: np.ndarray = np.asarray(_inside(others, pieces).any(axis=0))
            keep = groups[g].pieces[~owned[groups[g].pieces]]
            if len(keep) == len(groups[g].pieces) or len(keep) == 0:
                continue
            new = _fit_group(pieces, keep, kinds, planes, centroids)
            if _score([new]) <= _score([groups[g]]):
                groups[g] = new
                changed = True
        if not changed:
            return


def fit_mesh_cover(pieces: Pieces, kinds: Sequence[str], max_shapes: int,
                   planes: np.ndarray | None = None) -> list[Shape]:
    """Shapes (at most ``max_shapes``) whose union contains every piece of ``pieces``.

    ``planes``: half-spaces ``n·x ≤ o`` (link frame) the shapes should keep to, (P, 4) rows
    (every group, as in :func:`.multi.fit_link_shapes`) or (P, 7) rows ``(n, o, contact)`` from
    :mod:`.mesh_refine` (NaN contact: every group). The result is certified on every piece.
    """
    pl = _Planes(planes)
    centroids = pieces.centroids()
    groups = [_fit_group(pieces, np.arange(pieces.count), kinds, pl, centroids, full=True)]
    while len(groups) < max_shapes:
        open_ = [k for k, g in enumerate(groups) if not g.final and len(g.pieces) > 1]
        if not open_:
            break
        k = max(open_, key=lambda j: (float(groups[j].crossing.sum()) > VIOLATION_TOL,
                                      float(groups[j].crossing.sum()), groups[j].volume))
        parent = _score([groups[k]])
        best: tuple[tuple[float, float], list[_Group]] | None = None
        for side in _cuts(pieces, groups[k], centroids, pl):
            cand = [_fit_group(pieces, groups[k].pieces[m], kinds, pl, centroids) for m in (side, ~side)]
            score = _score(cand)
            if score[1] > MAX_GROWTH * parent[1]:
                continue  # two large overlapping shapes: more volume where the pair meets
            if best is None or score < best[0]:
                best = (score, cand)
        if best is None:
            groups[k].final = True
            continue
        (cross, vol), cand = best
        if cross < parent[0] - CROSSING_GAIN or (cross <= parent[0] + VIOLATION_TOL
                                                 and vol < (1.0 - MIN_GAIN) * parent[1]):
            groups[k:k + 1] = cand
        else:
            groups[k].final = True
    _prune(groups, pieces, kinds, pl, centroids)
    return certify_pieces([g.shape for g in groups], pieces)


def check_cover(value: object) -> str:
    """Validate a ``cover`` argument (``"hull"`` or ``"mesh"``)."""
    from ..errors import InvalidValueError

    if not isinstance(value, str) or value not in COVERS:
        raise InvalidValueError("cover", value, "'hull' or 'mesh'")
    return value
