"""Several shapes per link where one cannot be tight: recursive plane splits of the convex hull.

A link's convex hull ``H`` is cut by planes into convex cells (``H ∩ half-spaces``); each cell
gets its own shape enclosing the cell's vertices (the hull vertices on its side plus the points
where hull edges cross the cutting planes). The cells cover ``H``, so the union of the shapes
contains the whole hull, hence every mesh point of the link, not only its vertices.

A shape's *overshoot* is the largest distance from a point of it to ``H``
(:func:`.verify.overshoot`). Starting from the least-volume shape, the cell whose shape
overshoots most (or crosses a clearance half-space, :mod:`.clearance`) is split while that is
so and the link has fewer than ``max_shapes`` shapes. Candidate cuts are normal to the cell's
two main principal axes through its middle (plus, for a cell crossing a clearance half-space,
cuts parallel to it); the cells' shapes are fitted to stay within the tolerance (support
half-spaces of weight :data:`TOLERANCE_WEIGHT` in :data:`TOLERANCE_DIRECTIONS` directions). A
cut is kept if it removes clearance violation, or lowers the worst overshoot by at least 1 mm;
where no cut does with the cells fitted to the tolerance, the cuts are fitted again to 2 and 4
times the tolerance and then to none (a tolerance tighter than the cells can keep used to stop
the split at once: panda's forearm got 2 shapes overshooting 27 mm at 5 mm, 5 and 16 mm at 10 mm).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ..geometry.shapes import Shape
from ._kernels import fibonacci_directions
from .capsule import principal_axes
from .prepare import as_points, hull_vertices, pad_degenerate
from .single import fit_kinds
from .verify import enclose, normalised_radius, overshoot, plane_violation, support_many, union_violation

MAX_SHAPES = 4
TOLERANCE_DIRECTIONS = 48
TOLERANCE_WEIGHT = 0.1


VIOLATION_TOL = 1e-4  # metres of half-space violation regarded as none
TOLERANCE_FACTORS = (0.9, 2.0, 4.0)  # the cells' shapes keep within these times max_overshoot, in turn (_split)


@dataclass(eq=False)
class Cell:
    """A convex cell of a link's hull: its vertices (K, 3), its shape, that shape's overshoot (m)
    and its half-space violation (m)."""

    points: np.ndarray
    shape: Shape
    overshoot: float
    violation: float = 0.0
    final: bool = False

    def bad(self, max_overshoot: float) -> bool:
        return self.violation > VIOLATION_TOL or self.overshoot > max_overshoot


def _key(shape: Shape, planes: np.ndarray | None) -> tuple[float, float]:
    v = plane_violation(shape, planes)
    return (v if v > VIOLATION_TOL else 0.0, shape.volume)


def best_shape(points: np.ndarray, kinds: Sequence[str], planes: np.ndarray | None = None,
               full: bool = True) -> Shape:
    """Least-volume shape of the given kinds enclosing ``points`` (K, 3); shapes that keep to the
    half-spaces ``planes`` (P, 4) come first.

    With ``full=False`` (cells of a split) and the elliptical capsule among ``kinds``, the
    circular capsule is not searched separately (the elliptical capsule contains its family).
    """
    if not full and "elliptical_capsule" in kinds and len(kinds) > 1:
        kinds = [k for k in kinds if k != "capsule"]
        return min(fit_kinds(points, kinds, planes, capsule_start=False).values(), key=lambda s: _key(s, planes))
    return min(fit_kinds(points, kinds, planes).values(), key=lambda s: _key(s, planes))


def clip(points: np.ndarray, normal: np.ndarray, offset: float) -> tuple[np.ndarray, np.ndarray] | None:
    """Split conv(``points``) (K, 3) by the plane ``normal·x = offset``.

    Returns the vertex sets (each (·, 3)) of the two closed sides, or None when the plane
    misses the hull or the hull is degenerate.
    """
    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        return None
    side = points @ normal - offset
    if side.min() >= 0 or side.max() <= 0:
        return None
    tri = hull.simplices
    edges = np.unique(np.sort(np.vstack([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [0, 2]]]), axis=1), axis=0)
    si, sj = side[edges[:, 0]], side[edges[:, 1]]
    cross = (si * sj) < 0
    i, j = edges[cross, 0], edges[cross, 1]
    t = (side[i] / (side[i] - side[j]))[:, None]
    cut = points[i] + t * (points[j] - points[i])
    used = np.unique(hull.simplices)
    v = points[used]
    sv = side[used]
    below = np.vstack([v[sv <= 0], cut])
    above = np.vstack([v[sv >= 0], cut])
    return below, above


def _cell_hull(points: np.ndarray) -> np.ndarray:
    scale = max(float(np.ptp(points, axis=0).max()), 1e-12)
    centre = points.mean(axis=0)
    q = pad_degenerate((points - centre) / scale)
    return centre + scale * hull_vertices(q)


def _candidates(cell: Cell, planes: np.ndarray | None) -> list[tuple[np.ndarray, float]]:
    """Cutting planes (normal, offset) to try on ``cell``."""
    pts = cell.points
    out = []
    for axis in principal_axes(pts)[:2]:
        proj = pts @ axis
        out.append((axis, 0.5 * (proj.min() + proj.max())))
    if planes is not None and len(planes) and cell.violation > VIOLATION_TOL:
        # cut off the slab next to the most violated half-space
        h = np.einsum("ij,ij->i", support_many(cell.shape, planes[:, :3]), planes[:, :3]) - planes[:, 3]
        n = planes[int(np.argmax(h)), :3]
        proj = pts @ n
        for frac in (0.5, 0.75):
            out.append((n, proj.min() + frac * (proj.max() - proj.min())))
    return out


def tolerance_planes(hull: np.ndarray, tol: float, n: int = TOLERANCE_DIRECTIONS,
                     weight: float = TOLERANCE_WEIGHT) -> np.ndarray:
    """Half-spaces ``d·x ≤ h_hull(d) + tol`` (n, 4) for ``n`` directions: a shape inside all of
    them overshoots the hull by about ``tol`` at most (exactly so in those directions).

    Rows are scaled by ``weight`` (support functions are positively homogeneous, so the
    half-space is the same and its violation counts ``weight`` times): clearance half-spaces,
    weight 1, take precedence.
    """
    dirs = fibonacci_directions(n, False)
    return weight * np.column_stack([dirs, (dirs @ hull.T).max(axis=1) + tol])


def _best_cut(cell: Cell, link_hull: np.ndarray, kinds: Sequence[str], planes: np.ndarray | None,
              fit_planes: np.ndarray | None, max_overshoot: float
              ) -> tuple[tuple[float, float, float], Cell, Cell] | None:
    """The best of :func:`_candidates`' cuts of ``cell``, its cells' shapes fitted to ``fit_planes``:
    (score, cell, cell), the score (half-space violation, worst overshoot, volume) least first."""
    best: tuple[tuple[float, float, float], Cell, Cell] | None = None
    for normal, offset in _candidates(cell, planes):
        parts = clip(cell.points, normal, offset)
        if parts is None:
            continue
        cells = []
        for pts in parts:
            pts = _cell_hull(pts)
            shape = best_shape(pts, kinds, fit_planes, full=False)
            cells.append(Cell(pts, shape, overshoot(shape, link_hull), plane_violation(shape, planes)))
        viol = union_violation([c.shape for c in cells], planes)
        score = (viol if viol > VIOLATION_TOL else 0.0, max(max(c.overshoot for c in cells), max_overshoot),
                 sum(c.shape.volume for c in cells))
        if best is None or score < best[0]:
            best = (score, cells[0], cells[1])
    return best


def _split(cell: Cell, link_hull: np.ndarray, kinds: Sequence[str], planes: np.ndarray | None,
           max_overshoot: float) -> tuple[Cell, Cell] | None:
    """Two cells replacing ``cell``, or None where no cut helps.

    The cells' shapes are fitted to keep within 0.9 times the tolerance (:func:`tolerance_planes`), and,
    where that finds no cut that helps, within 2 and 4 times it, then as plain least-volume shapes: a
    tolerance tighter than the cells can keep (their support half-spaces only weigh against volume)
    would otherwise stop the split at once, and a tighter ``max_overshoot`` would fit looser than a
    looser one.
    """

    def with_tolerance(f: float) -> np.ndarray:
        tp = tolerance_planes(link_hull, f * max_overshoot)
        return tp if planes is None or len(planes) == 0 else np.vstack([planes, tp])

    factors = TOLERANCE_FACTORS if np.isfinite(max_overshoot) else ()
    parent = (cell.violation if cell.violation > VIOLATION_TOL else 0.0, max(cell.overshoot, max_overshoot),
              cell.shape.volume)
    for f in (*factors, None):  # None: no tolerance, the plain least-volume cells
        fit_planes = planes if f is None else with_tolerance(f)
        best = _best_cut(cell, link_hull, kinds, planes, fit_planes, max_overshoot)
        if best is None:
            return None
        (viol, worst, _), a, b = best
        if viol < parent[0] - VIOLATION_TOL:
            return a, b
        if viol <= parent[0] + VIOLATION_TOL and worst < parent[1] - 1e-3:
            return a, b
    return None


def _union_inside(shapes: list[Shape], vertices: np.ndarray) -> np.ndarray:
    inside = np.zeros(len(vertices), dtype=bool)
    for s in shapes:
        inside |= s.contains(vertices)
    return inside


def certify_union(shapes: list[Shape], vertices: np.ndarray) -> list[Shape]:
    """Make sure every vertex (K, 3) lies in at least one shape; grow the nearest shape otherwise.

    The verdict is always taken on the whole vertex array (a matrix product's rounding can
    depend on the array's size, so a point exactly on a surface may test inside in a subset and
    outside in the whole); a shape that its own growth does not change is inflated by a
    negligible length (1e-12 of the vertex spread, growing tenfold per try) until it does.
    """
    out = list(shapes)
    tiny = 1e-12 * max(float(np.ptp(vertices, axis=0).max()), 1e-9)
    for attempt in range(12):
        outside = ~_union_inside(out, vertices)
        if not outside.any():
            return out
        rho = np.stack([normalised_radius(s, vertices[outside]) for s in out])  # (S, K_out)
        nearest = rho.argmin(axis=0)
        for i in np.unique(nearest):
            grown = enclose(out[i], vertices[outside][nearest == i])
            out[i] = grown if grown is not out[i] else grown.inflated(tiny * 10.0 ** attempt)
    raise RuntimeError("enclosure could not be certified")  # pragma: no cover - would be a bug


def fit_link_shapes(vertices: np.ndarray, kinds: Sequence[str], max_overshoot: float | None,
                    max_shapes: int = MAX_SHAPES, planes: np.ndarray | None = None) -> list[Shape]:
    """Shapes for one link's vertices (K, 3): one least-volume shape, split while it overshoots.

    Parameters
    ----------
    vertices : (K, 3) the link's collision vertices.
    kinds : the shape kinds allowed (the least-volume one is used per cell).
    max_overshoot : metres a shape may stand outside the link's convex hull; ``None`` for one
        shape per link (unless ``planes`` need a split).
    max_shapes : the most shapes a link may get.
    planes : (P, 4) half-spaces ``n·x ≤ o`` (link frame) the shapes should keep to
        (:mod:`.clearance`); a cell whose shape crosses one is split like an overshooting one.
    """
    pts = as_points(vertices)
    link_hull = _cell_hull(pts)
    shape = best_shape(link_hull, kinds, planes)  # the caller certifies against every vertex
    tol = np.inf if max_overshoot is None else max_overshoot
    cells = [Cell(link_hull, shape, overshoot(shape, link_hull), plane_violation(shape, planes))]
    while len(cells) < max_shapes:
        open_cells = [c for c in cells if not c.final and c.bad(tol)]
        if not open_cells:
            break
        worst = max(open_cells, key=lambda c: (c.violation > VIOLATION_TOL, c.violation, c.overshoot))
        parts = _split(worst, link_hull, kinds, planes, tol)
        if parts is None:
            worst.final = True
            continue
        cells.remove(worst)
        cells.extend(parts)
    return certify_union([c.shape for c in cells], pts)
