"""Separators that hold in every configuration: pairs moved by one or two joints relative to each other.

For an active pair whose relative placement depends on one or two one-degree-of-freedom joints (a
wrist and its flange, a shin and its foot, a wrist and the gripper jaw two joints on), one link's
hull is swept over a grid of those joints' ranges about the other (:func:`swept_separators`). Where
the swept hull and the fixed hull are apart by more than twice the slack and the sampling pad, their
maximum-margin plane gives both links half-spaces that keep their shapes apart at every joint value.
A coarse grid whose pad is all that keeps a separator out is sampled again, finer
(:func:`_finer_steps`). Distances between hulls come from coal, hulls from qhull.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import coal
import numpy as np

from .clearance import SLACK, _convex
from .prepare import hull_vertices

SWEEP_REACH = 0.15  # metres: pairs whose swept hulls are farther apart get no separator
SWEEP_JOINTS = 2  # pairs moved by more joints than this relative to each other get none
SWEEP_STEPS = {1: 120, 2: 16}  # grid samples per joint (1 joint: 3 degrees over a full turn)
SWEEP_FINE_STEPS = {1: 480, 2: 64}  # at most this many when the sampling pad is what blocks a separator
SWEEP_MAX_PLANES = 12  # half-spaces kept for the swept link


def path_joints(robot: Any, a: str, b: str) -> list[int]:
    """Pinocchio joint ids on the kinematic path between links ``a`` and ``b`` (their relative
    placement depends on these joints only)."""
    m = robot.model
    ja = m.frames[robot.frame_ids[a]].parentJoint
    jb = m.frames[robot.frame_ids[b]].parentJoint
    return sorted(set(m.supports[ja]) ^ set(m.supports[jb]))


def _joint_grid(robot: Any, joints: Sequence[int], steps: int | None = None) -> tuple[np.ndarray, float] | None:
    """(S, nq) configurations (the neutral one with ``joints`` on a grid of ``steps`` samples per
    joint over their ranges; default :data:`SWEEP_STEPS`) and the grid's largest step (radians), or
    None if a joint has more than one degree of freedom."""
    m = robot.model
    steps = steps or SWEEP_STEPS.get(len(joints))
    if steps is None:
        return None
    axes = []
    for j in joints:
        joint = m.joints[j]
        if joint.nv != 1:
            return None
        i = joint.idx_q
        lo, hi = float(robot.lower[i]), float(robot.upper[i])
        if joint.nq == 2 or not (np.isfinite(lo) and np.isfinite(hi)):
            lo, hi = -np.pi, np.pi
        axes.append(np.linspace(lo, hi, steps))
    step = max(float(ax[1] - ax[0]) for ax in axes)
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(joints))
    Q = np.repeat(np.asarray(robot.neutral(), dtype=np.float64)[None, :], len(grid), axis=0)
    for k, j in enumerate(joints):
        joint = m.joints[j]
        i = joint.idx_q
        if joint.nq == 2:  # continuous joint stored as (cos, sin)
            Q[:, i], Q[:, i + 1] = np.cos(grid[:, k]), np.sin(grid[:, k])
        else:
            Q[:, i] = grid[:, k]
    return Q, step


def _relative_poses(robot: Any, a: str, b: str, Q: np.ndarray,
                    joints: Sequence[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Placements of link ``b`` in the frame of link ``a`` over ``Q`` (S, nq): rotations
    (S, 3, 3), translations (S, 3), and the origins of ``joints`` in ``a``'s frame (S, J, 3)."""
    import pinocchio as pin

    m = robot.model
    data = m.createData()
    fa, fb = robot.frame_ids[a], robot.frame_ids[b]
    rots, ts = np.empty((len(Q), 3, 3)), np.empty((len(Q), 3))
    origins = np.empty((len(Q), len(joints), 3))
    for s, q in enumerate(Q):
        pin.forwardKinematics(m, data, q)
        pa = pin.updateFramePlacement(m, data, fa)
        rel = pa.actInv(pin.updateFramePlacement(m, data, fb))
        rots[s], ts[s] = rel.rotation, rel.translation
        for k, j in enumerate(joints):
            origins[s, k] = pa.actInv(data.oMi[j]).translation
    return rots, ts, origins


