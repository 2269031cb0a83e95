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
