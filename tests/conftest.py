"""Shared fixtures: robots are loaded once per test session."""

from __future__ import annotations

import functools
from pathlib import Path

import pytest

DATA = Path(__file__).parent / "data"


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
