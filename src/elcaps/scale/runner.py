"""Run a job over shards: in-process, on an embedded ``LocalCluster``, or on an existing Dask cluster.

- ``run(job, samples)`` runs every shard in this process, in index order.
- ``workers=N`` starts a ``LocalCluster`` of N worker processes (one thread each) for the run.
- ``scheduler="tcp://host:8786"`` sends the shards to an existing cluster.

The shards and their seeds are the same in the three cases (:mod:`elcaps.scale.shards`), each shard's
result is keyed by its index, and merging adds integer counts, so the result is bit-identical. A
worker that dies mid-shard loses its running shards; the scheduler gives them to another worker and
the driver records each index once. With ``checkpoint=DIR`` every finished shard is written to
``DIR/shard-NNNNNN.npz`` atomically, next to ``DIR/run.json`` (what the run is); ``resume=True``
reads the finished shards back and computes only the others.
"""

from __future__ import annotations

import json
import os
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_write, atomic_write_text
from .._progress import check_count, progress_bar
from ..errors import InvalidValueError
from .jobs import Job, ShardResult, merge
from .shards import DEFAULT_SHARD_SIZE, Shard, make_shards

CHECKPOINT_FORMAT = "elcaps.scale/1"
MANIFEST = "run.json"

#: Environment of the embedded cluster's worker processes: one compute thread each (the cores are the workers).
WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@dataclass(frozen=True)
class ScaleOptions:
    """Where and how a sharded run goes (what ``--workers/--scheduler/--checkpoint/--resume`` say)."""

    workers: int | None = None
    scheduler: str | None = None
    checkpoint: str | None = None
    resume: bool = False
    shard_size: int | None = None

    def __post_init__(self) -> None:  # refused here too, so the command line stops before fitting anything
        if self.resume and self.checkpoint is None:
            raise InvalidValueError("resume", self.resume, "a checkpoint folder to resume from (--checkpoint DIR)")

    def kwargs(self) -> dict[str, Any]:
        """The keyword arguments of :func:`run`."""
        return {"workers": self.workers, "scheduler": self.scheduler, "checkpoint": self.checkpoint,
                "resume": self.resume, "shard_size": self.shard_size}


@dataclass(frozen=True)
class RunResult:
    """A finished run.

    Attributes
    ----------
    report : dict
        ``job.report(merged)``: the JSON-able report.
    merged : dict[str, ndarray]
        The merged integer counts and histograms.
    shards : int
        Number of shards of the run.
    computed, resumed : int
        Shards computed by this call, and shards read back from the checkpoint folder.
    seconds : float
        Wall time of this call.
    shard_size : int
        Configurations per shard.
    """

    report: dict[str, Any]
    merged: ShardResult
    shards: int
    computed: int
    resumed: int
    seconds: float
    shard_size: int = DEFAULT_SHARD_SIZE


def run_shard(job: Job, shard: Shard) -> tuple[int, ShardResult]:
    """Run one shard (this is what a worker executes): ``(shard.index, result)``."""
    return shard.index, job.run_shard(shard)


# -- checkpoint folder ---------------------------------------------------------------------------
def _shard_path(folder: Path, index: int) -> Path:
    return folder / f"shard-{index:06d}.npz"


def _manifest(job: Job, samples: int, seed: int, shard_size: int, n_shards: int) -> dict[str, Any]:
    return {"format": CHECKPOINT_FORMAT, "job": job.describe(), "samples": samples, "seed": seed,
            "shard_size": shard_size, "shards": n_shards}


def _open_checkpoint(folder: Path, manifest: dict[str, Any], resume: bool, n_shards: int) -> dict[int, ShardResult]:
    """Prepare ``folder``; return the finished shards found there (only when resuming)."""
    path = folder / MANIFEST
    if folder.exists() and not folder.is_dir():
        raise InvalidValueError("checkpoint", str(folder), "a folder (or a path where one can be made)")
    existing = sorted(folder.glob("shard-*.npz")) if folder.is_dir() else []
    if path.exists():
        try:
            found = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise InvalidValueError("checkpoint", str(path), f"an {CHECKPOINT_FORMAT} run file ({exc})") from None
        if not resume:
            raise InvalidValueError("checkpoint", str(folder), "an empty folder, or resume=True (--resume) to pick "
                                    "up the run it holds")
        if found != manifest:
            raise InvalidValueError("checkpoint", str(folder), f"a folder of this run; it holds {found}",
                                    shown=str(folder))
    elif existing:
        raise InvalidValueError("checkpoint", str(folder), f"a folder with {MANIFEST} next to its shard files")
    atomic_write_text(path, json.dumps(manifest, indent=1, sort_keys=True))
    done: dict[int, ShardResult] = {}
    for index in range(n_shards):
        file = _shard_path(folder, index)
        if file.exists():
            with np.load(file) as data:
                done[index] = {name: data[name] for name in data.files}
    return done


def _save_shard(folder: Path, index: int, result: ShardResult) -> None:
    def write(tmp: str) -> None:
        arrays: dict[str, Any] = dict(result)
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    atomic_write(_shard_path(folder, index), write)


# -- executors -----------------------------------------------------------------------------------
def _in_process(job: Job, todo: list[Shard]) -> Iterator[tuple[int, ShardResult]]:
    for shard in todo:
        yield run_shard(job, shard)


