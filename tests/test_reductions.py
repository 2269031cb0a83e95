"""Streamed reductions (check/reductions.py) against the full (N, P) distance matrix, and across
thread counts."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from elcaps.check import reductions
from elcaps.check.checker import Checker
from elcaps.fitting import fit


@pytest.fixture(scope="module", params=["panda", "talos"])
def setup(request, load_cached):
    robot = load_cached(request.param)
    shapes = "capsule" if request.param == "talos" else "auto"  # panda: elliptical capsules too
    return robot, Checker(robot, fit(robot, shapes=shapes, max_overshoot=None, max_shapes=1))


def test_reductions_match_the_distance_matrix(setup):
    robot, checker = setup
    q = robot.random_configurations(700, seed=21)
    d = checker.distances(q)
    value, index, count = reductions.reduce(checker, np.ascontiguousarray(q))
    assert np.array_equal(value, d.min(axis=1))
    assert np.array_equal(index, d.argmin(axis=1))
    assert np.array_equal(count, (d < 0).sum(axis=1))
    assert np.array_equal(checker.min_distance(q), d.min(axis=1))
    assert checker.min_distance(q[3]) == d[3].min()
    dist, pair = reductions.closest_pair(checker, q[5])
    assert dist == d[5].min() and pair == d[5].argmin()
    assert reductions.colliding_counts(checker, q[6]) == (d[6] < 0).sum()
    assert np.array_equal(reductions.colliding_counts(checker, q), (d < 0).sum(axis=1))
    assert np.array_equal(checker.in_collision(q), count > 0)


def test_reductions_bit_identical_across_thread_counts(setup):
    robot, checker = setup
    q = np.ascontiguousarray(robot.random_configurations(500, seed=22))
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = reductions.reduce(checker, q)
    finally:
        numba.set_num_threads(threads)
    for a, b in zip(one, reductions.reduce(checker, q), strict=True):
        assert np.array_equal(a, b)


def test_empty_batch(setup):
    robot, checker = setup
    value, index, count = reductions.reduce(checker, np.zeros((0, robot.nq)))
    assert value.shape == index.shape == count.shape == (0,)
