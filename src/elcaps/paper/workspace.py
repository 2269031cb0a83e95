"""The paper's case study (Section IV): the self-collision-free workspace of an arm.

The arm's joints are cycled over their ranges on a regular grid (5° by default), the wrist
(``tip``) and elbow positions come from batched forward kinematics, configurations in
self-collision with the pairs that involve the moving links are removed, and the remaining wrist
positions are mapped to a 2 cm grid. The number of distinct grid points is compared between body
models, e.g. the paper's elliptical torso and a circular one (:func:`circular_variant`).

Cost: a pair whose two links move only with the first ``d`` of the arm's joints (an upper arm
moves with the three shoulder joints, not with the elbow) is evaluated once per combination of
those ``d`` joints and broadcast over the others; pairs whose shapes are the same in every body
model are evaluated once; a model's own pairs only where the shared ones found no collision.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..body import BodyModel
from ..errors import InvalidValueError, UnknownLinkError, UnsupportedJointError
from ..geometry.shapes import Capsule, EllipticalCapsule
from ..robot.model import Robot
from .results import BodyWorkspace, WorkspaceResult, _pack, _unpack

GRID = 0.02  # metres: the paper maps workspace points to the nearest 2 cm
SLAB = 0.10  # metres: thickness of the paper's cross-sections
CHUNK = 131072  # configurations per batch (bounds memory: (CHUNK, nq) floats)
_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}


# -- inputs ----------------------------------------------------------------------------------
def joint_values(robot: Robot, joints: Sequence[str], step_deg: float) -> list[np.ndarray]:
    """The grid of each joint: its range from the lower limit in steps of ``step_deg`` (radians).

    Joints without finite limits span −180°…180°. Raises for unknown or non-revolute joints.
    """
    if not (isinstance(step_deg, (int, float)) and math.isfinite(step_deg) and step_deg > 0):
        raise InvalidValueError("step", step_deg, "a positive number of degrees")
    model = robot.model
    out = []
    for name in joints:
        if not model.existJointName(name):
            names = [n for n in model.names[1:]]
            raise InvalidValueError("joint", name, "one of " + ", ".join(names))
        j = model.joints[model.getJointId(name)]
        if j.shortname() not in _REVOLUTE:
            raise UnsupportedJointError(name, j.shortname(), sorted(_REVOLUTE))
        lo, hi = robot.lower[j.idx_q], robot.upper[j.idx_q]
        lo_d = math.degrees(lo) if math.isfinite(lo) else -180.0
        hi_d = math.degrees(hi) if math.isfinite(hi) else 180.0
        # limits come from URDF text in radians: allow their rounding (1e-6 of a step)
        n = math.floor((hi_d - lo_d) / step_deg + 1e-6) + 1
        out.append(np.clip(np.radians(lo_d + step_deg * np.arange(n)), math.radians(lo_d), math.radians(hi_d)))
    return out


def base_configuration(robot: Robot) -> np.ndarray:
    """(nq,) the configuration of the joints that do not move: ``half_sitting`` if the robot has it,
    else Pinocchio's neutral configuration."""
    if "half_sitting" in robot.model.referenceConfigurations:
        return robot.reference_configuration("half_sitting")
    return robot.neutral()


def _joint_deps(robot: Robot, joints: Sequence[str], link: str) -> frozenset[int]:
    """Indices (into ``joints``) of the grid joints that move ``link``."""
    model = robot.model
    pj = model.frames[robot.frame_ids[link]].parentJoint
    deps = set()
    for i, name in enumerate(joints):
        if pj in set(model.subtrees[model.getJointId(name)]):
            deps.add(i)
    return frozenset(deps)


def moving_pairs(robot: Robot, pairs: Sequence[tuple[str, str]], joints: Sequence[str]) -> list[tuple[str, str]]:
    """The pairs whose two links move relative to each other when ``joints`` move.

    A pair qualifies when the grid joints that move one link differ from those that move the other
    (at least one link moves); pairs of links carried rigidly together (e.g. a hand's links when
    only the shoulder and elbow move), or never moved, keep their distance at the base
    configuration and are left out.
    """
    return [p for p in pairs if _joint_deps(robot, joints, p[0]) != _joint_deps(robot, joints, p[1])]