@contextmanager
def _client(workers: int | None, scheduler: str | None) -> Iterator[Any]:
    try:
        from distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover - depends on the install
        raise InvalidValueError("workers" if workers else "scheduler", workers or scheduler,
                                "an install with Dask distributed (pip install 'elcaps[dask]')") from None
    if scheduler is not None:
        with Client(scheduler) as client:
            yield client
        return
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                      env=dict(WORKER_ENV)) as cluster, Client(cluster) as client:
        yield client


def _on_cluster(client: Any, job: Job, todo: list[Shard]) -> Iterator[tuple[int, ShardResult]]:
    from distributed import as_completed

    token = uuid.uuid4().hex[:12]
    futures = [client.submit(run_shard, job, shard, key=f"elcaps-shard-{token}-{shard.index}", pure=False)
               for shard in todo]
    try:
        for future in as_completed(futures):
            yield future.result()
            future.release()
    finally:
        client.cancel(futures)


# -- the run -------------------------------------------------------------------------------------
def run(job: Job, samples: int, seed: int = 0, *, shard_size: int | None = None, workers: int | None = None,
        scheduler: str | None = None, checkpoint: str | os.PathLike | None = None, resume: bool = False,
        progress: bool = False, on_shard: Callable[[int], None] | None = None) -> RunResult:
    """Run ``job`` on ``samples`` seeded configurations, cut into shards of ``shard_size``.

    Parameters
    ----------
    job : a job of :mod:`elcaps.scale.jobs` (``ValidationJob``, ``PairSamplingJob``).
    samples, seed : the run's configurations are those of :func:`elcaps.scale.shards.make_shards`.
    shard_size : configurations per shard; None: the job's ``shard_size`` attribute if it has one, else
        :data:`~elcaps.scale.shards.DEFAULT_SHARD_SIZE`.
    workers : None: in this process; N >= 1: an embedded ``LocalCluster`` of N processes.
    scheduler : address of an existing Dask scheduler (``tcp://host:8786``); excludes ``workers``.
    checkpoint : folder where finished shards are written (atomically), or None.
    resume : read the finished shards of ``checkpoint`` back instead of computing them.
    progress : one tqdm bar over the shards on stderr, with the throughput in configurations/s.
    on_shard : called with the number of finished shards after each one is recorded (an exception
        it raises stops the run; the recorded shards stay in the checkpoint folder).

    Returns
    -------
    RunResult ; the same ``report`` and ``merged`` whatever ``workers`` / ``scheduler`` / resumptions.
    """
    started = time.perf_counter()
    for name, value in (("samples", samples), ("seed", seed)):  # a job that knows its run (ValidationJob)
        if getattr(job, name, value) != value:
            raise InvalidValueError(name, value, f"the job's own {name} ({getattr(job, name)})")
    if shard_size is None:
        shard_size = getattr(job, "shard_size", DEFAULT_SHARD_SIZE)
    shards = make_shards(samples, shard_size, seed)
    if workers is not None:
        workers = check_count("workers", workers, 1)
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler):
        raise InvalidValueError("scheduler", scheduler, "a scheduler address such as tcp://host:8786")
    if scheduler is not None and workers is not None:
        raise InvalidValueError("workers", workers, "None when a scheduler address is given (the cluster has its own)")
    if resume and checkpoint is None:
        raise InvalidValueError("resume", resume, "a checkpoint folder to resume from (--checkpoint DIR)")
    folder = Path(checkpoint) if checkpoint is not None else None
    done: dict[int, ShardResult] = {}
    if folder is not None:
        manifest = _manifest(job, int(samples), int(seed), int(shard_size), len(shards))
        done = _open_checkpoint(folder, manifest, bool(resume), len(shards))
    resumed = len(done)
    todo = [s for s in shards if s.index not in done]
    sizes = {s.index: s.size for s in shards}
    with progress_bar(len(shards), "shards", progress, unit="shard") as bar:
        bar.update(resumed)
        computed_configs = 0
        t0 = time.perf_counter()

        def record(index: int, result: ShardResult) -> None:
            nonlocal computed_configs
            if index in done:  # a shard recomputed after a worker died: counted once
                return
            if folder is not None:
                _save_shard(folder, index, result)
            done[index] = result
            computed_configs += sizes[index]
            bar.update(1)
            bar.set_postfix(cfg_per_s=f"{computed_configs / max(time.perf_counter() - t0, 1e-9):.0f}")
            if on_shard is not None:
                on_shard(len(done))

        if todo and workers is None and scheduler is None:
            for index, result in _in_process(job, todo):
                record(index, result)
        elif todo:
            with _client(workers, scheduler) as client:
                for index, result in _on_cluster(client, job, todo):
                    record(index, result)
    merged = getattr(job, "merge", merge)([done[i] for i in sorted(done)])  # in index order
    return RunResult(report=job.report(merged), merged=merged, shards=len(shards), computed=len(done) - resumed,
                     resumed=resumed, seconds=time.perf_counter() - started, shard_size=int(shard_size))


__all__ = ["CHECKPOINT_FORMAT", "WORKER_ENV", "RunResult", "ScaleOptions", "run", "run_shard"]
