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
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..body import BodyModel
from ..errors import InvalidValueError, UnknownLinkError, UnsupportedJointError
from ..geometry.shapes import Capsule, EllipticalCapsule
from ..robot.model import Robot

GRID = 0.02  # metres: the paper maps workspace points to the nearest 2 cm
SLAB = 0.10  # metres: thickness of the paper's cross-sections
CHUNK = 131072  # configurations per batch (bounds memory: (CHUNK, nq) floats)
_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_OFFSET = 1 << 20  # grid-index offset for packing (ix, iy, iz) into one int64


# -- results ---------------------------------------------------------------------------------
@dataclass
class BodyWorkspace:
    """The workspace of one body model.

    Attributes
    ----------
    pairs : list of (link_a, link_b) checked (those that involve a moving link).
    free : (N,) bool, per configuration of the grid (C-order over the joints), True = no collision.
    points : (K, 3) int64 grid indices of the feasible wrist points (position ≈ index · grid).
    elbow_points : (E, 3) int64 grid indices of the feasible elbow points (empty without an elbow).
    """

    pairs: list[tuple[str, str]]
    free: np.ndarray
    points: np.ndarray
    elbow_points: np.ndarray

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def n_free(self) -> int:
        return int(self.free.sum())


@dataclass
class WorkspaceResult:
    """The workspace of an arm for one or more body models.

    Attributes
    ----------
    robot : str
    joints : list of joint names, in grid order (the first varies slowest).
    tip, elbow : frame names (elbow may be None).
    step_deg : grid step in degrees.
    values : per joint, the (n_j,) grid of joint values in radians.
    grid : cell size in metres.
    all_points : (K, 3) grid indices reached by the wrist ignoring collisions.
    bodies : name -> :class:`BodyWorkspace`.
    """

    robot: str
    joints: list[str]
    tip: str
    elbow: str | None
    step_deg: float
    values: list[np.ndarray]
    grid: float
    all_points: np.ndarray
    bodies: dict[str, BodyWorkspace]
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def n_configurations(self) -> int:
        return int(np.prod([len(v) for v in self.values]))

    def points(self) -> dict[str, int]:
        """Number of feasible wrist grid points per body model."""
        return {k: v.n_points for k, v in self.bodies.items()}

    def reduction_percent(self, reference: str = "elliptical", other: str = "circular") -> float | None:
        """How many fewer feasible points ``other`` has than ``reference``, in percent."""
        if reference not in self.bodies or other not in self.bodies:
            return None
        ref, oth = self.bodies[reference].n_points, self.bodies[other].n_points
        return 100.0 * (ref - oth) / ref if ref else None

    def difference(self, reference: str = "elliptical", other: str = "circular") -> tuple[np.ndarray, np.ndarray]:
        """Grid points feasible with ``reference`` only, and with ``other`` only: (K1, 3), (K2, 3)."""
        a, b = self.bodies[reference].points, self.bodies[other].points
        ka, kb = _pack(a), _pack(b)
        return a[~np.isin(ka, kb)], b[~np.isin(kb, ka)]

    def summary(self) -> dict[str, Any]:
        """The JSON summary (keys of DESIGN.md's ``workspace`` row and more)."""
        out: dict[str, Any] = {
            "robot": self.robot, "joints": self.joints, "tip": self.tip, "elbow": self.elbow,
            "step_deg": self.step_deg, "grid_m": self.grid, "configurations": self.n_configurations,
            "points": self.points(), "reduction_percent": self.reduction_percent(),
            "points_without_collision_check": len(self.all_points),
            "free_configurations": {k: v.n_free for k, v in self.bodies.items()},
            "elbow_points": {k: len(v.elbow_points) for k, v in self.bodies.items()},
            "pairs": {k: [list(p) for p in v.pairs] for k, v in self.bodies.items()},
            "seconds": dict(self.timings),
        }
        if "elliptical" in self.bodies and "circular" in self.bodies:
            only_e, only_c = self.difference()
            out["only_elliptical"] = len(only_e)
            out["only_circular"] = len(only_c)
        return out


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