def static_links(robot: Robot, body: BodyModel, joints: Sequence[str]) -> list[str]:
    """The links of ``body`` that ``joints`` do not move (the "torso" side of the experiment)."""
    return [l for l in body.links if not _joint_deps(robot, joints, l)]


def _pair_depth(robot: Robot, joints: Sequence[str], pair: tuple[str, str]) -> int:
    """d such that the pair depends only on grid joints 0..d-1 (len(joints) if not a prefix)."""
    deps = _joint_deps(robot, joints, pair[0]) | _joint_deps(robot, joints, pair[1])
    d = max(deps) + 1 if deps else 0
    return d if deps == frozenset(range(d)) else len(joints)


def circular_variant(body: BodyModel, links: Sequence[str] | None = None) -> BodyModel:
    """``body`` with its elliptical capsules replaced by circular capsules of radius max(a, b).

    Only the shapes of ``links`` change (default: every link).
    The capsule keeps the centre, the axis and the total height ``l + 2c`` (its cylinder is
    ``l + 2c − 2r``, at least 0): the paper's comparison torso, "a circular capsule which is similar
    to the single line swept sphere".
    """
    shapes = []
    chosen = None if links is None else set(links)
    for ls in body.shapes:
        s = ls.shape
        if isinstance(s, EllipticalCapsule) and (chosen is None or ls.link in chosen):
            r = max(s.a, s.b)
            half = max((s.length + 2 * s.c) / 2 - r, 0.0)
            z = np.asarray(s.rotation)[:, 2]
            s = Capsule(s.center - half * z, s.center + half * z, r)
        shapes.append(type(ls)(ls.link, s))
    return BodyModel(body.robot, body.urdf, shapes, list(body.pairs), dict(body.fit), dict(body.extra))


# -- the computation -------------------------------------------------------------------------
def _grid_configurations(q0: np.ndarray, idx_q: Sequence[int], values: Sequence[np.ndarray],
                         start: int, stop: int) -> np.ndarray:
    """Configurations ``start..stop-1`` of the C-order grid over ``values``: (stop-start, nq)."""
    return _grid_configurations_at(q0, idx_q, values, np.arange(start, stop))


def _cells(positions: np.ndarray, grid: float) -> np.ndarray:
    """Packed grid cells (nearest ``grid`` point) of positions (N, 3) -> (N,) int64."""
    return _pack(np.rint(positions / grid).astype(np.int64))


class _Collider:
    """``in_collision`` of a fixed set of pairs (only their links' shapes), through the Checker,
    in chunks of :data:`CHUNK` configurations."""

    def __init__(self, robot: Robot, body: BodyModel, pairs: Sequence[tuple[str, str]]) -> None:
        from ..check.checker import Checker

        links = {l for p in pairs for l in p}
        shapes = [s for s in body.shapes if s.link in links]
        self.checker = Checker(robot, BodyModel(body.robot, body.urdf, shapes, list(pairs)))

    def __call__(self, Q: np.ndarray) -> np.ndarray:
        out = np.empty(len(Q), dtype=np.bool_)
        for s in range(0, len(Q), CHUNK):
            out[s:s + CHUNK] = self.checker.in_collision(Q[s:s + CHUNK])
        return out


def _collisions(robot: Robot, body: BodyModel, pairs: Sequence[tuple[str, str]], joints: Sequence[str],
                idx_q: Sequence[int], values: Sequence[np.ndarray], q0: np.ndarray,
                candidates: np.ndarray | None) -> np.ndarray:
    """(N,) bool: configuration in collision for some pair of ``pairs``.

    Pairs are grouped by the prefix of joints they depend on; a group of depth d is evaluated on
    the d-joint sub-grid (the later joints, which do not move its links, stay at ``q0``) and
    broadcast over the later joints. With ``candidates``
    (N,) bool, configurations outside it are reported as not colliding and (for full-depth
    groups) not evaluated.
    """
    shape = [len(v) for v in values]
    n = int(np.prod(shape))
    hit = np.zeros(n, dtype=np.bool_)
    groups: dict[int, list[tuple[str, str]]] = {}
    for p in pairs:
        groups.setdefault(_pair_depth(robot, joints, p), []).append(p)
    for depth, group in sorted(groups.items()):
        collide = _Collider(robot, body, group)
        repeat = int(np.prod(shape[depth:]))
        if depth < len(joints):
            m = int(np.prod(shape[:depth]))
            Q = _grid_configurations(q0, idx_q[:depth], values[:depth], 0, m)
            sub = collide(Q)
            hit |= np.repeat(sub, repeat)
        else:
            todo = ~hit if candidates is None else (candidates & ~hit)
            index = np.flatnonzero(todo)
            for s in range(0, len(index), CHUNK):
                part = index[s:s + CHUNK]
                Q = _grid_configurations_at(q0, idx_q, values, part)
                hit[part] = collide(Q)
    if candidates is not None:
        hit &= candidates
    return hit


