"""Least-volume enclosing elliptical capsule (the paper's shape).

Parameters: a frame (3), the axis offset in the normal plane (2) and the cross-section's
semi-axes ``a``, ``b`` (2, log scale). For those, ``a`` and ``b`` are first scaled up until the
projected points lie in the ellipse, then the cap height ``c`` and the length are chosen jointly
for least volume (a convex one-dimensional problem, :func:`._kernels.ecaps_given_section`).

Starts: the best circular capsule (``a = b = c = r``), the minimum-volume ellipsoid along each
of its axes (length 0), and each principal axis with the minimum-area ellipse of the projected
points as cross-section. Nelder–Mead refines the best starts, then restarts once from the best.
Since the capsule and the ellipsoid are starts, the result is never larger than either.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, frame_from_axis
from ._kernels import KIND_ELLIPTICAL, ecaps_solve, nelder_mead, rotated
from .capsule import principal_axes
from .ellipsoid import mvee
from .prepare import PointSet

N_STARTS = 2
_STEP = np.array([0.12, 0.12, 0.2, 0.04, 0.04, 0.08, 0.08])


def _start_from_capsule(ps: PointSet, cap: Capsule) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p0 = (cap.p0 - ps.offset) / ps.scale
    p1 = (cap.p1 - ps.offset) / ps.scale
    axis = p1 - p0
    rot = frame_from_axis(axis) if axis @ axis > 1e-24 else np.eye(3)
    r = max(cap.radius / ps.scale, 1e-9)
    return rot, 0.5 * (p0 + p1), np.array([0.0, 0.0, 0.0, 0.0, 0.0, math.log(r), math.log(r)])


def _starts_from_ellipsoid(ps: PointSet, ell: Ellipsoid) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    c = (ell.center - ps.offset) / ps.scale
    radii = np.maximum(np.asarray(ell.radii) / ps.scale, 1e-9)
    out = []
    for perm in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):  # cyclic: det stays +1
        rot = np.ascontiguousarray(ell.rotation[:, perm])
        out.append((rot, c, np.array([0.0, 0.0, 0.0, 0.0, 0.0, math.log(radii[perm[0]]), math.log(radii[perm[1]])])))
    return out


def _full_weight_normals(pl: np.ndarray) -> np.ndarray:
    """Normals of the half-spaces of weight 1 (clearance planes; tolerance planes weigh less)."""
    if len(pl) == 0:
        return np.zeros((0, 3))
    norms = np.linalg.norm(pl[:, :3], axis=1)
    return pl[norms > 0.999, :3]


def _starts_from_sections(ps: PointSet, axes: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    out = []
    pts = ps.core
    for u in axes:
        u = u / np.linalg.norm(u)
        rot = frame_from_axis(u)
        w = np.ascontiguousarray(pts @ rot[:, :2])
        c2, a2 = mvee(w, 1e-3, 400)  # a warm start: a rough ellipse is enough
        w2, v2 = np.linalg.eigh(0.5 * (a2 + a2.T))
        if not np.all(np.isfinite(w2)) or w2.min() <= 0:
            continue
        semi = 1.0 / np.sqrt(w2)
        ex = rot[:, :2] @ v2[:, 0]
        ey = np.cross(u, ex)
        rot2 = np.column_stack([ex, ey, u])
        center = rot[:, :2] @ c2
        out.append((rot2, center, np.array([0.0, 0.0, 0.0, 0.0, 0.0, math.log(semi[0]), math.log(semi[1])])))
    return out


def _shape_from_x(ps: PointSet, rot0: np.ndarray, c0: np.ndarray, x: np.ndarray,
                  planes: np.ndarray) -> EllipticalCapsule:
    _, _, a, b, c, e0, e1, ox, oy, _ = ecaps_solve(ps.hull, rot0, c0, x, planes)
    rot = rotated(rot0, x[0], x[1], x[2])
    center = c0 + rot @ np.array([ox, oy, 0.5 * (e0 + e1)])
    t = ps.tiny
    return EllipticalCapsule(ps.to_world(center), rot, max(a * ps.scale, t), max(b * ps.scale, t),
                             max(c * ps.scale, t), max(e1 - e0, 0.0) * ps.scale)


def ecaps_search(ps: PointSet, capsule: Capsule | None = None, ellipsoid: Ellipsoid | None = None,
                 planes: np.ndarray | None = None, n_starts: int = N_STARTS,
                 max_eval: int = 400, polish_eval: int = 200) -> EllipticalCapsule:
    """Least-volume elliptical capsule of a prepared point set, from the given warm starts.

    ``planes`` (P, 4) are world half-spaces ``n·x ≤ o`` it should stay in (penalised). Returns
    the shape in world coordinates, not yet certified.
    """
    pl = ps.planes(planes)
    starts = []
    if capsule is not None:
        starts.append(_start_from_capsule(ps, capsule))
    if ellipsoid is not None:
        starts += _starts_from_ellipsoid(ps, ellipsoid)
    axes = principal_axes(ps.core)
    normals = _full_weight_normals(pl)
    if len(normals):  # an axis normal to a (clearance) plane gives a flat cap facing it
        axes = np.vstack([axes, normals])
    starts += _starts_from_sections(ps, axes)
    core = ps.core
    values = [ecaps_solve(core, rot, c0, x, pl)[0] for rot, c0, x in starts]
    order = np.argsort(values)[:n_starts]
    best: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None
    for i in order:
        rot, c0, x0 = starts[i]
        x, f, _ = nelder_mead(KIND_ELLIPTICAL, core, np.ascontiguousarray(rot), c0, x0, _STEP, max_eval, 1e-7, pl)
        if best is None or f < best[0]:
            best = (f, rot, c0, x)
    assert best is not None  # there is always the principal-axis start
    _, rot, c0, x = best
    rot1 = rotated(np.ascontiguousarray(rot), x[0], x[1], x[2])
    x1 = np.array([0.0, 0.0, 0.0, x[3], x[4], x[5], x[6]])
    x1, _, _ = nelder_mead(KIND_ELLIPTICAL, ps.hull, rot1, c0, x1, _STEP / 4, polish_eval, 1e-8, pl)
    return _shape_from_x(ps, rot1, c0, x1, pl)


