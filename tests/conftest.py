"""Shared fixtures: robots are loaded once per test session."""

from __future__ import annotations

import functools
import os
from pathlib import Path

import pytest

DATA = Path(__file__).parent / "data"
MAX_WORKERS = 4  # pytest-xdist workers for `-n auto` (pyproject addopts): each holds its own fits and robots


def pytest_xdist_auto_num_workers(config) -> int:
    """Workers for ``-n auto``: one per core, at most :data:`MAX_WORKERS` (memory, and the numba threads
    that every worker's batched kernels start); ``PYTEST_XDIST_AUTO_NUM_WORKERS`` overrides it."""
    given = os.environ.get("PYTEST_XDIST_AUTO_NUM_WORKERS")
    if given:
        return int(given)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return max(1, min(MAX_WORKERS, cores))


@functools.cache
def _load(name: str):
    from elcaps.robot.model import load_robot

    return load_robot(name)


@pytest.fixture(scope="session")
def data_dir() -> Path:
    return DATA


@pytest.fixture(scope="session")
def load_cached():
    """``load_cached(name)``: a Robot loaded once per session (do not mutate it)."""
    return _load


@pytest.fixture(scope="module")
def cluster():
    """A Dask LocalCluster of two worker processes (one thread each), with elcaps' worker environment."""
    distributed = pytest.importorskip("distributed")
    from elcaps.scale.runner import WORKER_ENV

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                  env=dict(WORKER_ENV)) as c:
        yield c