def _pack(cells: np.ndarray) -> np.ndarray:
    c = np.asarray(cells, dtype=np.int64) + _OFFSET
    return (c[:, 0] << 42) | (c[:, 1] << 21) | c[:, 2]


def _unpack(keys: np.ndarray) -> np.ndarray:
    keys = np.asarray(keys, dtype=np.int64)
    mask = (1 << 21) - 1
    return np.column_stack([(keys >> 42) & mask, (keys >> 21) & mask, keys & mask]) - _OFFSET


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
        :func:`elcaps.paper.humanoid.write_robot_files`).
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


# -- figures (the paper's Figs. 6-8) -----------------------------------------------------------
def _static_shapes(robot: Robot, body: BodyModel, pairs: Sequence[tuple[str, str]], joints: Sequence[str],
                   q0: np.ndarray) -> list:
    """World-frame shapes at ``q0`` of the links in ``pairs`` that the arm's joints do not move."""
    links = {l for p in pairs for l in p if not _joint_deps(robot, joints, l)}
    placements = robot.link_placements(q0)
    return [s.shape.transformed(placements[s.link].rotation, placements[s.link].translation)
            for s in body.shapes if s.link in links]


def plot_cross_sections(path, cells: np.ndarray, grid: float, title: str, shapes: Sequence = (),
                        highlight: np.ndarray | None = None, slab: float = SLAB, outline: Sequence = ()) -> None:
    """Horizontal cross-sections ``slab`` thick of workspace grid cells, top view, as a PNG.

    Parameters
    ----------
    path : output PNG.
    cells : (K, 3) int grid indices (position = index · grid).
    shapes : world-frame shapes drawn in grey where they cut the slab's middle plane.
    highlight : optional (H, 3) cells drawn in red on top (e.g. points lost with another model).
    outline : world-frame shapes drawn as a dashed outline (e.g. the other torso).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    layers = max(1, round(slab / grid))  # grid layers per slab; slabs are whole layers of cells
    cz = np.asarray(cells, dtype=np.int64).reshape(-1, 3)[:, 2]
    hz = None if highlight is None or len(highlight) == 0 else np.asarray(highlight, dtype=np.int64)[:, 2]
    pts = np.asarray(cells, dtype=np.float64).reshape(-1, 3) * grid
    hl = None if hz is None else np.asarray(highlight, dtype=np.float64) * grid
    allz = cz if hz is None else np.concatenate([cz, hz])
    if len(allz) == 0:
        allz = np.zeros(1, dtype=np.int64)
    k0 = int(allz.min() // layers)
    n_slabs = int(allz.max() // layers) - k0 + 1
    ncol = math.ceil(math.sqrt(n_slabs))
    nrow = math.ceil(n_slabs / ncol)
    both = pts if hl is None else np.vstack([pts, hl])
    lo = both[:, :2].min(axis=0) - 0.05 if len(both) else np.array([-1.0, -1.0])
    hi = both[:, :2].max(axis=0) + 0.05 if len(both) else np.array([1.0, 1.0])
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.2 * ncol, 3.2 * nrow), squeeze=False)
    gx, gy = np.meshgrid(np.arange(lo[1], hi[1], 0.005), np.arange(lo[0], hi[0], 0.005))
    for k in range(nrow * ncol):
        ax = axes[k // ncol][k % ncol]
        if k >= n_slabs:
            ax.axis("off")
            continue
        ka = (k0 + k) * layers  # first grid layer of the slab
        za, zb = (ka - 0.5) * grid, (ka + layers - 0.5) * grid
        if shapes:
            plane = np.column_stack([gy.ravel(), gx.ravel(), np.full(gx.size, (za + zb) / 2)])
            inside = np.zeros(gx.size, dtype=bool)
            for s in shapes:
                inside |= s.contains(plane)
            ax.contourf(gx, gy, inside.reshape(gx.shape).astype(float), levels=[0.5, 1.5], colors=["0.75"])
        if outline:
            plane = np.column_stack([gy.ravel(), gx.ravel(), np.full(gx.size, (za + zb) / 2)])
            inside = np.zeros(gx.size, dtype=bool)
            for s in outline:
                inside |= s.contains(plane)
            if inside.any():
                ax.contour(gx, gy, inside.reshape(gx.shape).astype(float), levels=[0.5], colors=["k"],
                           linestyles="dashed", linewidths=0.8)
        sel = (cz >= ka) & (cz < ka + layers)
        if sel.any():
            _cell_image(ax, pts[sel, :2], grid, lo, hi, cmap="viridis", vmax=layers)
        if hl is not None:
            sel = (hz >= ka) & (hz < ka + layers)
            if sel.any():
                _cell_image(ax, hl[sel, :2], grid, lo, hi, cmap="autumn", vmax=None)
        ax.set_title(f"z {ka * grid:+.2f} … {(ka + layers - 1) * grid:+.2f} m ({layers} layers)", fontsize=9)
        ax.set_xlim(lo[1], hi[1])
        ax.set_ylim(lo[0], hi[0])
        ax.set_aspect("equal")
        ax.invert_xaxis()  # top view: the robot's left (+y) on the left, forward (+x) up
        ax.tick_params(labelsize=7)
    fig.suptitle(title + "\n(top view, x forward up, y to the robot's left; colour: points among the slab's "
                 f"{layers} layers" + ("; red: lost" if hl is not None else "") + ")", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _cell_image(ax, xy: np.ndarray, grid: float, lo: np.ndarray, hi: np.ndarray, cmap: str,
                vmax: float | None) -> None:
    """Draw grid cells (M, 2) positions (x, y) as squares of side ``grid``; colour = multiplicity."""
    i0 = np.floor(lo / grid).astype(np.int64) - 1
    i1 = np.ceil(hi / grid).astype(np.int64) + 1
    img = np.zeros((i1[0] - i0[0], i1[1] - i0[1]))
    idx = np.rint(xy / grid).astype(np.int64) - i0
    np.add.at(img, (idx[:, 0], idx[:, 1]), 1.0)
    img = np.ma.masked_equal(img, 0.0)
    extent = ((i0[1] - 0.5) * grid, (i1[1] - 0.5) * grid, (i0[0] - 0.5) * grid, (i1[0] - 0.5) * grid)
    ax.imshow(img, origin="lower", extent=extent, cmap=cmap, vmin=1, vmax=vmax or img.max(),
              interpolation="nearest", aspect="equal")


def save_figures(result: WorkspaceResult, robot: Robot, bodies: Mapping[str, BodyModel], out_dir,
                 q0: np.ndarray | None = None) -> list[str]:
    """Write the cross-section PNGs: one per body model (Figs. 7, 8) and, with both torsos, the
    difference (Fig. 6). Returns the paths written."""
    from pathlib import Path

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    q0 = base_configuration(robot) if q0 is None else q0
    written = []
    for name, ws in result.bodies.items():
        shapes = _static_shapes(robot, bodies[name], ws.pairs, result.joints, q0)
        path = out / f"workspace_{name}.png"
        plot_cross_sections(path, ws.points, result.grid, f"{result.robot}: self-collision-free wrist workspace, "
                            f"{name} ({ws.n_points} points, step {result.step_deg:g}°)", shapes)
        written.append(str(path))
    if "elliptical" in result.bodies and "circular" in result.bodies:
        only_e, _ = result.difference()
        ell = _static_shapes(robot, bodies["elliptical"], result.bodies["elliptical"].pairs, result.joints, q0)
        circ = _static_shapes(robot, bodies["circular"], result.bodies["circular"].pairs, result.joints, q0)
        changed = [s for s in circ if not any(s.to_dict() == e.to_dict() for e in ell)]
        path = out / "workspace_difference.png"
        plot_cross_sections(path, result.bodies["circular"].points, result.grid,
                            f"{result.robot}: red = feasible with the elliptical torso only ({len(only_e)} points); "
                            "dashed: the circular torso", ell, highlight=only_e, outline=changed)
        written.append(str(path))
    return written


__all__ = [
    "GRID", "SLAB", "BodyWorkspace", "WorkspaceResult", "arm_workspace", "base_configuration",
    "circular_variant", "joint_values", "moving_pairs", "paper_workspace", "plot_cross_sections",
    "save_figures", "static_links",
]
