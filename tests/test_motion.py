"""motion_free / path_free against checking ``pin.interpolate``'s configurations one by one."""

from __future__ import annotations

import functools

import numba
import numpy as np
import pinocchio as pin
import pytest

import elcaps
from elcaps.check import motion
from elcaps.errors import InvalidValueError
from elcaps.robot.files import shipped_robots_dir


@functools.cache
def _checker(name: str) -> elcaps.Checker:
    robot = elcaps.load_robot(name)
    body = elcaps.BodyModel.load(shipped_robots_dir() / "models" / f"{name}.json", robot.links)
    return elcaps.Checker(robot, body)


def _segments(name: str, m: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Segments with a mix of free and colliding ones: panda at random, talos around half_sitting
    (random base pose: the free-flyer moves too)."""
    robot = _checker(name).robot
    if name == "panda":
        Q = robot.random_configurations(2 * m, seed=seed)
        return Q[:m], Q[m:]
    home = robot.reference_configuration("half_sitting")
    R = robot.random_configurations(2 * m, seed=seed)
    Q = np.tile(home, (2 * m, 1))
    Q[:, 7:] += 0.08 * (R[:, 7:] - home[7:])  # a little way towards a random posture (the shipped model)
    Q[:, :7] = R[:, :7]  # random base position and orientation
    Q[:, 7:] = np.clip(Q[:, 7:], robot.lower[7:], robot.upper[7:])
    return Q[:m], Q[m:]


def _one_by_one(checker: elcaps.Checker, q0: np.ndarray, q1: np.ndarray, n: np.ndarray):
    """Free flags and the first colliding fraction, checking pin.interpolate's n + 1 configurations."""
    model = checker.robot.model
    free, first = [], []
    for a, b, k in zip(q0, q1, n, strict=True):
        C = np.array([pin.interpolate(model, a, b, i / k) for i in range(k + 1)])
        hit = checker.in_collision(C)
        free.append(not hit.any())
        first.append(np.argmax(hit) / k if hit.any() else np.nan)
    return np.array(free), np.array(first)


@pytest.mark.parametrize("name", ["panda", "talos"])
def test_interpolate_matches_pinocchio(name):
    checker = _checker(name)
    model = checker.robot.model
    q0, q1 = _segments(name, 50, seed=3)
    v = np.array([pin.difference(model, a, b) for a, b in zip(q0, q1, strict=True)])
    t = np.random.default_rng(4).random(50)
    got = motion.interpolate(model, q0, v, t)
    ref = np.array([pin.interpolate(model, a, b, x) for a, b, x in zip(q0, q1, t, strict=True)])
    np.testing.assert_allclose(got, ref, atol=1e-12)


@pytest.mark.parametrize("name", ["panda", "talos"])
def test_motion_free_agrees_with_one_by_one(name):
    checker = _checker(name)
    q0, q1 = _segments(name, 30, seed=5)
    _, n = motion._steps(checker, q0, q1, 0.1, None)
    ref_free, ref_first = _one_by_one(checker, q0, q1, n)
    assert 0 < ref_free.sum() < len(ref_free), "the sample must hold free and colliding segments"

    free, fraction = motion.motion_free(checker, q0, q1, resolution=0.1)
    np.testing.assert_array_equal(free, ref_free)
    assert np.isnan(fraction[free]).all()
    # default: the fraction is that of a colliding interpolated configuration, at or after the first
    model = checker.robot.model
    for i in np.flatnonzero(~free):
        k = fraction[i] * n[i]
        assert abs(k - round(k)) < 1e-9
        assert checker.in_collision(pin.interpolate(model, q0[i], q1[i], fraction[i]))
        assert fraction[i] >= ref_first[i]

    free_e, fraction_e = motion.motion_free(checker, q0, q1, resolution=0.1, earliest=True)
    np.testing.assert_array_equal(free_e, ref_free)
    np.testing.assert_allclose(fraction_e, ref_first, equal_nan=True)


def test_single_segment_and_path_free():
    checker = _checker("panda")
    q0, q1 = _segments("panda", 12, seed=7)
    free, _ = motion.motion_free(checker, q0, q1, resolution=0.1)
    for i in range(3):
        f, frac = motion.motion_free(checker, q0[i], q1[i], resolution=0.1)
        assert isinstance(f, bool) and f == free[i]
        assert np.isnan(frac) == f
    path = np.empty((13, checker.robot.nq))
    path[:12], path[12] = q0, q1[-1]
    seg_free, _ = motion.motion_free(checker, path[:-1], path[1:], resolution=0.1)
    assert motion.path_free(checker, path, resolution=0.1) == bool(seg_free.all())
    ok = np.flatnonzero(seg_free)
    assert len(ok) >= 1
    i = ok[0]
    assert motion.path_free(checker, path[i:i + 2], resolution=0.1)
    assert motion.path_free(checker, path[i]) is not checker.in_collision(path[i])


def test_identical_across_thread_counts():
    checker = _checker("talos")
    q0, q1 = _segments("talos", 120, seed=11)  # levels of hundreds of configurations: parallel batches
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = motion.motion_free(checker, q0, q1, resolution=0.05, earliest=True)
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        many = motion.motion_free(checker, q0, q1, resolution=0.05, earliest=True)
    finally:
        numba.set_num_threads(before)
    np.testing.assert_array_equal(one[0], many[0])
    np.testing.assert_array_equal(one[1], many[1])


@pytest.mark.parametrize("name", ["panda", "talos"])
def test_max_step_bounds_mesh_point_motion(name):
    """Monte Carlo: mesh vertices (inside the shapes) move at most the bound times the fraction step."""
    checker = _checker(name)
    robot = checker.robot
    model, data = robot.model, robot.model.createData()
    q0, q1 = _segments(name, 4, seed=13)
    v = np.array([pin.difference(model, a, b) for a, b in zip(q0, q1, strict=True)])
    bound = motion.point_speed_bound(checker, v)
    links = sorted({ls.link for ls in checker.body.shapes})
    verts = {link: robot.vertices(link)[::7] for link in links}
    ts = np.linspace(0.0, 1.0, 41)
    worst = 0.0
    for i in range(len(q0)):
        prev = None
        for t in ts:
            pin.framesForwardKinematics(model, data, pin.interpolate(model, q0[i], q1[i], t))
            pts = np.concatenate([verts[k] @ data.oMf[robot.frame_ids[k]].rotation.T
                                  + data.oMf[robot.frame_ids[k]].translation for k in links])
            if prev is not None:
                moved = np.linalg.norm(pts - prev, axis=1).max()
                worst = max(worst, moved / (bound[i] * (ts[1] - ts[0])))
            prev = pts
    assert 0.05 < worst <= 1.0 + 1e-9  # a bound, and not a vacuous one

    n = motion._steps(checker, q0, q1, 0.1, 0.01)[1]
    np.testing.assert_array_equal(n, np.ceil(bound / 0.01).astype(int))


def test_exact_meshes_agrees_with_coal_one_by_one():
    """exact='meshes': the verdicts of pin.computeCollisions on the meshes, same active pairs."""
    checker = _checker("panda")
    robot = checker.robot
    q0, q1 = _segments("panda", 10, seed=17)
    free, fraction = motion.motion_free(checker, q0, q1, resolution=0.2, exact="meshes", earliest=True)
    tier = motion._exact_tier(checker, "meshes")
    gm = robot.collision_model.copy()
    gm.removeAllCollisionPairs()
    for a, b in tier.geometry_pairs:
        gm.addCollisionPair(pin.CollisionPair(int(a), int(b)))
    gd = gm.createData()
    model, data = robot.model, robot.model.createData()
    _, n = motion._steps(checker, q0, q1, 0.2, None)
    for i in range(len(q0)):
        hits = [pin.computeCollisions(model, data, gm, gd, pin.interpolate(model, q0[i], q1[i], k / n[i]), True)
                for k in range(n[i] + 1)]
        assert free[i] == (not any(hits))
        if any(hits):
            assert fraction[i] == pytest.approx(int(np.argmax(hits)) / n[i])
    shapes_free, _ = motion.motion_free(checker, q0, q1, resolution=0.2)
    assert np.all(free >= shapes_free)  # the shapes enclose the meshes


def test_bad_input():
    checker = _checker("panda")
    q = checker.robot.neutral()
    for kwargs in ({"resolution": 0.0}, {"resolution": -1.0}, {"resolution": float("nan")},
                   {"max_step": 0.0}, {"exact": "coal"}):
        with pytest.raises(InvalidValueError):
            motion.motion_free(checker, q, q, **kwargs)
    with pytest.raises(InvalidValueError):
        motion.motion_free(checker, np.tile(q, (2, 1)), np.tile(q, (3, 1)))
    with pytest.raises(InvalidValueError):
        motion.motion_free(checker, q, q[:-1])
