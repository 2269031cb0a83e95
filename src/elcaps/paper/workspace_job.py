"""The arm-workspace study in shards of grid indices, on Dask workers (issue 19).

:class:`WorkspaceJob` describes the study (robot name or URDF path, the body models as JSON text,
joints, frames, step, base configuration); each worker builds its :class:`~elcaps.paper.workspace_grid.ArmGrid`
once and evaluates shards ``[start, start + size)`` of the grid's flat indices (no random draw: the
shards' seeds are unused). A shard returns its free masks (bit-packed), and the distinct wrist and
elbow cells reached; merging concatenates the masks in index order and unites the cell sets, so the
result is :func:`~elcaps.paper.workspace.arm_workspace`'s, whatever ran the shards.
"""

from __future__ import annotations

import hashlib
import json
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ..errors import InvalidValueError
from .results import BodyWorkspace, WorkspaceResult, _unpack

if TYPE_CHECKING:
    from ..body import BodyModel
    from ..robot.model import Robot
    from ..scale.shards import Shard

ShardResult = dict[str, np.ndarray]
PAPER = "paper-humanoid"


@dataclass(frozen=True)
class _Context:
    arm: Any  # ArmGrid
    tmp: Any  # the folder of a rebuilt humanoid's files, kept while the context lives


@dataclass(frozen=True)
class WorkspaceJob:
    """The arm workspace of body models on a robot, over shards of its joint grid.

    Parameters
    ----------
    robot : a known robot name or a URDF path.
    bodies : (name, the model's JSON text) per body model, in order.
    joints, tip, elbow, step_deg, grid, pairs : as :func:`elcaps.paper.workspace.arm_workspace`.
    q0 : the other joints' values (nq floats).
    package_dirs, free_flyer : how the workers load ``robot``.
    overrides : (name, metres) of :data:`elcaps.paper.humanoid.DIMENSIONS`: the workers rebuild the
        paper humanoid's files with them (``robot`` must be ``paper-humanoid``).
    """

    shard_size: ClassVar[int] = 65536  # configurations per shard by default

    robot: str
    bodies: tuple[tuple[str, str], ...]
    joints: tuple[str, ...]
    tip: str
    elbow: str | None
    step_deg: float
    grid: float
    q0: tuple[float, ...]
    pairs: tuple[tuple[str, str], ...] | None = None
    package_dirs: tuple[str, ...] = ()
    free_flyer: bool | None = None
    overrides: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        if self.overrides and self.robot != PAPER:
            raise InvalidValueError("overrides", dict(self.overrides), f"only with the robot {PAPER}")
        if not self.bodies:
            raise InvalidValueError("bodies", {}, "at least one body model")

    @property
    def key(self) -> tuple:
        return ("workspace", json.dumps(self.describe(), sort_keys=True))

    def describe(self) -> dict[str, Any]:
        return {"job": "workspace", "robot": self.robot,
                "bodies": [[n, hashlib.sha256(text.encode()).hexdigest()] for n, text in self.bodies],
                "joints": list(self.joints), "tip": self.tip, "elbow": self.elbow, "step_deg": self.step_deg,
                "grid": self.grid, "q0": list(self.q0),
                "pairs": None if self.pairs is None else [list(p) for p in self.pairs],
                "package_dirs": list(self.package_dirs), "free_flyer": self.free_flyer,
                "overrides": [[n, v] for n, v in self.overrides]}

    def build(self) -> _Context:
        from ..scale.worker_robot import load_worker_robot, model_from_text
        from .workspace_grid import ArmGrid

        tmp = None
        if self.overrides:  # the paper humanoid's files rebuilt with these dimensions
            from .humanoid_files import write_robot_files

            tmp = tempfile.TemporaryDirectory(prefix="elcaps-humanoid-")
            robot = load_worker_robot(str(write_robot_files(tmp.name, dict(self.overrides))))
            robot.name = PAPER
        else:
            robot = load_worker_robot(self.robot, self.package_dirs, self.free_flyer)
        bodies = {n: model_from_text(text, n) for n, text in self.bodies}
        arm = ArmGrid.build(robot, bodies, self.joints, self.tip, self.elbow, self.step_deg, self.grid,
                            np.array(self.q0, dtype=np.float64), self.pairs)
        return _Context(arm, tmp)

    def run_shard(self, shard: Shard) -> ShardResult:
        """Configurations ``shard.start .. shard.start + shard.size - 1`` of the grid."""
        from ..scale.jobs import context

        arm = context(self).arm
        part = arm.evaluate(shard.start, shard.start + shard.size)
        out: ShardResult = {"configurations": np.array([shard.size], dtype=np.int64),
                            "tip": np.unique(part["tip"])}
        for name, free in part["free"].items():
            out[f"free/{name}"] = np.packbits(free)
            out[f"points/{name}"] = np.unique(part["tip"][free])
            if part["elbow"] is not None:
                out[f"elbow/{name}"] = np.unique(part["elbow"][free])
        return out

    def merge(self, results: Sequence[ShardResult]) -> ShardResult:
        """Shard results in index order -> free masks concatenated, cell sets united (sorted, distinct)."""
        merged: ShardResult = {"configurations": np.array([sum(int(r["configurations"][0]) for r in results)])}
        for name in results[0]:
            if name.startswith("free/"):
                merged[name] = np.concatenate([np.unpackbits(r[name], count=int(r["configurations"][0])).astype(bool)
                                               for r in results])
            elif name != "configurations":
                merged[name] = np.unique(np.concatenate([r[name] for r in results]))
        return merged

    def result(self, merged: ShardResult, timings: Mapping[str, float] | None = None) -> WorkspaceResult:
        """The merged shards as :func:`~elcaps.paper.workspace.arm_workspace`'s :class:`WorkspaceResult`."""
        from ..scale.jobs import context

        arm = context(self).arm
        bodies = {}
        for name in arm.bodies:
            elbow = _unpack(merged[f"elbow/{name}"]) if arm.elbow is not None else np.zeros((0, 3), dtype=np.int64)
            bodies[name] = BodyWorkspace(arm.pairs[name], merged[f"free/{name}"], _unpack(merged[f"points/{name}"]),
                                         elbow)
        return WorkspaceResult(arm.robot.name, list(arm.joints), arm.tip, arm.elbow, arm.step_deg, arm.values,
                               arm.grid, _unpack(merged["tip"]), bodies, dict(timings or {}))

    def report(self, merged: ShardResult) -> dict[str, Any]:
        """The JSON summary of :meth:`result` (without timings)."""
        summary = self.result(merged).summary()
        summary.pop("seconds")
        return summary


