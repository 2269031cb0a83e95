"""Sharded, resumable runs of elcaps' long jobs, in-process or on Dask distributed (issue 19).

A run cuts N configurations into :class:`~elcaps.scale.shards.Shard` s, each with its own seed
derived from the run's seed and the shard's index, so the result does not depend on where (or on
how many workers) the shards ran. See ``docs/scale.md``.

>>> import elcaps
>>> from elcaps.scale import run, validation_job
>>> robot = elcaps.load_robot("panda")                                      # doctest: +SKIP
>>> job = validation_job(robot, {"model": elcaps.fit(robot)}, samples=2000, seed=0)  # doctest: +SKIP
>>> done = run(job, samples=2000, seed=0, workers=2)                        # doctest: +SKIP
>>> job.result(done.merged).passed                                          # doctest: +SKIP
"""

from .pair_job import PairSamplingJob
from .runner import RunResult, ScaleOptions, run
from .shards import Shard, make_shards, run_configurations, shard_seed
from .validation_job import ValidationJob, validation_job
from .worker_robot import robot_spec

__all__ = ["PairSamplingJob", "RunResult", "ScaleOptions", "Shard", "ValidationJob", "make_shards", "robot_spec",
           "run", "run_configurations", "shard_seed", "validation_job"]
