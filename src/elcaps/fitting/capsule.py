"""Least-volume enclosing circular capsule.

For a fixed axis line the best capsule is a one-dimensional problem: every radius
``r ≥ ρ_max`` (ρ = distance to the axis) fixes the tightest caps, so the segment end points
and the volume follow (see :mod:`._kernels`); ``r`` is chosen for least volume. The axis line
itself (direction: 2 parameters, offset in the normal plane: 2) is searched in three stages:

1. a scan over principal axes and a hemisphere of directions, each with the axis through the
   centre of the minimum enclosing circle of the projected points (the minimum-cylinder axis
   for that direction);
2. Nelder–Mead over the four parameters from the best few scan directions;
3. a restart of Nelder–Mead from the best result with smaller steps.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..geometry.shapes import Capsule, frame_from_axis
from ._kernels import KIND_CAPSULE, capsule_solve, fibonacci_directions, nelder_mead, rotated
from .prepare import PointSet
from .sphere import _welzl

N_DIRECTIONS = 48
N_STARTS = 3


@njit(cache=True, nogil=True)
def scan_directions(points: np.ndarray, frames: np.ndarray, planes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Capsule cost for each frame of ``frames`` (M, 3, 3) (axis: the third column) with the axis
    through the projection's minimum enclosing circle centre. ``points`` (K, 3) should be in
    random order.

    Returns costs (M,) and offsets (M, 2) (in the plane of the frame's first two columns).
    """
    m = frames.shape[0]
    k = points.shape[0]
    vols = np.empty(m)
    offs = np.empty((m, 2))
    origin = np.zeros(3)
    x = np.zeros(4)
    w = np.empty((k, 2))
    for i in range(m):
        rot = frames[i]
        for r in range(k):
            for t in range(2):
                w[r, t] = points[r, 0] * rot[0, t] + points[r, 1] * rot[1, t] + points[r, 2] * rot[2, t]
        circle = _welzl(w)
        x[2] = circle[0]
        x[3] = circle[1]
        vols[i] = capsule_solve(points, rot, origin, x, planes)[0]
        offs[i, 0] = circle[0]
        offs[i, 1] = circle[1]
    return vols, offs


def principal_axes(points: np.ndarray) -> np.ndarray:
    """(3, 3) principal directions of ``points`` (K, 3) as rows, largest variance first."""
    centred = points - points.mean(axis=0)
    _, v = np.linalg.eigh(centred.T @ centred)
    return np.ascontiguousarray(v[:, ::-1].T)


def _capsule_from_x(ps: PointSet, rot0: np.ndarray, x: np.ndarray, planes: np.ndarray) -> Capsule:
    sol = capsule_solve(ps.hull, rot0, np.zeros(3), x, planes)
    rot = rotated(rot0, x[0], x[1], 0.0)
    r, e0, e1 = sol[2:5]
    p0 = rot @ np.array([x[2], x[3], e0])
    p1 = rot @ np.array([x[2], x[3], e1])
    return Capsule(ps.to_world(p0), ps.to_world(p1), max(r * ps.scale, ps.tiny))


def capsule_search(ps: PointSet, planes: np.ndarray | None = None, n_directions: int = N_DIRECTIONS,
                   n_starts: int = N_STARTS, max_eval: int = 250, polish_eval: int = 150) -> Capsule:
    """Least-volume capsule of a prepared point set (world frame, not yet certified).

    ``planes`` (P, 4) are world half-spaces ``n·x ≤ o`` the capsule should stay in (penalised).
    """
    pl = ps.planes(planes)
    core = ps.core
    dir_sets = [principal_axes(core), fibonacci_directions(n_directions, True)]
    for n in pl[:, :3]:  # axes parallel to each (clearance) plane: the flat side of a capsule faces it
        if abs(np.linalg.norm(n) - 1.0) > 1e-3:
            continue  # a weighted tolerance plane
        frame = frame_from_axis(n)
        dir_sets.append(frame[:, :2].T)
    dirs = np.ascontiguousarray(np.vstack(dir_sets))
    frames = frame_from_axis(dirs)
    vols, offs = scan_directions(core, frames, pl)
    order = np.argsort(vols)
    chosen: list[int] = []
    for i in order:  # distinct directions only
        if all(abs(dirs[i] @ dirs[j]) < 0.98 for j in chosen):
            chosen.append(int(i))
        if len(chosen) == n_starts:
            break
    step = np.array([0.15, 0.15, 0.05, 0.05])
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    for i in chosen:
        rot0 = np.ascontiguousarray(frames[i])
        x0 = np.array([0.0, 0.0, offs[i, 0], offs[i, 1]])
        x, f, _ = nelder_mead(KIND_CAPSULE, core, rot0, np.zeros(3), x0, step, max_eval, 1e-7, pl)
        if best is None or f < best[0]:
            best = (f, rot0, x)
    assert best is not None  # chosen holds at least the best scan direction
    _, rot0, x = best
    # polish on the whole hull, from the best point in its own frame, smaller steps
    rot1 = rotated(rot0, x[0], x[1], 0.0)
    x1 = np.array([0.0, 0.0, x[2], x[3]])
    x1, _, _ = nelder_mead(KIND_CAPSULE, ps.hull, rot1, np.zeros(3), x1, step / 5, polish_eval, 1e-8, pl)
    return _capsule_from_x(ps, rot1, x1, pl)