class Sweep(NamedTuple):
    """One link swept about the other: the swept hulls' gap (metres, coal), the sampling pad, the
    largest distance of a swept vertex from a moving joint, and the separator when the gap clears
    ``2 (slack + pad)``: the fixed link's row (4,) and the swept link's rows (S, 4), else None."""

    gap: float
    pad: float
    radius: float
    rows: tuple[np.ndarray, np.ndarray] | None


def _swept_separator(va: np.ndarray, vb: np.ndarray, rots: np.ndarray, ts: np.ndarray,
                     origins: np.ndarray, step: float, slack: float, reach: float) -> Sweep | None:
    """Separate link A (fixed, hull vertices ``va`` (K, 3)) from link B swept through the
    relative placements (``rots`` (S, 3, 3), ``ts`` (S, 3)) of its hull vertices ``vb`` (L, 3);
    ``origins`` (S, J, 3) are the moving joints' origins in A's frame, ``step`` the grid step.

    Returns the :class:`Sweep` (its rows None when the swept hulls are not apart by more than twice
    the slack and the sampling pad, or are farther than ``reach``), or None when coal or qhull
    cannot build the swept hull.
    """
    from scipy.spatial import ConvexHull, QhullError

    placed = np.einsum("sij,kj->ski", rots, vb) + ts[:, None, :]  # (S, L, 3)
    # between two grid samples a point at distance r from a joint moves off the sampled chord by
    # at most r (1 - cos(step / 2)) per joint: the pad adds that to the slack
    radius = float(np.linalg.norm(placed[:, None, :, :] - origins[:, :, None, :], axis=-1).max())
    pad = origins.shape[1] * radius * (1.0 - np.cos(0.5 * step))
    try:
        swept = placed.reshape(-1, 3)
        swept = swept[ConvexHull(swept).vertices]
    except QhullError:
        return None
    res = coal.DistanceResult()
    ident = coal.Transform3s()
    try:
        gap = coal.distance(_convex(va), ident, _convex(swept), ident, coal.DistanceRequest(), res)
    except RuntimeError:  # coal's hull builder refuses some point sets ("Too many neighbors", romeo)
        return None  # no separator: the pair is fitted without one (only an optimisation is lost)
    if not (2.0 * (slack + pad) < gap < reach):
        return Sweep(float(gap), pad, radius, None)
    pa, pb = np.array(res.getNearestPoint1()), np.array(res.getNearestPoint2())
    n = (pb - pa) / np.linalg.norm(pb - pa)
    cut = float(n @ (0.5 * (pa + pb)))
    row_a = np.array([*n, cut - slack - pad])
    # B keeps n·x_A ≥ cut + slack + pad in every sampled placement x_A = R x_B + t
    nb = -np.einsum("sji,j->si", rots, n)
    ob = -(cut + slack + pad - ts @ n)
    return Sweep(float(gap), pad, radius, (row_a, np.column_stack([nb, ob])))


def _finer_steps(sweep: Sweep, joints: int, spans: float, slack: float) -> int | None:
    """Grid samples per joint that bring the sampling pad of ``sweep`` down to a quarter of its
    gap's room beyond the slack, when the pad alone kept a separator out (the swept hulls are
    apart by more than twice the slack); None when no grid within :data:`SWEEP_FINE_STEPS` does.
    ``spans``: the largest joint range (radians)."""
    room = 0.5 * sweep.gap - slack
    if sweep.rows is not None or room <= 0.0 or sweep.radius <= 0.0:
        return None
    pad = 0.5 * room  # the finer grid's gap is a little smaller than this one's: keep half the room
    step = 2.0 * float(np.arccos(max(-1.0, 1.0 - pad / (joints * sweep.radius))))
    steps = int(np.ceil(spans / step)) + 1
    return steps if steps <= SWEEP_FINE_STEPS[joints] else None


