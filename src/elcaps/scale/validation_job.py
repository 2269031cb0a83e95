"""Validation against coal on the meshes, shard by shard, on Dask workers (issue 19).

:class:`ValidationJob` is :func:`elcaps.validation.validate.validate_models` cut into shards: each
worker loads the robot again (by name or URDF path, with the same SRDF and package folders), reads
the body models from their JSON text (sent by value, a few kB each; the driver fitted them once)
and runs :func:`elcaps.validation.engine.measure` on its shards. The pieces merge in shard order
(:func:`elcaps.validation.engine.merge_pieces`: counts add, the gap values of the distance samples
and the switched-off patterns concatenate) and :meth:`ValidationJob.result` assembles the same
:class:`~elcaps.validation.results.ValidationResult` as the single-process run, vertex enclosure
and the switched-off-pair audit included (both computed by the driver, once per model).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

from .._progress import check_count
from ..errors import InvalidValueError
from .jobs import ShardResult, context, provide
from .shards import DEFAULT_SHARD_SIZE, Shard
from .worker_robot import load_worker_robot, model_from_text, model_text, robot_spec

if TYPE_CHECKING:
    from ..body import BodyModel
    from ..robot.model import Robot
    from ..validation.engine import Setup
    from ..validation.results import ValidationResult


@dataclass(frozen=True)
class ValidationJob:
    """A validation run of body models against coal on a robot's meshes.

    Parameters
    ----------
    robot : a known robot name or a URDF path (what ``elcaps.load_robot`` takes).
    models : (name, the model's JSON text, ``worker_robot.model_text(body)``) per fit, in order; the
        first model's pairs are compared for all (as :func:`~elcaps.validation.validate.validate_models`).
    samples, seed : the run's configurations (shard ``i`` draws with ``shard_seed(seed, i)``); the
        runner must be given the same ``samples`` and ``seed``.
    distance_samples, mesh_distance_samples, exact, accept_disabled : as ``validate_models``.
    package_dirs, srdf, free_flyer : how the workers load ``robot``.
    nq : if given, a worker whose robot has another ``nq`` refuses the job.
    fit_seconds : (name, seconds) the driver spent fitting each model (reported; not part of the key).
    """

    shard_size: ClassVar[int] = DEFAULT_SHARD_SIZE  # configurations per shard by default

    robot: str
    models: tuple[tuple[str, str], ...]
    samples: int
    seed: int = 0
    distance_samples: int = 500
    mesh_distance_samples: int = 0
    exact: str | None = None
    accept_disabled: bool = False
    package_dirs: tuple[str, ...] = ()
    srdf: str | None = None
    free_flyer: bool | None = None
    nq: int | None = None
    fit_seconds: tuple[tuple[str, float], ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.robot, str) or not self.robot:
            raise InvalidValueError("robot", self.robot, "a known robot name or a URDF path")
        models = tuple((str(n), t) for n, t in self.models)
        if not models or not all(isinstance(t, str) for _, t in models):
            raise InvalidValueError("models", type(self.models).__name__,
                                    "at least one (name, model JSON text) pair")
        object.__setattr__(self, "models", models)
        object.__setattr__(self, "package_dirs", tuple(str(d) for d in self.package_dirs))
        for name, minimum in (("samples", 1), ("seed", 0), ("distance_samples", 0), ("mesh_distance_samples", 0)):
            object.__setattr__(self, name, check_count(name, getattr(self, name), minimum))

    @property
    def model_digests(self) -> tuple[tuple[str, str], ...]:
        return tuple((name, hashlib.sha256(text.encode()).hexdigest()) for name, text in self.models)

    @property
    def key(self) -> tuple:
        """What the context (robot, checkers, mesh oracles) depends on: not the run's size or seed, so
        runs of other sizes on the same models reuse a process's context."""
        return ("validation", self.robot, self.model_digests, self.exact, self.accept_disabled, self.package_dirs,
                self.srdf, self.free_flyer, self.nq)

    def describe(self) -> dict[str, Any]:
        return {"job": "validation", "robot": self.robot,
                "models_sha256": {name: digest for name, digest in self.model_digests},
                "samples": self.samples, "seed": self.seed, "distance_samples": self.distance_samples,
                "mesh_distance_samples": self.mesh_distance_samples, "exact": self.exact,
                "accept_disabled": self.accept_disabled, "package_dirs": list(self.package_dirs),
                "srdf": self.srdf, "free_flyer": self.free_flyer}

    def build(self) -> Setup:
        robot = load_worker_robot(self.robot, self.package_dirs, self.free_flyer, srdf=self.srdf, nq=self.nq)
        return self.setup(robot, {name: model_from_text(text, name) for name, text in self.models})

    def setup(self, robot: Robot, models: Mapping[str, BodyModel]) -> Setup:
        """The engine's :class:`~elcaps.validation.engine.Setup` of this run on ``robot`` and ``models``."""
        from ..validation.engine import prepare

        return prepare(robot, models, samples=self.samples, seed=self.seed, distance_samples=self.distance_samples,
                       mesh_distance_samples=self.mesh_distance_samples, fit_seconds=dict(self.fit_seconds),
                       accept_disabled=self.accept_disabled, exact=self.exact)

    def _run_setup(self) -> Setup:
        """This process's context for this run: its samples, seed and distance-sample counts (the built
        parts, and the enclosure found per model, are shared with other runs of the same key)."""
        from dataclasses import replace

        return replace(context(self), samples=self.samples, seed=self.seed,
                       m_dist=min(self.distance_samples, self.samples),
                       m_mesh=min(self.mesh_distance_samples, self.samples), fit_seconds=dict(self.fit_seconds))

    def run_shard(self, shard: Shard) -> ShardResult:
        """The engine's piece of one shard (counts that add, gap values and patterns that concatenate)."""
        from ..validation.engine import measure

        setup = self._run_setup()
        return measure(setup, shard.configurations(setup.robot), shard.start)

    def merge(self, results: Sequence[ShardResult]) -> ShardResult:
        from ..validation.engine import merge_pieces

        return merge_pieces(list(results))

    def result(self, merged: ShardResult, elapsed: float = 0.0, shard_size: int | None = None) -> ValidationResult:
        """The :class:`~elcaps.validation.results.ValidationResult` of the merged shards."""
        from ..validation.engine import assemble

        return assemble(self._run_setup(), merged, elapsed=elapsed, shard_size=shard_size)

    def report(self, merged: ShardResult) -> dict[str, Any]:
        """``elcaps validate --json``'s document of the merged shards."""
        return self.result(merged).to_dict()


def validation_job(robot: Robot, models: Mapping[str, BodyModel], samples: int, seed: int = 0, *,
                   distance_samples: int = 500, mesh_distance_samples: int = 0, exact: str | None = None,
                   accept_disabled: bool = False, package_dirs: Sequence[str] | None = None,
                   fit_seconds: Mapping[str, float] | None = None) -> ValidationJob:
    """The :class:`ValidationJob` of ``models`` on a loaded ``robot``, with the driver's robot and models
    already handed in as its context in this process (:func:`elcaps.scale.jobs.provide`): in-process
    shards use them, workers load the robot again by name or URDF path and read the models' JSON."""
    spec, free_flyer = robot_spec(robot)
    job = ValidationJob(
        spec, tuple((name, model_text(body)) for name, body in models.items()),
        samples=int(samples), seed=int(seed), distance_samples=int(distance_samples),
        mesh_distance_samples=int(mesh_distance_samples), exact=exact, accept_disabled=bool(accept_disabled),
        package_dirs=tuple(str(d) for d in package_dirs or ()),
        srdf=str(robot.srdf_path) if robot.srdf_path is not None else None, free_flyer=free_flyer, nq=robot.nq,
        fit_seconds=tuple((fit_seconds or {}).items()))
    provide(job, job.setup(robot, models))
    return job


__all__ = ["ValidationJob", "validation_job"]
