"""Helpers shared by the Dask scale-out tests (test modules never import each other): coal's
link-pair collisions on the meshes, and a worker plugin that kills its worker on the first shard."""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import pytest

distributed = pytest.importorskip("distributed")
cloudpickle = pytest.importorskip("cloudpickle")
cloudpickle.register_pickle_by_value(sys.modules[__name__])  # KillFirstShard goes to the workers by value


class Interrupted(Exception):
    """Raised by :func:`stop_after`: the driver stopped mid-run."""


def stop_after(shards: int):
    """An ``on_shard`` callback of :func:`elcaps.scale.run` that stops the run after ``shards`` shards."""

    def on_shard(finished: int) -> None:
        if finished == shards:
            raise Interrupted

    return on_shard


def coal_counts(robot, pairs, Q):
    """(N, P) link-pair collisions from pin.computeCollisions on the meshes, the independent reference."""
    gm = robot.collision_model.copy()
    gm.removeAllCollisionPairs()
    owner = []
    for k, (a, b) in enumerate(pairs):
        for ga in robot.geometry_ids(a):
            for gb in robot.geometry_ids(b):
                gm.addCollisionPair(pin.CollisionPair(int(ga), int(gb)))
                owner.append(k)
    gd, data = pin.GeometryData(gm), robot.model.createData()
    hits = np.zeros((len(Q), len(pairs)), dtype=bool)
    for i, q in enumerate(Q):
        pin.computeCollisions(robot.model, data, gm, gd, q, False)
        for g, result in enumerate(gd.collisionResults):
            hits[i, owner[g]] |= result.isCollision()
    return hits


@dataclass
class KillFirstShard(distributed.WorkerPlugin):
    """The worker process dies (os._exit) when it starts the first shard that finds the flag file."""

    flag: str

    def transition(self, key, start, finish, **kwargs):
        if finish == "executing" and "elcaps-shard" in str(key):
            try:
                os.remove(self.flag)  # atomic: exactly one shard claims the flag
            except FileNotFoundError:
                return
            os._exit(1)
