"""Timing helpers of the benchmarks: best-of-N wall time and the rows they report."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np


def best_time(fn: Callable[[], Any], repeat: int = 3) -> tuple[float, float]:
    """Smallest wall time of ``repeat`` runs of ``fn`` and the process CPU time of that run
    (seconds, all threads); one untimed warm-up run first."""
    fn()
    best = (np.inf, np.inf)
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        if wall < best[0]:
            best = (wall, cpu)
    return best


def row(name: str, timing: tuple[float, float], n: int, reference: float | None, **extra: Any) -> dict[str, Any]:
    """One result row: ``name``, µs per configuration (wall and process CPU), ``configs`` and
    ``ratio_to_elcaps`` = this row's µs over ``reference`` (µs, the matching elcaps row; 1 if None)."""
    wall, cpu = timing
    us = wall / n * 1e6
    return {"name": name, "us_per_config": us, "ratio_to_elcaps": (us / reference) if reference else 1.0,
            "cpu_us_per_config": cpu / n * 1e6, "configs": n, **extra}


def per_call(fn: Callable[[np.ndarray], Any], q: np.ndarray) -> Callable[[], None]:
    """A run of ``fn(q[k])`` for every configuration of ``q (N, nq)``, one call each."""
    rows = list(q)

    def run() -> None:
        for qk in rows:
            fn(qk)

    return run
