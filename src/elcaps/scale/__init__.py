"""Sharded, resumable runs of elcaps' long jobs, in-process or on Dask distributed (issue 19).

A run cuts N configurations into :class:`~elcaps.scale.shards.Shard` s, each with its own seed
derived from the run's seed and the shard's index, so the result does not depend on where (or on
how many workers) the shards ran. See ``docs/scale.md``.

>>> from elcaps.scale import ValidationJob, run
>>> result = run(ValidationJob("panda"), samples=2000, seed=0, workers=2)   # doctest: +SKIP
"""

from .jobs import ValidationJob
from .pair_job import PairSamplingJob, robot_spec
from .runner import RunResult, ScaleOptions, run
from .shards import Shard, make_shards, shard_seed

__all__ = ["PairSamplingJob", "RunResult", "ScaleOptions", "Shard", "ValidationJob", "make_shards", "robot_spec",
           "run", "shard_seed"]