def _reduce_swept(vertices: np.ndarray, rows: np.ndarray, max_planes: int = SWEEP_MAX_PLANES) -> np.ndarray:
    """At most ``max_planes`` of the swept link's half-spaces ``rows`` (S, 4): the tightest over
    the link's hull first, then those whose normals differ most from the kept ones."""
    margin = rows[:, 3] - (rows[:, :3] @ vertices.T).max(axis=1)
    rows = rows[margin >= 0.0]
    if len(rows) == 0:
        return rows
    normals = rows[:, :3]
    kept = [int(np.argmin(rows[:, 3] - (normals @ vertices.T).max(axis=1)))]
    while len(kept) < min(max_planes, len(rows)):
        cos = (normals @ normals[kept].T).max(axis=1)
        far = int(np.argmin(cos))
        if cos[far] > np.cos(np.radians(5.0)):
            break
        kept.append(far)
    return rows[kept]


def _middle_separator(robot: Any, a: str, b: str, joints: Sequence[int], verts: Mapping[str, np.ndarray],
                      slack: float, reach: float) -> dict[str, np.ndarray] | None:
    """Two links two joints apart, each swept about its own joint in the frame between them.

    In the frame ``M`` of the body between the two joints (a chain a - j1 - body - j2 - b) or of
    their common parent (two branches), each link moves by one joint only, so sweeping each over
    its own joint's range and separating the two swept hulls by one plane in ``M`` holds for
    every pair of joint values. Returns ``{link: rows (P, 4)}`` or None.
    """
    import pinocchio as pin

    m = robot.model
    j1, j2 = sorted(joints)
    chain = j1 in m.supports[j2]
    middle = j1 if chain else m.parents[j1]
    own = {}
    for link in (a, b):
        supports = set(m.supports[m.frames[robot.frame_ids[link]].parentJoint])
        own[link] = (j2 if j1 in supports else j1) if chain else (j1 if j1 in supports else j2)
    data = m.createData()
    swept, placements, pads = {}, {}, []
    for link in (a, b):
        grid = _joint_grid(robot, [own[link]])
        if grid is None:
            return None
        Q, step = grid
        rots, ts = np.empty((len(Q), 3, 3)), np.empty((len(Q), 3))
        origins = np.empty((len(Q), 3))
        for s_, q in enumerate(Q):
            pin.forwardKinematics(m, data, q)
            frame_m = data.oMi[middle]
            rel = frame_m.actInv(pin.updateFramePlacement(m, data, robot.frame_ids[link]))
            rots[s_], ts[s_] = rel.rotation, rel.translation
            origins[s_] = frame_m.actInv(data.oMi[own[link]]).translation
        placed = np.einsum("sij,kj->ski", rots, verts[link]) + ts[:, None, :]
        radius = float(np.linalg.norm(placed - origins[:, None, :], axis=-1).max())
        pads.append(radius * (1.0 - np.cos(0.5 * step)))
        swept[link], placements[link] = placed.reshape(-1, 3), (rots, ts)
    from scipy.spatial import ConvexHull, QhullError

    try:
        hulls = {link: swept[link][ConvexHull(swept[link]).vertices] for link in (a, b)}
    except QhullError:
        return None
    pad = max(pads)
    res = coal.DistanceResult()
    ident = coal.Transform3s()
    try:
        gap = coal.distance(_convex(hulls[a]), ident, _convex(hulls[b]), ident, coal.DistanceRequest(), res)
    except RuntimeError:  # coal's hull builder refuses some point sets ("Too many neighbors", romeo)
        return None
    if not (2.0 * (slack + pad) < gap < reach):
        return None
    pa, pb = np.array(res.getNearestPoint1()), np.array(res.getNearestPoint2())
    n = (pb - pa) / np.linalg.norm(pb - pa)
    cut = float(n @ (0.5 * (pa + pb)))
    out = {}
    for link, sign in ((a, 1.0), (b, -1.0)):
        rots, ts = placements[link]
        # sign * n · x_M ≤ sign * cut - slack - pad with x_M = R x + t, in every sampled placement
        normals = sign * np.einsum("sji,j->si", rots, n)
        offsets = sign * cut - slack - pad - sign * (ts @ n)
        rows = _reduce_swept(verts[link], np.column_stack([normals, offsets]))
        if len(rows) == 0:
            return None
        out[link] = rows
    return out


