"""The exact tier against coal: hulls against coal.Convex built from the same hulls, meshes against
``pin.computeCollisions`` on the robot's collision model (seeded random configurations)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from elcaps.check.exact import ExactTier
from elcaps.errors import ElcapsError
from elcaps.robot.mesh_oracle import MeshOracle
from elcaps.robot.structure import default_pairs
from helpers import DEFAULT_GJK_SLACK, coal_hull_reference

ROBOTS = {"panda": 500, "talos": 300}  # default-suite configuration counts


@pytest.fixture(scope="module")
def tiers(load_cached):
    cache: dict = {}

    def get(name: str, mode: str) -> ExactTier:
        if (name, mode) not in cache:
            robot = load_cached(name)
            cache[name, mode] = ExactTier(robot, default_pairs(robot), mode=mode)
        return cache[name, mode]

    return get


# coal's collision verdict on two convex shapes is GJK's, stopped at its tolerance: with the default
# (relative gap 1e-6) it calls hulls colliding that are apart by up to about 1e-6 of their size (talos,
# seed 11, config 6, torso_2_link-base_link: apart by 1.79e-7 m, coal's tight distance and ours agree,
# default collide says True). The reference is coal with a tight GJK tolerance; the pairs where coal's
# default verdict differs are checked separately (certified apart by a separating plane, gap tiny).
def separating_gap(tier: ExactTier, q: np.ndarray, p: int) -> float:
    """Independent certificate (numpy on the hull vertices): along the unit direction between the
    tier's witness points of pair ``p``, the smallest B support minus the largest A support. > 0
    proves the two links' hulls apart (one plane separates every geometry pair)."""
    robot, hulls = tier.robot, tier.hulls
    _, pa, pb = tier.witnesses(q, [p])
    n = (pb[0] - pa[0]) / np.linalg.norm(pb[0] - pa[0])
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)

    def world(g: int) -> np.ndarray:
        k = hulls.index_of(g)
        m = data.oMi[int(hulls.joint[k])]
        return hulls.hull_vertices(k) @ np.asarray(m.rotation).T + np.asarray(m.translation)

    gp = tier.geometry_pairs[tier.pair_offsets[p]:tier.pair_offsets[p + 1]]
    top_a = max(float((world(int(g)) @ n).max()) for g in set(gp[:, 0].tolist()))
    low_b = min(float((world(int(g)) @ n).min()) for g in set(gp[:, 1].tolist()))
    return low_b - top_a


def _check_hulls(tier: ExactTier, n: int, seed: int) -> None:
    Q = tier.robot.random_configurations(n, seed=seed)
    flagged = np.ones((n, tier.n_pairs), dtype=bool)
    want, want_d, want_default = coal_hull_reference(tier, Q, distances=True)
    got = tier.collide(Q, flagged)
    bad = np.argwhere(got != want)
    assert len(bad) == 0, f"{len(bad)} verdicts differ from coal, first (config, pair): {bad[:5].tolist()}"
    # where coal's default tolerance disagrees, it calls "collide" hulls a plane proves apart, barely
    assert not (want & ~want_default).any()
    for i, p in np.argwhere(want_default & ~want):
        assert 0 < separating_gap(tier, Q[i], int(p)) <= DEFAULT_GJK_SLACK
    assert want.any() and not want.all()  # the sample exercises both answers
    np.testing.assert_array_equal(tier.in_collision(Q, flagged), want.any(axis=1))
    d = tier.distances(Q, flagged)
    assert np.array_equal(d < 0, want), "the signed distance's sign must match the verdict"
    apart = ~want
    assert np.abs(d[apart] - want_d[apart]).max() <= 1e-6


@pytest.mark.parametrize("name", list(ROBOTS))
def test_hulls_equal_coal_convex(tiers, name):
    _check_hulls(tiers(name, "hulls"), ROBOTS[name], seed=11)


def test_coal_default_tolerance_calls_nearly_touching_hulls_colliding(tiers):
    """The case that first showed coal's tolerance (talos, seed 11, configuration 6,
    torso_2_link-base_link): coal's default request says "collide", a tight one and the tier say
    apart by ~1.8e-7 m, and a plane from the vertices certifies the separation."""
    robot = tiers("talos", "hulls").robot
    tier = ExactTier(robot, [("torso_2_link", "base_link")], mode="hulls")  # (off in the default pairs now)
    q = robot.random_configurations(7, seed=11)[6:7]
    p = 0
    tight, _, default = coal_hull_reference(tier, q)
    assert default[0, p] and not tight[0, p]
    d = tier.distances(q, np.ones((1, tier.n_pairs), dtype=bool))[0, p]
    gap = separating_gap(tier, q[0], p)  # a lower bound of the true distance; d is GJK's upper bound
    assert 0 < gap <= d + 1e-12 and d < 1e-6 and d - gap <= 1e-9


@pytest.mark.parametrize("name", list(ROBOTS))
def test_meshes_equal_compute_collisions(tiers, name):
    tier = tiers(name, "meshes")
    n = ROBOTS[name]
    Q = tier.robot.random_configurations(n, seed=12)
    flagged = np.ones((n, tier.n_pairs), dtype=bool)
    want = MeshOracle(tier.robot, tier.pairs).collisions(Q)  # pin.computeCollisions, all pairs
    got = tier.collide(Q, flagged)
    np.testing.assert_array_equal(got, want)
    assert want.any()
    np.testing.assert_array_equal(tier.in_collision(Q, flagged), want.any(axis=1))


