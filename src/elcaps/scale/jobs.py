"""What a job of a sharded run is, and how its shard results merge. The jobs: validation against coal
on the meshes (:mod:`elcaps.scale.validation_job`), pair sampling (:mod:`elcaps.scale.pair_job`), the
workspace grid (:mod:`elcaps.paper.workspace_job`).

A job is a small, picklable description (robot name or URDF path, model file, options). Workers
receive the description, never a robot: :func:`context` builds the robot, the checker and the mesh
oracle once per process (a module-level cache keyed by :attr:`key`) and every later shard of the
same job on that process reuses them.

Every shard returns a dict of arrays keyed by name; the runner hands the results to the job's merge
in shard-index order (by default :func:`merge`, adding them key by key), so the merged result does
not depend on how the shards were spread or in which order they finished.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, Protocol

import numpy as np

from .shards import Shard

ShardResult = dict[str, np.ndarray]

_CONTEXTS: dict[tuple, Any] = {}


class Job(Protocol):
    """What the runner needs of a job. A job may also have ``shard_size`` (its default shard size) and
    ``merge(results)`` (the shard results in index order -> merged; default :func:`merge`, adding)."""

    @property
    def key(self) -> tuple: ...

    def describe(self) -> dict[str, Any]: ...

    def build(self) -> Any: ...

    def run_shard(self, shard: Shard) -> ShardResult: ...

    def report(self, merged: ShardResult) -> dict[str, Any]: ...


def context(job: Job) -> Any:
    """``job.build()``, built once per process and job (keyed by ``job.key``; :func:`provide` may
    hand it in ahead)."""
    ctx = _CONTEXTS.get(job.key)
    if ctx is None:
        ctx = _CONTEXTS[job.key] = job.build()
    return ctx


def provide(job: Job, ctx: Any) -> None:
    """Use ``ctx`` as ``job``'s context in this process (the driver's own robot and models, already built)."""
    _CONTEXTS[job.key] = ctx


def merge(results: Iterable[ShardResult]) -> ShardResult:
    """Add shard results key by key (integer counts and histograms)."""
    merged: ShardResult = {}
    for result in results:
        for name, value in result.items():
            merged[name] = merged[name] + value if name in merged else np.array(value, copy=True)
    return merged


__all__ = ["Job", "ShardResult", "context", "merge", "provide"]