def _grid_configurations_at(q0: np.ndarray, idx_q: Sequence[int], values: Sequence[np.ndarray],
                            flat: np.ndarray) -> np.ndarray:
    sub = np.unravel_index(flat, tuple(len(v) for v in values))
    Q = np.repeat(q0[None, :], len(flat), axis=0)
    for k, (iq, v) in enumerate(zip(idx_q, values, strict=True)):
        Q[:, iq] = v[sub[k]]
    return Q


def _same_shapes(bodies: Mapping[str, BodyModel], pair: tuple[str, str]) -> bool:
    ref = next(iter(bodies.values()))
    for link in pair:
        want = [s.to_dict() for s in ref.shapes_of(link)]
        for b in bodies.values():
            if [s.to_dict() for s in b.shapes_of(link)] != want:
                return False
    return True


def _positions(robot: Robot, frame: str, joints: Sequence[str], idx_q: Sequence[int],
               values: Sequence[np.ndarray], q0: np.ndarray, depth: int) -> np.ndarray:
    """World positions of ``frame`` on the ``depth``-joint sub-grid: (prod n_0..n_{d-1}, 3)."""
    from ..robot.kinematics import compile_kinematics

    model = robot.model
    fid = model.getFrameId(frame)
    kin = compile_kinematics(model, [model.frames[fid].parentJoint])
    m = int(np.prod([len(v) for v in values[:depth]]))
    out = np.empty((m, 3))
    for s in range(0, m, CHUNK):
        Q = _grid_configurations(q0, idx_q[:depth], values[:depth], s, min(s + CHUNK, m))
        out[s:s + len(Q)] = kin.frame_placements(model, Q, [fid])[:, 0, 9:12]
    return out


def _frame_depth(robot: Robot, frame: str, joints: Sequence[str]) -> int:
    model = robot.model
    pj = model.frames[model.getFrameId(frame)].parentJoint
    deps = {i for i, name in enumerate(joints) if pj in set(model.subtrees[model.getJointId(name)])}
    d = max(deps) + 1 if deps else 0
    return d if deps == set(range(d)) else len(joints)


def _check_frame(robot: Robot, frame: str) -> None:
    if not robot.model.existFrame(frame):
        names = sorted({f.name for f in robot.model.frames})
        raise UnknownLinkError(frame, names)


