"""The sampled collision counts of :func:`~elcaps.collision_matrix.generate_pairs` computed shard by
shard (:mod:`elcaps.scale`): in this process, on an embedded ``LocalCluster`` or on an existing Dask
cluster, bit-identical in every case.

Shard ``i`` draws ``robot.random_configurations(size, seed=SeedSequence([seed, i]))`` (see
:mod:`elcaps.scale.shards`). The unsharded run draws the same shards of the default size (500) one
after the other, so a sharded matrix with the default shard size is the unsharded matrix of the
same seed; another shard size draws other configurations.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from ..robot.structure import Pair

if TYPE_CHECKING:
    from ..body import BodyModel
    from ..robot.model import Robot
    from ..scale import PairSamplingJob

#: The keyword arguments of generate_pairs that make its sampling sharded.
SCALE_KEYS = ("workers", "scheduler", "checkpoint", "resume", "shard_size")


def is_sharded(scale: dict[str, Any]) -> bool:
    """Whether any sharded-run option is set."""
    return any(scale.get(k) is not None for k in ("workers", "scheduler", "checkpoint", "shard_size")) \
        or bool(scale.get("resume"))  # resume alone: refused by elcaps.scale.run (no checkpoint folder)


def pair_job(robot: Robot, pairs: Sequence[Pair], oracle: str = "meshes", body: BodyModel | None = None,
             package_dirs: Sequence[str] | None = None) -> PairSamplingJob:
    """The :class:`~elcaps.scale.PairSamplingJob` that counts ``pairs``' collisions on ``robot``
    (loaded again by name or URDF path on the workers; ``body`` sent as JSON for the shapes oracle)."""
    from ..scale import PairSamplingJob
    from ..scale.worker_robot import model_text, robot_spec

    spec, free_flyer = robot_spec(robot)
    text = model_text(body) if oracle == "shapes" and body is not None else None
    return PairSamplingJob(spec, pairs=tuple(pairs), package_dirs=tuple(str(d) for d in package_dirs or ()),
                           free_flyer=free_flyer, oracle=oracle, body=text, nq=robot.nq)


def sharded_counts(robot: Robot, pairs: Sequence[Pair], samples: int, seed: int, oracle: str,
                   body: BodyModel | None, scale: dict[str, Any], package_dirs: Sequence[str] | None = None,
                   progress: bool = False) -> tuple[dict[Pair, int], dict[str, Any]]:
    """Collisions of each of ``pairs`` in ``samples`` sharded configurations.

    Parameters
    ----------
    robot : the robot (workers load it again from its name or URDF path, :func:`elcaps.scale.robot_spec`).
    pairs : P link pairs.
    oracle : ``"meshes"`` or ``"shapes"`` (then ``body``, sent to the workers by value).
    scale : ``workers``, ``scheduler``, ``checkpoint``, ``resume``, ``shard_size`` (:func:`elcaps.scale.run`).
    package_dirs : extra ``package://`` folders the workers need to load a URDF path.

    Returns
    -------
    (counts, info) : pair -> collisions, and ``{"shard_size", "shards", "computed", "resumed"}``.
    """
    from ..errors import InvalidValueError
    from ..scale import run as run_shards
    from ..scale.jobs import context

    job = pair_job(robot, pairs, oracle, body, package_dirs)
    loaded = context(job).robot  # the driver loads what the workers will: the same robot?
    if loaded.nq != robot.nq or loaded.links != robot.links:
        raise InvalidValueError("robot", job.robot, "a robot the workers can load again by name or URDF path "
                                f"(it loads with nq {loaded.nq} and {len(loaded.links)} links, not {robot.nq} "
                                f"and {len(robot.links)})")
    from ..scale.shards import DEFAULT_SHARD_SIZE

    size = scale.get("shard_size") or DEFAULT_SHARD_SIZE
    result = run_shards(job, samples, seed, progress=progress, shard_size=size, workers=scale.get("workers"),
                        scheduler=scale.get("scheduler"), checkpoint=scale.get("checkpoint"),
                        resume=bool(scale.get("resume")))
    counts = {p: int(c) for p, c in zip(pairs, result.merged["collisions"], strict=True)}
    info = {"shard_size": int(size), "shards": result.shards, "computed": result.computed,
            "resumed": result.resumed}
    return counts, info


__all__ = ["SCALE_KEYS", "is_sharded", "pair_job", "sharded_counts"]
