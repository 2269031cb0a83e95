"""The arm-workspace grid (:class:`ArmGrid`): its inputs and the evaluation of any range of it.

The grid is the C-order product of the arm joints' values (the first joint varies slowest); flat
index ``f`` of the grid is one configuration. :meth:`ArmGrid.evaluate` computes, for the
configurations ``start..stop-1``, the wrist and elbow grid cells and, per body model, which are free
of self-collision. Each configuration's answer depends only on its index, so the grid can be
evaluated in one range (:func:`elcaps.paper.workspace.arm_workspace`) or in shards on several
processes (:mod:`elcaps.paper.workspace_job`) with the same result.

Cost: a pair whose two links move only with the first ``d`` of the arm's joints (an upper arm
moves with the three shoulder joints, not with the elbow) is evaluated once per combination of
those ``d`` joints in the range and broadcast over the others; pairs whose shapes are the same in
every body model are evaluated once; a model's own pairs only where the shared ones found no collision.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..body import BodyModel
from ..errors import InvalidValueError, UnknownLinkError, UnsupportedJointError
from ..robot.model import Robot
from .results import _pack

CHUNK = 131072  # configurations per batch (bounds memory: (CHUNK, nq) floats)
_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
Pair = tuple[str, str]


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


def _frame_deps(robot: Robot, joints: Sequence[str], frame_id: int) -> frozenset[int]:
    model = robot.model
    pj = model.frames[frame_id].parentJoint
    return frozenset(i for i, name in enumerate(joints) if pj in set(model.subtrees[model.getJointId(name)]))


def _joint_deps(robot: Robot, joints: Sequence[str], link: str) -> frozenset[int]:
    """Indices (into ``joints``) of the grid joints that move ``link``."""
    return _frame_deps(robot, joints, robot.frame_ids[link])


def _prefix_depth(deps: frozenset[int], n_joints: int) -> int:
    """d such that ``deps`` is joints 0..d-1 (``n_joints`` if it is not a prefix)."""
    d = max(deps) + 1 if deps else 0
    return d if deps == frozenset(range(d)) else n_joints


def moving_pairs(robot: Robot, pairs: Sequence[Pair], joints: Sequence[str]) -> list[Pair]:
    """The pairs whose two links move relative to each other when ``joints`` move.

    A pair qualifies when the grid joints that move one link differ from those that move the other
    (at least one link moves); pairs of links carried rigidly together (e.g. a hand's links when
    only the shoulder and elbow move), or never moved, keep their distance at the base
    configuration and are left out.
    """
    return [p for p in pairs if _joint_deps(robot, joints, p[0]) != _joint_deps(robot, joints, p[1])]


def _same_shapes(bodies: Mapping[str, BodyModel], pair: Pair) -> bool:
    ref = next(iter(bodies.values()))
    for link in pair:
        want = [s.to_dict() for s in ref.shapes_of(link)]
        for b in bodies.values():
            if [s.to_dict() for s in b.shapes_of(link)] != want:
                return False
    return True


def _check_frame(robot: Robot, frame: str) -> None:
    if not robot.model.existFrame(frame):
        names = sorted({f.name for f in robot.model.frames})
        raise UnknownLinkError(frame, names)


# -- evaluation ------------------------------------------------------------------------------
def _configurations(q0: np.ndarray, idx_q: Sequence[int], values: Sequence[np.ndarray], flat: np.ndarray) -> np.ndarray:
    """Configurations at flat indices ``flat`` of the C-order grid over ``values``: (len(flat), nq)."""
    sub = np.unravel_index(flat, tuple(len(v) for v in values))
    Q = np.repeat(q0[None, :], len(flat), axis=0)
    for k, (iq, v) in enumerate(zip(idx_q, values, strict=True)):
        Q[:, iq] = v[sub[k]]
    return Q


class _Collider:
    """``in_collision`` of a fixed set of pairs (only their links' shapes), in chunks of :data:`CHUNK`."""

    def __init__(self, robot: Robot, body: BodyModel, pairs: Sequence[Pair]) -> None:
        from ..check.checker import Checker

        links = {l for p in pairs for l in p}
        shapes = [s for s in body.shapes if s.link in links]
        self.checker = Checker(robot, BodyModel(body.robot, body.urdf, shapes, list(pairs)))

    def __call__(self, Q: np.ndarray) -> np.ndarray:
        out = np.empty(len(Q), dtype=np.bool_)
        for s in range(0, len(Q), CHUNK):
            out[s:s + CHUNK] = self.checker.in_collision(Q[s:s + CHUNK])
        return out


@dataclass
class ArmGrid:
    """An arm's joint grid with its body models, ready to evaluate ranges (built once per process).

    Build with :meth:`build`; ``pairs[name]`` are the pairs checked for body ``name``.
    """

    robot: Robot
    bodies: dict[str, BodyModel]
    joints: list[str]
    tip: str
    elbow: str | None
    step_deg: float
    grid: float
    q0: np.ndarray
    values: list[np.ndarray]
    pairs: dict[str, list[Pair]]
    common: list[Pair]
    _idx_q: list[int] = field(default_factory=list, repr=False)
    _groups: dict[str, list[tuple[int, _Collider]]] = field(default_factory=dict, repr=False)
    _kin: dict[str, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def build(cls, robot: Robot, bodies: Mapping[str, BodyModel], joints: Sequence[str], tip: str,
              elbow: str | None = None, step_deg: float = 5.0, grid: float = 0.02, q0: np.ndarray | None = None,
              pairs: Sequence[Pair] | None = None) -> ArmGrid:
        """Check the inputs (as :func:`elcaps.paper.workspace.arm_workspace` documents them) and build."""
        if not bodies:
            raise InvalidValueError("bodies", {}, "at least one body model")
        if not isinstance(grid, (int, float)) or not grid > 0:
            raise InvalidValueError("grid", grid, "a positive number of metres")
        for body in bodies.values():
            body.check_links(robot.links)
        _check_frame(robot, tip)
        if elbow is not None:
            _check_frame(robot, elbow)
        values = joint_values(robot, joints, step_deg)
        q0 = base_configuration(robot) if q0 is None else np.asarray(q0, dtype=np.float64).copy()
        if q0.shape != (robot.nq,):
            raise InvalidValueError("q0 shape", q0.shape, f"({robot.nq},)")
        per_body = {name: moving_pairs(robot, pairs if pairs is not None else b.pairs, joints)
                    for name, b in bodies.items()}
        first = next(iter(bodies))
        common = [p for p in per_body[first] if all(p in per_body[k] for k in bodies) and _same_shapes(bodies, p)]
        out = cls(robot, dict(bodies), list(joints), tip, elbow, float(step_deg), float(grid), q0, values,
                  per_body, common)
        model = robot.model
        out._idx_q = [model.joints[model.getJointId(j)].idx_q for j in joints]
        out._groups = {"": out._make_groups(bodies[first], common)}
        for name, body in bodies.items():
            out._groups[name] = out._make_groups(body, [p for p in per_body[name] if p not in common])
        return out

    def _make_groups(self, body: BodyModel, pairs: Sequence[Pair]) -> list[tuple[int, _Collider]]:
        groups: dict[int, list[Pair]] = {}
        for p in pairs:
            deps = _joint_deps(self.robot, self.joints, p[0]) | _joint_deps(self.robot, self.joints, p[1])
            groups.setdefault(_prefix_depth(deps, len(self.joints)), []).append(p)
        return [(depth, _Collider(self.robot, body, group)) for depth, group in sorted(groups.items())]

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.values)

    @property
    def n_configurations(self) -> int:
        return int(np.prod(self.shape))

    def _on_prefix(self, depth: int, start: int, stop: int, fn: Any) -> np.ndarray:
        """``fn`` on the depth-``depth`` sub-grid configurations that the range ``start..stop-1`` covers
        (built :data:`CHUNK` at a time), broadcast to the range: (stop-start, ...)."""
        repeat = int(np.prod(self.shape[depth:]))
        lo, hi = start // repeat, (stop - 1) // repeat + 1
        idx_q, values = self._idx_q[:depth], self.values[:depth]
        parts = [fn(_configurations(self.q0, idx_q, values, np.arange(s, min(s + CHUNK, hi))))
                 for s in range(lo, hi, CHUNK)]
        return np.concatenate(parts)[np.arange(start, stop) // repeat - lo]

    def _collisions(self, groups: list[tuple[int, _Collider]], start: int, stop: int,
                    candidates: np.ndarray | None) -> np.ndarray:
        """(stop-start,) bool: in collision for a pair of ``groups`` (only within ``candidates`` if given)."""
        hit = np.zeros(stop - start, dtype=np.bool_)
        for depth, collide in groups:
            if depth < len(self.joints):
                hit |= self._on_prefix(depth, start, stop, collide)
                continue
            todo = ~hit if candidates is None else (candidates & ~hit)
            index = np.flatnonzero(todo)
            for s in range(0, len(index), CHUNK):
                part = index[s:s + CHUNK]
                hit[part] = collide(_configurations(self.q0, self._idx_q, self.values, start + part))
        if candidates is not None:
            hit &= candidates
        return hit

    def _cells(self, frame: str, start: int, stop: int) -> np.ndarray:
        """(stop-start,) int64 packed grid cells of ``frame``'s position (nearest ``grid`` point)."""
        from ..robot.kinematics import compile_kinematics

        model = self.robot.model
        fid = model.getFrameId(frame)
        depth = _prefix_depth(_frame_deps(self.robot, self.joints, fid), len(self.joints))
        if frame not in self._kin:
            self._kin[frame] = compile_kinematics(model, [model.frames[fid].parentJoint])
        kin = self._kin[frame]

        def cells(Q: np.ndarray) -> np.ndarray:
            return _pack(np.rint(kin.frame_placements(model, Q, [fid])[:, 0, 9:12] / self.grid).astype(np.int64))

        return self._on_prefix(depth, start, stop, cells)

    def evaluate(self, start: int, stop: int) -> dict[str, Any]:
        """Configurations ``start..stop-1`` (0 <= start < stop <= n_configurations).

        Returns
        -------
        dict with ``tip`` (M,) int64 packed wrist cells, ``elbow`` (M,) int64 or None, ``free``
        name -> (M,) bool (no collision for that body's pairs), ``seconds`` {"kinematics", "collisions"}.
        """
        if not 0 <= start < stop <= self.n_configurations:
            raise InvalidValueError("range", (start, stop), f"0 <= start < stop <= {self.n_configurations}")
        t = time.perf_counter()
        tip = self._cells(self.tip, start, stop)
        elbow = self._cells(self.elbow, start, stop) if self.elbow is not None else None
        t_kin = time.perf_counter() - t
        hit_common = self._collisions(self._groups[""], start, stop, None)
        free = {name: ~(hit_common | self._collisions(self._groups[name], start, stop, ~hit_common))
                for name in self.bodies}
        return {"tip": tip, "elbow": elbow, "free": free,
                "seconds": {"kinematics": t_kin, "collisions": time.perf_counter() - t - t_kin}}


__all__ = ["CHUNK", "ArmGrid", "base_configuration", "joint_values", "moving_pairs"]
