"""The checker's plan (check/plan.py), its named slots (check/layout.py) and the packed blob of the
single-call kernels (check/packed.py).

References: the shapes' own geometry (``shape_from_packed``: capsule end points and radii, independent
of the segment packing), Pinocchio's frame placements, and the plan's arrays themselves for the
packed views (every field read back from the blob must equal the plan's, bit for bit).
"""

from __future__ import annotations

import dataclasses

import numba as nb
import numpy as np
import pinocchio as pin
import pytest

from elcaps.check import packed
from elcaps.check.checker import Checker
from elcaps.check.layout import SEG_D, SEG_INV_LEN2, SEG_LEN2, SEG_P0, SEG_R_INNER, SEG_R_OUTER, STATIC_R_OUTER
from elcaps.check.plan import plan_checker
from elcaps.errors import InvalidValueError
from elcaps.fitting import fit
from elcaps.geometry.shapes import CAPSULE, SPHERE, shape_from_packed


@pytest.fixture(scope="module")
def panda_plan(load_cached):
    robot = load_cached("panda")
    body = fit(robot, shapes="capsule", max_overshoot=None, max_shapes=1)
    return robot, body, Checker(robot, body)


@pytest.fixture(scope="module")
def talos(load_cached):
    return load_cached("talos")


def test_plan_is_pure_and_read_only(panda_plan):
    robot, body, checker = panda_plan
    again = plan_checker(robot, body)
    for name in ("shapes", "shape_pairs", "collision_pairs", "rows", "first", "kin"):
        for a, b in zip(getattr(checker.plan, name), getattr(again, name), strict=True):
            assert np.array_equal(a, b), name
    assert (again.n_round, again.direct, again.pairs) == (checker.plan.n_round, checker.plan.direct,
                                                          checker.plan.pairs)
    with pytest.raises(dataclasses.FrozenInstanceError):
        checker.plan.n_round = 0  # type: ignore[misc]
    with pytest.raises(InvalidValueError):
        plan_checker(robot, body, method="nope")


def test_segments_are_the_shapes_axes(panda_plan):
    """SEG_* slots against the capsules' own end points and radius, posed by Pinocchio."""
    robot, body, checker = panda_plan
    plan = checker.plan
    data = robot.model.createData()
    q = robot.random_configurations(1, seed=3)[0]
    pin.framesForwardKinematics(robot.model, data, q)
    for s, ls in enumerate(body.shapes):
        shape = shape_from_packed(int(plan.shapes.kind[s]), plan.shapes.local[s])
        assert int(plan.shapes.kind[s]) in (SPHERE, CAPSULE)
        seg = plan.shapes.segment[s]
        p0, p1 = (shape.p0, shape.p1) if plan.shapes.kind[s] == CAPSULE else (shape.center, shape.center)
        np.testing.assert_allclose(seg[SEG_P0:SEG_P0 + 3], p0, atol=1e-12)
        np.testing.assert_allclose(seg[SEG_D:SEG_D + 3], np.asarray(p1) - p0, atol=1e-12)
        assert seg[SEG_R_OUTER] == seg[SEG_R_INNER] == shape.radius
        assert seg[SEG_LEN2] == pytest.approx(float(np.sum((np.asarray(p1) - p0) ** 2)), abs=1e-15)
        assert seg[SEG_INV_LEN2] == (1.0 / seg[SEG_LEN2] if seg[SEG_LEN2] > 1e-30 else 0.0)
        # the joint frame the segment lives in is the link frame's parent joint
        frame = robot.model.frames[robot.frame_ids[ls.link]]
        joint = int(frame.parentJoint)
        if joint > 0:
            assert plan.kinematics.joint_ids[plan.shapes.joint[s]] == joint
    sp = plan.shape_pairs
    np.testing.assert_array_equal(sp.static[STATIC_R_OUTER],
                                  plan.shapes.segment[sp.a, SEG_R_OUTER] + plan.shapes.segment[sp.b, SEG_R_OUTER])
    assert plan.n_round == len(sp.a) and plan.direct  # one capsule per link: round pairs, in pair order


def test_collision_order_is_a_permutation(talos):
    body = fit(talos, shapes="auto", max_overshoot=None, max_shapes=1)
    plan = Checker(talos, body).plan
    n = plan.n_round

    def key(p, lo, hi):
        return sorted(zip(p.a[lo:hi].tolist(), p.b[lo:hi].tolist(), p.pair[lo:hi].tolist(), strict=True))

    k = len(plan.shape_pairs.a)
    assert key(plan.shape_pairs, 0, n) == key(plan.collision_pairs, 0, n)
    assert key(plan.shape_pairs, n, k) == key(plan.collision_pairs, n, k)
    assert n < k  # the auto fit has general pairs


@nb.njit(cache=False)
def _read_back(blob):
    hdr, meta = packed._header(blob)
    return packed._compiled(blob, hdr, meta), packed._scratch(blob, hdr, meta)


def test_packed_views_equal_the_plan(panda_plan, talos):
    """Every array the single-call kernels read from the blob equals the plan's."""
    body = fit(talos, shapes="auto", max_overshoot=None, max_shapes=1)
    for checker in (panda_plan[2], Checker(talos, body)):
        plan = checker.plan
        data, scratch = _read_back(packed.pack(checker))
        for name in ("kin", "shapes", "shape_pairs", "collision_pairs", "rows", "first"):
            for mine, ref in zip(getattr(data, name), getattr(plan, name), strict=True):
                assert mine.dtype == np.asarray(ref).dtype and mine.shape == np.asarray(ref).shape, name
                assert np.array_equal(mine, ref), name
        ns = len(plan.shapes.joint)
        assert scratch.seg.shape[1] >= ns and scratch.world.shape == (ns, 16)
        np.testing.assert_array_equal(scratch.seg[6:, :ns], plan.shapes.segment[:, 6:].T)


def test_single_calls_take_any_input_the_checker_takes(panda_plan):
    """The closed single-call kernels hand every other input to the full validation."""
    robot, _, checker = panda_plan
    query = checker.query()
    Q = robot.random_configurations(5, seed=21)
    ref_d = checker.distances(Q)
    ref_c = checker.in_collision(Q)
    for k, q in enumerate(Q):
        frozen = q.copy()
        frozen.flags.writeable = False
        for variant in (q, frozen, q.tolist(), np.asfortranarray(q), np.repeat(q, 2)[::2]):  # [::2]: strided
            assert np.array_equal(checker.distances(variant), ref_d[k])
            assert np.array_equal(query.distances(variant), ref_d[k])
            assert checker.in_collision(variant) == ref_c[k]
            assert query.in_collision(variant) == ref_c[k]
        assert np.array_equal(checker.distances(q.reshape(1, -1)), ref_d[k:k + 1])
        assert np.array_equal(checker.in_collision(q.reshape(1, -1)), ref_c[k:k + 1])
        assert np.array_equal(checker.distances(q, cutoff=0.01), np.minimum(ref_d[k], 0.01))