@pytest.mark.parametrize("mode", ["hulls", "meshes"])
@pytest.mark.parametrize("name", list(ROBOTS))
def test_partial_flags_decide_only_flagged_entries(tiers, name, mode):
    tier = tiers(name, mode)
    Q = tier.robot.random_configurations(40, seed=13)
    full = tier.collide(Q, np.ones((40, tier.n_pairs), dtype=bool))
    rng = np.random.default_rng(3)
    flagged = rng.random((40, tier.n_pairs)) < 0.3
    np.testing.assert_array_equal(tier.collide(Q, flagged), full & flagged)
    none = np.zeros_like(flagged)
    assert not tier.collide(Q, none).any()
    assert not tier.in_collision(Q, none).any()
    assert np.isnan(tier.distances(Q, none)).all()
    d = tier.distances(Q[:5], flagged[:5])
    assert np.isnan(d[~flagged[:5]]).all() and np.isfinite(d[flagged[:5]]).all()


def test_stop_at_first_reports_one_pair_of_each_colliding_configuration(tiers):
    tier = tiers("talos", "hulls")
    Q = tier.robot.random_configurations(100, seed=14)
    flagged = np.ones((100, tier.n_pairs), dtype=bool)
    full = tier.collide(Q, flagged)
    first = tier.collide(Q, flagged, stop_at_first=True)
    np.testing.assert_array_equal(first.sum(axis=1), full.any(axis=1).astype(int))
    assert not (first & ~full).any()


@pytest.mark.parametrize("mode", ["hulls", "meshes"])
def test_witnesses_match_distances(tiers, mode):
    tier = tiers("panda", mode)
    Q = tier.robot.random_configurations(5, seed=15)
    flagged = np.ones((5, tier.n_pairs), dtype=bool)
    d = tier.distances(Q, flagged)
    for i, q in enumerate(Q):
        dist, pa, pb = tier.witnesses(q, np.arange(tier.n_pairs))
        np.testing.assert_allclose(dist, d[i], atol=1e-12)
        apart = dist > 1e-9
        np.testing.assert_allclose(np.linalg.norm(pa - pb, axis=1)[apart], dist[apart], atol=1e-7)


def test_hull_witnesses_lie_on_the_links(tiers):
    """Each witness is a point of its link's hull: no vertex of the hull is beyond it by more than
    the hull's width in the direction to the other witness (checked by the support value)."""
    tier = tiers("panda", "hulls")
    robot, hulls = tier.robot, tier.hulls
    q = robot.random_configurations(1, seed=16)[0]
    dist, pa, pb = tier.witnesses(q, np.arange(tier.n_pairs))
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    for p in np.flatnonzero(dist > 1e-6):
        n = (pb[p] - pa[p]) / dist[p]
        ga = tier.geometry_pairs[tier.pair_offsets[p]:tier.pair_offsets[p + 1], 0]
        top = -np.inf
        for g in {int(x) for x in ga}:
            k = hulls.index_of(g)
            m = data.oMi[int(hulls.joint[k])]
            world = hulls.hull_vertices(k) @ np.asarray(m.rotation).T + np.asarray(m.translation)
            top = max(top, float((world @ n).max()))
        assert top <= pa[p] @ n + 1e-7  # pa is the hull's farthest point towards B


def test_bad_input_raises(tiers, load_cached):
    tier = tiers("panda", "hulls")
    q = tier.robot.random_configurations(3, seed=0)
    with pytest.raises(ElcapsError, match="flagged shape"):
        tier.collide(q, np.ones((3, 2), dtype=bool))
    with pytest.raises(ElcapsError, match="flagged dtype"):
        tier.collide(q, np.ones((3, tier.n_pairs)))
    with pytest.raises(ElcapsError, match="invalid q"):
        tier.collide(q[:, :2], np.ones((3, tier.n_pairs), dtype=bool))
    with pytest.raises(ElcapsError, match="flagged_pairs"):
        tier.witnesses(q[0], [tier.n_pairs])
    with pytest.raises(ElcapsError, match="exact mode"):
        ExactTier(load_cached("panda"), [], mode="boxes")
    with pytest.raises(ElcapsError, match="unknown link"):
        ExactTier(load_cached("panda"), [("nope", "panda_link0")])


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ROBOTS))
def test_hulls_equal_coal_convex_many(tiers, name):
    _check_hulls(tiers(name, "hulls"), 5000 if name == "panda" else 1000, seed=21)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ROBOTS))
def test_meshes_equal_compute_collisions_many(tiers, name):
    tier = tiers(name, "meshes")
    Q = tier.robot.random_configurations(10_000 if name == "panda" else 3000, seed=22)
    flagged = np.ones((len(Q), tier.n_pairs), dtype=bool)
    np.testing.assert_array_equal(tier.collide(Q, flagged), MeshOracle(tier.robot, tier.pairs).collisions(Q))


def test_meshes_margin_keeps_coal_verdict_on_nearly_touching_hulls(load_cached):
    """coal calls two gripper meshes colliding whose hulls are 9.9e-7 m apart (talos, seed 22,
    configuration 688): the "meshes" tier's hull filter must still send that pair to coal."""
    robot = load_cached("talos")
    pair = ("gripper_right_motor_double_link", "gripper_right_fingertip_1_link")
    q = robot.random_configurations(3000, seed=22)[688:689]
    hulls = ExactTier(robot, [pair], mode="hulls")
    d = hulls.distances(q, np.ones((1, 1), dtype=bool))[0, 0]
    want = MeshOracle(robot, [pair]).collisions(q)
    assert want[0, 0] and 0 < d < 1e-5
    assert ExactTier(robot, [pair], mode="meshes").collide(q, np.ones((1, 1), dtype=bool))[0, 0]
