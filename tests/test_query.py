"""Checker.query() and the checker's single-call path (packed kernels, in-kernel validation).

References: coal on the same capsules (independent), and the checker's parallel batch kernels
(the tuple form, a different entry and data layout) for bit-identity.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest

from elcaps.check.checker import SERIAL_MAX, Checker
from elcaps.errors import InvalidValueError
from elcaps.fitting import fit
from elcaps.tools.bench import coal_pair_distances


@pytest.fixture(scope="module")
def panda(load_cached):
    robot = load_cached("panda")
    return robot, Checker(robot, fit(robot, shapes="capsule", max_overshoot=None, max_shapes=1))


@pytest.fixture(scope="module")
def talos(load_cached):
    robot = load_cached("talos")
    return robot, Checker(robot, fit(robot, shapes="capsule", max_overshoot=None, max_shapes=1))


@pytest.mark.parametrize("which", ["panda", "talos"])
def test_single_calls_bit_identical_to_parallel_batch(which, request):
    robot, checker = request.getfixturevalue(which)
    q = robot.random_configurations(4 * SERIAL_MAX, seed=11)  # > SERIAL_MAX: the parallel tuple kernels
    batch_d = checker.distances(q)
    batch_c = checker.in_collision(q)
    query = checker.query()
    for k in range(len(q)):
        assert np.array_equal(query.distances(q[k]), batch_d[k])
        assert query.in_collision(q[k]) == bool(batch_c[k])
        assert np.array_equal(checker.distances(q[k]), batch_d[k])
        assert checker.in_collision(q[k]) == bool(batch_c[k])
        assert query.min_distance(q[k]) == batch_d[k].min()
    assert np.array_equal(checker.distances(q[:SERIAL_MAX]), batch_d[:SERIAL_MAX])  # small batch: packed
    assert np.array_equal(checker.in_collision(q[:SERIAL_MAX]), batch_c[:SERIAL_MAX])
    if which == "panda":  # (random talos configurations nearly all collide: torso-base)
        assert 0.05 < batch_c.mean() < 0.95  # both outcomes are exercised


def test_bit_identical_across_thread_counts(panda):
    robot, checker = panda
    q = robot.random_configurations(600, seed=12)
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = checker.distances(q), checker.in_collision(q)
    finally:
        numba.set_num_threads(threads)
    query = checker.query()
    assert np.array_equal(one[0], checker.distances(q))
    assert np.array_equal(one[1], checker.in_collision(q))
    assert np.array_equal(one[0], np.array([query.distances(x).copy() for x in q]))


def test_query_against_coal(panda):
    robot, checker = panda
    query = checker.query()
    for q in robot.random_configurations(5, seed=13):
        ref = coal_pair_distances(robot, checker.body, q)
        ref_d = np.array([ref[tuple(p)] for p in checker.pairs])
        got = query.distances(q)
        apart = ref_d > 1e-3  # coal's convention differs on overlapping pairs
        assert np.allclose(got[apart], ref_d[apart], atol=1e-6)
        if (ref_d > 1e-6).all():
            assert not query.in_collision(q)
        if (got < -1e-6).any():
            assert query.in_collision(q)


def test_query_validates_like_the_checker(panda, talos):
    robot, checker = panda
    query = checker.query()
    q = robot.random_configurations(1, seed=14)[0]
    assert np.array_equal(query.distances(q.tolist()), checker.distances(q))  # a list: full validation
    assert np.array_equal(query.distances(q[::1].astype(np.float32).astype(np.float64)),
                          checker.distances(q.astype(np.float32).astype(np.float64)))
    wide = np.concatenate([q, q])
    assert np.array_equal(query.distances(wide[::2]), checker.distances(wide[::2]))  # non-contiguous
    for bad in (q[:-1], np.append(q, 0.0), np.where(np.arange(len(q)) == 2, np.nan, q),
                np.where(np.arange(len(q)) == 0, np.inf, q), "q", q.reshape(1, -1)):
        with pytest.raises(InvalidValueError):
            query.distances(bad)
        with pytest.raises(InvalidValueError):
            query.in_collision(bad)
    with pytest.raises(InvalidValueError):
        checker.distances(q[:-1])
    with pytest.raises(InvalidValueError):
        checker.in_collision(np.where(np.arange(len(q)) == 1, np.nan, q))
    # talos has a free flyer: a slightly off quaternion is normalised exactly as the checker does
    robot, checker = talos
    query = checker.query()
    q = robot.random_configurations(1, seed=15)[0]
    off = q.copy()
    off[3:7] *= 1.0 + 1e-5
    assert np.array_equal(query.distances(off), checker.distances(off.tolist()))
    assert query.in_collision(off) == checker.in_collision(off.tolist())
    far = q.copy()
    far[3:7] *= 2.0
    with pytest.raises(InvalidValueError):
        query.distances(far)
    with pytest.raises(InvalidValueError):
        checker.in_collision(far)


def test_large_model_single_calls_run_the_batch_kernel_and_agree(load_cached):
    """A model of >= LARGE_PAIRS shape pairs (Talos's shipped refined model) answers single calls with
    the batch kernel on a fresh scratch: the same bits as the parallel batch, and bad input still goes
    to the full validation."""
    from elcaps.body import BodyModel
    from elcaps.check import single
    from elcaps.robot.files import shipped_model_path

    robot = load_cached("talos")
    checker = Checker(robot, BodyModel.load(shipped_model_path("talos"), robot=robot))
    assert single.is_large(checker._packed())
    q = robot.random_configurations(2 * SERIAL_MAX + 3, seed=12)
    batch_d, batch_c = checker.distances(q), checker.in_collision(q)
    query = checker.query()
    for k in range(0, len(q), 7):
        assert np.array_equal(checker.distances(q[k]), batch_d[k])
        assert np.array_equal(query.distances(q[k]), batch_d[k])
        assert checker.in_collision(q[k]) == bool(batch_c[k]) == query.in_collision(q[k])
    assert checker.in_collision(list(q[0])) == bool(batch_c[0])  # a list: the full validation
    with pytest.raises(InvalidValueError):
        checker.in_collision(q[0][:-1])
