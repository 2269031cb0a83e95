"""Cutting a run of N configurations into shards, each with a seed of its own.

Shard ``i`` holds configurations ``[i * size, min((i + 1) * size, N))`` of the run and draws them with
``robot.random_configurations(shard.size, seed=shard.seed)``, where ``shard.seed`` comes from
``numpy.random.SeedSequence([run_seed, i])``. A shard's configurations therefore depend only on the
run's seed, the shard size and the shard's index: never on the number of workers, on which worker ran
it, or on the order shards finished. The single-process run is defined by the same shards.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._progress import check_count

#: Configurations per shard when the caller does not say.
DEFAULT_SHARD_SIZE = 500


@dataclass(frozen=True)
class Shard:
    """One piece of a run.

    Attributes
    ----------
    index : int
        Position of the shard in the run (0-based); results are keyed by it.
    start : int
        Index of the shard's first configuration in the run.
    size : int
        Number of configurations in the shard (the last shard may be shorter).
    seed : int
        The seed of the shard's configurations, derived from the run's seed and ``index``.
    """

    index: int
    start: int
    size: int
    seed: int

    def configurations(self, robot: Any) -> np.ndarray:
        """The shard's (size, nq) configurations: ``robot.random_configurations(size, seed=seed)``."""
        return robot.random_configurations(self.size, seed=self.seed)


def shard_seed(seed: int, index: int) -> int:
    """The seed of shard ``index`` of a run seeded ``seed``: a 63-bit integer from ``SeedSequence([seed, index])``."""
    check_count("seed", seed, 0)
    check_count("shard index", index, 0)
    state = np.random.SeedSequence([int(seed), int(index)]).generate_state(1, dtype=np.uint64)[0]
    return int(state >> np.uint64(1))


def make_shards(samples: int, shard_size: int = DEFAULT_SHARD_SIZE, seed: int = 0) -> list[Shard]:
    """Cut ``samples`` configurations into shards of ``shard_size`` (the last one shorter).

    Parameters
    ----------
    samples : number of configurations of the run, >= 1.
    shard_size : configurations per shard, >= 1.
    seed : the run's seed, >= 0.

    Returns
    -------
    list[Shard], ``ceil(samples / shard_size)`` long, in index order.
    """
    samples = check_count("samples", samples, 1)
    shard_size = check_count("shard_size", shard_size, 1)
    seed = check_count("seed", seed, 0)
    return [Shard(index=i, start=start, size=min(shard_size, samples - start), seed=shard_seed(seed, i))
            for i, start in enumerate(range(0, samples, shard_size))]


def run_configurations(robot: Any, samples: int, seed: int = 0, shard_size: int = DEFAULT_SHARD_SIZE) -> np.ndarray:
    """The (samples, nq) configurations of a run, shard after shard: what ``validate``, ``generate_pairs``
    and their sharded runs (any number of workers) draw for ``samples``, ``seed`` and ``shard_size``."""
    shards = make_shards(samples, shard_size, seed)
    return np.concatenate([s.configurations(robot) for s in shards])


__all__ = ["DEFAULT_SHARD_SIZE", "Shard", "make_shards", "run_configurations", "shard_seed"]
