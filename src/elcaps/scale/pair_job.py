"""The sharded job of a sampled collision matrix: per link pair, the configurations in collision.

:class:`PairSamplingJob` counts, per shard, the configurations where each link pair collides, on
the meshes (coal, as MoveIt) or on fitted shapes (sent by value as the model's JSON text, a few
kB). :func:`elcaps.collision_matrix.generate_pairs` applies its decision rules to the merged counts.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InvalidValueError
from .jobs import ShardResult, context
from .shards import Shard
from .worker_robot import load_worker_robot, model_from_text, robot_spec

if TYPE_CHECKING:
    pass

ORACLES = ("meshes", "shapes")


@dataclass(frozen=True)
class _PairContext:
    robot: Any
    pairs: list[tuple[str, str]]
    collide: Any  # (N, nq) -> (N, P) bool


@dataclass(frozen=True)
class PairSamplingJob:
    """Per-pair collision counts of sampled configurations, for a collision matrix.

    Parameters
    ----------
    robot : a known robot name or a URDF path (what ``elcaps.load_robot`` takes).
    pairs : the link pairs to count, in this order; None: every pair of links with collision geometry.
    package_dirs : extra folders for ``package://`` URIs, on the workers.
    free_flyer : load the robot with a free-flyer root (None: ``load_robot``'s default for it).
    oracle : ``"meshes"`` (coal on the collision meshes) or ``"shapes"`` (the shapes of ``body``).
    body : the model's JSON text (``worker_robot.model_text(body)``) for the shapes oracle.
    nq : if given, a worker whose robot has another ``nq`` refuses the job (a robot loaded otherwise).
    """

    robot: str
    pairs: tuple[tuple[str, str], ...] | None = None
    package_dirs: tuple[str, ...] = ()
    free_flyer: bool | None = None
    oracle: str = "meshes"
    body: str | None = None
    nq: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.robot, str) or not self.robot:
            raise InvalidValueError("robot", self.robot, "a known robot name or a URDF path")
        if self.oracle not in ORACLES:
            raise InvalidValueError("oracle", self.oracle, " or ".join(ORACLES))
        if self.oracle == "shapes" and not isinstance(self.body, str):
            raise InvalidValueError("body", type(self.body).__name__, "the model's JSON text for the shapes oracle")
        if self.pairs is not None:
            object.__setattr__(self, "pairs", tuple((str(a), str(b)) for a, b in self.pairs))
        object.__setattr__(self, "package_dirs", tuple(str(d) for d in self.package_dirs))

    @property
    def body_digest(self) -> str | None:
        return None if self.body is None else hashlib.sha256(self.body.encode()).hexdigest()

    @property
    def key(self) -> tuple:
        return ("pairs", self.robot, self.pairs, self.package_dirs, self.free_flyer, self.oracle, self.body_digest)

    def describe(self) -> dict[str, Any]:
        return {"job": "pairs", "robot": self.robot,
                "pairs": None if self.pairs is None else [list(p) for p in self.pairs],
                "package_dirs": list(self.package_dirs), "free_flyer": self.free_flyer, "oracle": self.oracle,
                "body_sha256": self.body_digest}

    def build(self) -> _PairContext:
        from ..robot.structure import all_pairs

        robot = load_worker_robot(self.robot, self.package_dirs, self.free_flyer, nq=self.nq)
        pairs = list(self.pairs) if self.pairs is not None else all_pairs(robot)
        if self.oracle == "meshes":
            from ..robot.mesh_oracle import MeshOracle

            oracle = MeshOracle(robot, pairs)
            return _PairContext(robot, pairs, oracle.collisions)
        from ..collision_matrix.sampling import ShapeOracle

        body = model_from_text(self.body or "{}", "body")
        return _PairContext(robot, pairs, ShapeOracle(robot, body, pairs))

    def run_shard(self, shard: Shard) -> ShardResult:
        """``samples`` (1,) and ``collisions`` (P,): configurations of the shard where each pair collides."""
        ctx = context(self)
        Q = shard.configurations(ctx.robot)
        hits = ctx.collide(Q) if ctx.pairs else np.zeros((len(Q), 0), dtype=bool)
        return {"samples": np.array([len(Q)], dtype=np.int64), "collisions": hits.sum(0).astype(np.int64)}

    def report(self, merged: ShardResult) -> dict[str, Any]:
        pairs = context(self).pairs
        return {"robot": self.robot, "samples": int(merged["samples"][0]),
                "pairs": [{"pair": list(p), "collisions": int(c)} for p, c in zip(pairs, merged["collisions"],
                                                                                   strict=True)]}


__all__ = ["PairSamplingJob", "robot_spec"]  # robot_spec: also from its home, .worker_robot
