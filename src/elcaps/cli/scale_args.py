"""The command-line options of sharded runs (``--workers``, ``--scheduler``, ``--checkpoint``, ``--resume``).

``validate``, ``pairs`` (when it samples) and ``workspace`` add them with :func:`add_scale_arguments`
and turn the parsed namespace into :class:`elcaps.scale.ScaleOptions` with :func:`scale_options`,
or None when none was given (the command then runs as it always did).
"""

from __future__ import annotations

import argparse

from ..scale.runner import ScaleOptions
from ..scale.shards import DEFAULT_SHARD_SIZE
from .common import positive_int


def add_scale_arguments(parser: argparse.ArgumentParser, shard_default: int = DEFAULT_SHARD_SIZE) -> None:
    """Add ``--workers N``, ``--scheduler ADDRESS``, ``--checkpoint DIR``, ``--resume``, ``--shard-size N``
    (``shard_default``: the default the command's job uses, for the help text)."""
    group = parser.add_argument_group("running on several processes or a Dask cluster (pip install 'elcaps[dask]')")
    where = group.add_mutually_exclusive_group()
    where.add_argument("--workers", type=positive_int, default=None, metavar="N",
                       help="run the shards on an embedded Dask LocalCluster of N worker processes")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run the shards on an existing Dask cluster (e.g. tcp://host:8786)")
    group.add_argument("--checkpoint", default=None, metavar="DIR",
                       help="write each finished shard to DIR (atomically), to resume an interrupted run")
    group.add_argument("--resume", action="store_true",
                       help="pick up the run held in --checkpoint DIR: finished shards are read, not recomputed")
    group.add_argument("--shard-size", type=positive_int, default=None, metavar="N",
                       help=f"configurations per shard (default {shard_default}); sampled results depend on it")


def scale_options(args: argparse.Namespace) -> ScaleOptions | None:
    """The sharded-run options of ``args``; None when no scale option was given (run as before).

    ``--resume`` without ``--checkpoint`` is refused here, by :class:`ScaleOptions` (exit 2 through
    the usual ElcapsError path), before the command loads or fits anything.
    """
    given = (args.workers is not None or args.scheduler is not None or args.checkpoint is not None or args.resume
             or args.shard_size is not None)
    if not given:
        return None
    return ScaleOptions(workers=args.workers, scheduler=args.scheduler, checkpoint=args.checkpoint,
                        resume=bool(args.resume), shard_size=args.shard_size)


__all__ = ["add_scale_arguments", "scale_options"]