def arm_workspace(
    robot: Robot,
    bodies: Mapping[str, BodyModel],
    joints: Sequence[str],
    tip: str,
    elbow: str | None = None,
    step_deg: float = 5.0,
    grid: float = GRID,
    q0: np.ndarray | None = None,
    pairs: Sequence[tuple[str, str]] | None = None,
) -> WorkspaceResult:
    """The self-collision-free workspace of an arm for each body model.

    Parameters
    ----------
    robot : the robot.
    bodies : name -> BodyModel (e.g. ``{"elliptical": …, "circular": …}``).
    joints : the arm's revolute joints; each is cycled over its range (the first varies slowest).
    tip : frame whose position is the workspace point (the wrist).
    elbow : optional frame whose feasible positions are also collected.
    step_deg : grid step of every joint, degrees.
    grid : cell size of the point grid, metres.
    q0 : (nq,) values of the other joints (default :func:`base_configuration`).
    pairs : pairs to check (default: each body's pairs); only those involving a link moved by
        ``joints`` are kept.

    Returns
    -------
    WorkspaceResult
    """
    import time

    if not bodies:
        raise InvalidValueError("bodies", {}, "at least one body model")
    if not isinstance(grid, (int, float)) or not grid > 0:
        raise InvalidValueError("grid", grid, "a positive number of metres")
    for body in bodies.values():
        body.check_links(robot.links)
    _check_frame(robot, tip)
    if elbow is not None:
        _check_frame(robot, elbow)
    t0 = time.perf_counter()
    values = joint_values(robot, joints, step_deg)
    q0 = base_configuration(robot) if q0 is None else np.asarray(q0, dtype=np.float64).copy()
    if q0.shape != (robot.nq,):
        raise InvalidValueError("q0 shape", q0.shape, f"({robot.nq},)")
    model = robot.model
    idx_q = [model.joints[model.getJointId(j)].idx_q for j in joints]
    shape = [len(v) for v in values]
    timings: dict[str, float] = {}

    # wrist and elbow positions
    t = time.perf_counter()
    tip_depth = _frame_depth(robot, tip, joints)
    tip_pos = _positions(robot, tip, joints, idx_q, values, q0, tip_depth)
    tip_cells = np.repeat(_cells(tip_pos, grid), int(np.prod(shape[tip_depth:])))
    elbow_cells = None
    if elbow is not None:
        e_depth = _frame_depth(robot, elbow, joints)
        elbow_cells = np.repeat(_cells(_positions(robot, elbow, joints, idx_q, values, q0, e_depth), grid),
                                int(np.prod(shape[e_depth:])))
    timings["kinematics"] = time.perf_counter() - t

    # pairs: shared between the models where their shapes agree
    t = time.perf_counter()
    per_body = {name: moving_pairs(robot, pairs if pairs is not None else b.pairs, joints)
                for name, b in bodies.items()}
    first = next(iter(bodies))
    common = [p for p in per_body[first]
              if all(p in per_body[k] for k in bodies) and _same_shapes(bodies, p)]
    hit_common = _collisions(robot, bodies[first], common, joints, idx_q, values, q0, None)
    results = {}
    for name, body in bodies.items():
        own = [p for p in per_body[name] if p not in common]
        hit = hit_common | _collisions(robot, body, own, joints, idx_q, values, q0, ~hit_common)
        free = ~hit
        pts = _unpack(np.unique(tip_cells[free]))
        epts = (_unpack(np.unique(elbow_cells[free])) if elbow_cells is not None
                else np.zeros((0, 3), dtype=np.int64))
        results[name] = BodyWorkspace(per_body[name], free, pts, epts)
    timings["collisions"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0
    return WorkspaceResult(robot.name, list(joints), tip, elbow, float(step_deg), values, float(grid),
                           _unpack(np.unique(tip_cells)), results, timings)


def paper_workspace(step_deg: float = 5.0, torso: str = "both", side: str = "right",
                    overrides: Mapping[str, float] | None = None, likely_only: bool = True,
                    robot: Robot | None = None) -> WorkspaceResult:
    """The paper's case study on its humanoid: the ``side`` arm, elliptical and/or circular torso.

    Parameters
    ----------
    step_deg : joint grid step in degrees (5° → 45·49·37·31 ≈ 2.5 M configurations).
    torso : ``"elliptical"``, ``"circular"`` or ``"both"``.
    side : which arm moves (the other one hangs at q = 0).
    overrides : dimension name -> metres (see :data:`elcaps.paper.humanoid.DIMENSIONS`). Dimensions
        that move joints (lengths, shoulder offsets) need a matching ``robot`` (see
        :func:`elcaps.paper.humanoid_files.write_robot_files`).
    likely_only : Table I pairs: likely only (default) or also the unlikely ones.
    robot : the loaded humanoid (default ``load_robot("paper-humanoid")``).
    """
    from ..robot.model import load_robot
    from .humanoid import TORSOS, arm_joint_names, arm_pairs, paper_humanoid_body

    if torso not in (*TORSOS, "both"):
        raise InvalidValueError("torso", torso, "'elliptical', 'circular' or 'both'")
    robot = robot if robot is not None else load_robot("paper-humanoid")
    names = TORSOS if torso == "both" else (torso,)
    bodies = {t: paper_humanoid_body(t, overrides, likely_only) for t in names}
    return arm_workspace(robot, bodies, arm_joint_names(side), f"{side}_wrist", f"{side}_lower_arm",
                         step_deg, GRID, robot.neutral(), arm_pairs(side, likely_only))


__all__ = [
    "GRID", "SLAB", "BodyWorkspace", "WorkspaceResult", "arm_workspace", "base_configuration",
    "circular_variant", "joint_values", "moving_pairs", "paper_workspace", "static_links",
]