def sweep_grids(robot: Any, pairs: Sequence[tuple[str, str]], max_joints: int = SWEEP_JOINTS
                ) -> dict[tuple[str, str], tuple[np.ndarray, dict[str, np.ndarray]]]:
    """The pairs :func:`swept_separators` can separate, with their joint grids and no half-spaces yet:
    ``(a, b) -> (Q (S, nq), {})``. Cheap (no hull, no coal): the fitter checks which of these pairs'
    shapes touch on their grid, and sweeps only those."""
    out: dict[tuple[str, str], tuple[np.ndarray, dict[str, np.ndarray]]] = {}
    for a, b in pairs:
        joints = path_joints(robot, a, b)
        if 1 <= len(joints) <= max_joints:
            grid = _joint_grid(robot, joints)
            if grid is not None:
                out[(a, b)] = (grid[0], {})
    return out


def swept_separators(robot: Any, pairs: Sequence[tuple[str, str]], slack: float = SLACK,
                     reach: float = SWEEP_REACH,
                     max_joints: int = SWEEP_JOINTS) -> dict[tuple[str, str], tuple[np.ndarray, dict[str, np.ndarray]]]:
    """Separating half-spaces that hold in every configuration, per pair.

    For an active pair whose relative placement depends on at most ``max_joints`` one-degree-of-
    freedom joints (a link and the links one or two revolute joints away: a wrist and its flange,
    a shin and its foot), one link of the pair is held fixed and the other's hull vertices are
    swept over a grid of those joints' ranges. If the fixed link's hull and the swept hull are
    apart (coal), their maximum-margin plane gives the fixed link one half-space and the swept
    link the same plane seen from each of its sampled placements (a polyhedral cone about the
    joint axis, reduced to a few; for a plane normal to a revolute axis they are one and the
    same). The direction (which link is held) with the larger gap is used. Shapes that keep to
    these half-spaces cannot touch in any configuration (up to the sampling pad, which is added
    to the slack); each half-space contains its link's hull, so enclosure is unaffected, and the
    meshes of such a pair never collide.

    Returns
    -------
    dict
        ``(a, b) -> (Q, {link: rows})``: the grid's configurations (S, nq) and the half-spaces
        ``n·x ≤ o`` (P, 4) of each of the two links, in the link's frame.
    """
    out: dict[tuple[str, str], tuple[np.ndarray, dict[str, np.ndarray]]] = {}
    verts: dict[str, np.ndarray] = {}
    for a, b in pairs:
        joints = path_joints(robot, a, b)
        if not 1 <= len(joints) <= max_joints:
            continue
        grid = _joint_grid(robot, joints)
        if grid is None:
            continue
        for link in (a, b):
            if link not in verts:
                verts[link] = hull_vertices(np.asarray(robot.vertices(link), dtype=np.float64))
        Q, step = grid
        sweeps = _sweeps(robot, a, b, joints, Q, step, verts, (True, True), slack, reach)
        usable = _usable(sweeps)
        if not usable:  # the pad of a coarse grid can be all that keeps a separator out: sample finer
            span = step * (SWEEP_STEPS[len(joints)] - 1)  # the largest joint range the grid covers
            finer = [(_finer_steps(sw[1], len(joints), span, slack) if sw[1] is not None else None)
                     for sw in sweeps]
            if any(f is not None for f in finer):
                fine = _joint_grid(robot, joints, max(f for f in finer if f is not None))
                if fine is not None:
                    Q, step = fine
                    redo = (finer[0] is not None, finer[1] is not None)
                    usable = _usable(_sweeps(robot, a, b, joints, Q, step, verts, redo, slack, reach))
        if not usable:
            middle = _middle_separator(robot, a, b, joints, verts, slack, reach) if len(joints) == 2 else None
            if middle is not None:
                out[(a, b)] = (Q, middle)
            continue
        (fixed, moving), (row_f, rows_m), _ = max(usable, key=lambda sw: sw[2])
        rows_m = _reduce_swept(verts[moving], rows_m)
        if len(rows_m) == 0 or row_f[3] < float((verts[fixed] @ row_f[:3]).max()):
            continue
        out[(a, b)] = (Q, {fixed: row_f[None, :], moving: rows_m})
    return out