def workspace_job(robot: Robot, bodies: Mapping[str, BodyModel], joints: Sequence[str], tip: str,
                  elbow: str | None = None, step_deg: float = 5.0, grid: float = 0.02, q0: np.ndarray | None = None,
                  pairs: Sequence[tuple[str, str]] | None = None, package_dirs: Sequence[str] | None = None,
                  overrides: Mapping[str, float] | None = None) -> WorkspaceJob:
    """The :class:`WorkspaceJob` of :func:`~elcaps.paper.workspace.arm_workspace`'s arguments; the
    workers load ``robot`` again by name or URDF path (:func:`elcaps.scale.robot_spec`), or rebuild the
    paper humanoid with ``overrides``."""
    from ..scale.worker_robot import model_text, robot_spec
    from .workspace_grid import base_configuration

    spec, free_flyer = (PAPER, None) if overrides else robot_spec(robot)
    q = base_configuration(robot) if q0 is None else np.asarray(q0, dtype=np.float64)
    return WorkspaceJob(spec, tuple((n, model_text(b)) for n, b in bodies.items()),
                        tuple(joints), tip, elbow, float(step_deg), float(grid), tuple(float(v) for v in q),
                        None if pairs is None else tuple((str(a), str(b)) for a, b in pairs),
                        tuple(str(d) for d in package_dirs or ()), free_flyer,
                        tuple(sorted((str(k), float(v)) for k, v in (overrides or {}).items())))


def sharded_workspace(robot: Robot, bodies: Mapping[str, BodyModel], joints: Sequence[str], tip: str,
                      elbow: str | None = None, step_deg: float = 5.0, grid: float = 0.02,
                      q0: np.ndarray | None = None, pairs: Sequence[tuple[str, str]] | None = None, *,
                      package_dirs: Sequence[str] | None = None, overrides: Mapping[str, float] | None = None,
                      workers: int | None = None, scheduler: str | None = None, checkpoint: str | None = None,
                      resume: bool = False, shard_size: int | None = None,
                      progress: bool = False) -> tuple[WorkspaceResult, Any]:
    """:func:`~elcaps.paper.workspace.arm_workspace` in shards (:func:`elcaps.scale.run`): in this
    process, on ``workers`` processes or the cluster at ``scheduler``, checkpointed and resumable.

    Returns
    -------
    (WorkspaceResult, RunResult) ; the first equals ``arm_workspace``'s (timings aside).
    """
    from ..scale import run
    from ..scale.jobs import context

    t0 = time.perf_counter()
    job = workspace_job(robot, bodies, joints, tip, elbow, step_deg, grid, q0, pairs, package_dirs, overrides)
    arm = context(job).arm  # the driver builds what the workers will: checks the inputs, and the same robot?
    if arm.robot.nq != robot.nq or arm.robot.links != robot.links:
        raise InvalidValueError("robot", job.robot, "a robot the workers can load again by name or URDF path "
                                f"(it loads with nq {arm.robot.nq}, not {robot.nq})")
    done = run(job, arm.n_configurations, 0, shard_size=shard_size, workers=workers, scheduler=scheduler,
               checkpoint=checkpoint, resume=resume, progress=progress)
    return job.result(done.merged, {"total": time.perf_counter() - t0}), done


__all__ = ["WorkspaceJob", "sharded_workspace", "workspace_job"]