def _usable(sweeps: list[tuple[tuple[str, str], Sweep | None]]
            ) -> list[tuple[tuple[str, str], tuple[np.ndarray, np.ndarray], float]]:
    """The sweeps that gave a separator: ``[((fixed, moving), (row of fixed, rows of moving), gap)]``."""
    return [(pair, sw.rows, sw.gap) for pair, sw in sweeps if sw is not None and sw.rows is not None]


def _sweeps(robot: Any, a: str, b: str, joints: Sequence[int], Q: np.ndarray, step: float,
            verts: Mapping[str, np.ndarray], which: tuple[bool, bool], slack: float, reach: float
            ) -> list[tuple[tuple[str, str], Sweep | None]]:
    """Link ``b`` swept about a fixed ``a``, then ``a`` about ``b`` (each where ``which`` says), over
    the grid ``Q``: ``[((fixed, moving), Sweep or None)]``."""
    rots, ts, origins = _relative_poses(robot, a, b, Q, joints)
    inv_r = np.transpose(rots, (0, 2, 1))
    inv_t = -np.einsum("sij,sj->si", inv_r, ts)
    inv_o = np.einsum("sij,skj->ski", inv_r, origins) + inv_t[:, None, :]
    out: list[tuple[tuple[str, str], Sweep | None]] = []
    for todo, fixed, moving, R, t, o in ((which[0], a, b, rots, ts, origins), (which[1], b, a, inv_r, inv_t, inv_o)):
        if todo:
            out.append(((fixed, moving), _swept_separator(verts[fixed], verts[moving], R, t, o, step, slack, reach)))
    return out


def swept_planes(robot: Any, pairs: Sequence[tuple[str, str]], **kwargs: Any) -> dict[str, np.ndarray]:
    """All half-spaces of :func:`swept_separators` ``(P, 4)`` merged per link."""
    out: dict[str, list[np.ndarray]] = {}
    for _, rows in swept_separators(robot, pairs, **kwargs).values():
        for link, r in rows.items():
            out.setdefault(link, []).append(r)
    return {l: np.vstack(v) for l, v in out.items()}


def overlapping_separated(robot: Any, body: Any,
                          separators: Mapping[tuple[str, str], tuple[np.ndarray, Mapping[str, np.ndarray]]]
                          ) -> list[tuple[str, str]]:
    """The pairs of ``separators`` whose shapes in ``body`` touch in one of their grid
    configurations (their meshes never do: every such touch is a false positive)."""
    from ..check.checker import Checker  # local: the checker imports the compiled batch kernels

    if not separators:
        return []
    pairs = list(separators)
    grids = [separators[p][0] for p in pairs]
    d = Checker(robot, body.with_pairs(pairs)).distances(np.vstack(grids), cutoff=0.01)
    out, start = [], 0
    for k, (pair, Q) in enumerate(zip(pairs, grids, strict=True)):
        if np.any(d[start:start + len(Q), k] <= 0.0):
            out.append(pair)
        start += len(Q)
    return out
