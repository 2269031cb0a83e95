"""Shapes that stop rejecting free configurations (issue 15, part 2).

- separators from :func:`elcaps.fitting.swept.swept_separators` hold at random joint values
  (Monte Carlo through Pinocchio, not the fitter's grid) and contain their links' hulls;
- no shipped model has a pair whose shapes overlap in every configuration while coal finds its
  meshes never colliding;
- a shipped model is never worse than a fresh auto fit, on pair false positives and on free
  rejection (coal on the meshes decides the truth).
"""

from __future__ import annotations

import numpy as np
import pytest

from elcaps.body import BodyModel
from elcaps.errors import InvalidValueError
from elcaps.fitting import fit
from elcaps.fitting.prepare import hull_vertices
from elcaps.fitting.swept import swept_separators
from elcaps.robot.files import example_robot_data_robots, shipped_model_path
from elcaps.robot.mesh_oracle import MeshOracle
from elcaps.robot.model import load_robot
from elcaps.validation.overlap_pairs import always_overlapping_pairs
from elcaps.validation.validate import checker_distances
from helpers import quiet_robot

SAMPLES = 300
SEED = 7


_robot = quiet_robot


@pytest.fixture(scope="module")
def ur5():
    return _robot("ur5")


def _world(rows: np.ndarray, pose) -> np.ndarray:
    """Half-spaces (P, 4) of a link frame -> world frame."""
    n = rows[:, :3] @ pose.rotation.T
    return np.column_stack([n, rows[:, 3] + n @ pose.translation])


def _assert_separators_hold(robot, seps, n: int = 500) -> None:
    """Every half-space contains its link's hull, and at random joint values (off the grid) one
    half-space of one link excludes the other link's whole hull."""
    Q = robot.random_configurations(n, seed=SEED)
    for (a, b), (_, rows) in seps.items():
        va, vb = (hull_vertices(robot.vertices(link)) for link in (a, b))
        for link, v in ((a, va), (b, vb)):  # every half-space contains its link's hull
            assert np.all(v @ rows[link][:, :3].T <= rows[link][:, 3] + 1e-12)
        for q in Q:
            poses = robot.link_placements(q)
            wa, wb = _world(rows[a], poses[a]), _world(rows[b], poses[b])
            pa = va @ poses[a].rotation.T + poses[a].translation
            pb = vb @ poses[b].rotation.T + poses[b].translation
            # the two half-space sets are disjoint: some half-space of one side excludes the
            # other side's whole hull (a separating plane), at joint values off the grid
            sep_a = np.any((pb @ wa[:, :3].T > wa[:, 3]).all(axis=0))
            sep_b = np.any((pa @ wb[:, :3].T > wb[:, 3]).all(axis=0))
            assert sep_a or sep_b, f"{a}–{b} not separated at {q}"


def test_separators_hold_at_random_joint_values(ur5):
    seps = swept_separators(ur5, [("wrist_2_link", "ee_link"), ("wrist_1_link", "ee_link"),
                                  ("forearm_link", "wrist_2_link")])
    # the flange is across one revolute joint from wrist 2, two from wrist 1; forearm and wrist 2
    # collide on the meshes (the SRDF's known-colliding pair), so they get none
    assert ("wrist_2_link", "ee_link") in seps and ("wrist_1_link", "ee_link") in seps
    assert ("forearm_link", "wrist_2_link") not in seps
    _assert_separators_hold(ur5, seps)


def test_finer_grid_finds_a_separator_the_coarse_pad_hides():
    """so101's moving jaw, two joints (wrist roll, gripper) from the wrist: the 16 x 16 grid's
    swept hulls are 4.7 mm apart, under twice its slack and sampling pad (about 7 mm), so only the
    finer grid gives a separator; before it, every capsule fit overlapped there in every configuration."""
    import elcaps.fitting.swept as swept

    robot = load_robot(example_robot_data_robots() / "so_arm_description/urdf/so101.urdf")
    pair = ("wrist_link", "moving_jaw_so101_v1_link")
    joints = swept.path_joints(robot, *pair)
    Q, step = swept._joint_grid(robot, joints)
    verts = {link: hull_vertices(robot.vertices(link)) for link in pair}
    coarse = swept._sweeps(robot, *pair, joints, Q, step, verts, (True, True), swept.SLACK, swept.SWEEP_REACH)
    assert all(sw is None or sw.rows is None for _, sw in coarse)
    assert any(sw is not None and sw.gap > 2 * swept.SLACK for _, sw in coarse)
    seps = swept_separators(robot, [pair])
    assert pair in seps and len(seps[pair][0]) > len(Q)  # the finer grid
    _assert_separators_hold(robot, seps, n=300)


def _verdicts(robot, body: BodyModel, Q: np.ndarray, mesh: np.ndarray) -> tuple[int, int]:
    """(pair false positives, free configurations rejected) of ``body`` against ``mesh`` (N, P)."""
    hit = checker_distances(robot, body, Q, cutoff=1e-3) <= 0.0
    assert not np.any(mesh & ~hit), "a mesh collision missed by the shapes"
    free = ~mesh.any(axis=1)
    return int((hit & ~mesh).sum()), int(hit[free].any(axis=1).sum())


def _compare_with_fresh_fit(name: str) -> None:
    robot = _robot(name)
    shipped = BodyModel.load(shipped_model_path(name))
    fresh = fit(robot)
    pairs = [tuple(p) for p in fresh.pairs]
    same_pairs = sorted(map(tuple, shipped.pairs)) == sorted(pairs)
    shipped = shipped.with_pairs(pairs)
    Q = robot.random_configurations(SAMPLES, seed=SEED)
    mesh = MeshOracle(robot, pairs).collisions(Q)
    fp_s, rej_s = _verdicts(robot, shipped, Q, mesh)
    fp_f, rej_f = _verdicts(robot, fresh, Q, mesh)
    assert fp_s <= fp_f, f"{name}: shipped model {fp_s} pair false positives, fresh auto fit {fp_f}"
    assert rej_s <= rej_f, f"{name}: shipped model rejects {rej_s} free configurations, fresh auto fit {rej_f}"
    assert always_overlapping_pairs(robot, shipped, Q, mesh) == []
    assert same_pairs, f"{name}: the shipped model's active pairs are not default_pairs'"


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_shipped_model_not_worse_than_fresh_fit(name):
    _compare_with_fresh_fit(name)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["talos", pytest.param("g1", marks=pytest.mark.heavy)])  # g1: 29 s here
def test_shipped_humanoid_not_worse_than_fresh_fit(name):
    _compare_with_fresh_fit(name)


def test_always_overlapping_pairs_names_a_grown_pair(ur5):
    body = BodyModel.load(shipped_model_path("ur5"))
    # the flange's shapes grown by 30 cm swallow wrist 2 in every configuration
    grown = BodyModel(robot=body.robot, urdf=body.urdf, pairs=body.pairs, fit=body.fit,
                      shapes=[type(e)(e.link, e.shape.inflated(0.3) if e.link == "ee_link" else e.shape)
                              for e in body.shapes])
    Q = ur5.random_configurations(100, seed=SEED)
    mesh = MeshOracle(ur5, [tuple(p) for p in grown.pairs]).collisions(Q)
    names = [tuple(r["pair"]) for r in always_overlapping_pairs(ur5, grown, Q, mesh)]
    assert ("wrist_2_link", "ee_link") in names
    assert not any(mesh[:, [tuple(p) for p in grown.pairs].index(n)].any() for n in names)
    with pytest.raises(InvalidValueError, match="mesh_hits"):
        always_overlapping_pairs(ur5, grown, Q, mesh[:, :-1])


@pytest.mark.slow
def test_so101_capsule_fit_keeps_the_jaw_off_the_wrist():
    """A robot nobody tuned for (so101, no SRDF): before the finer sweep grid its capsule fit overlapped
    wrist and moving jaw in every configuration and rejected every configuration free on the meshes."""
    robot = load_robot(example_robot_data_robots() / "so_arm_description/urdf/so101.urdf")
    body = fit(robot, shapes="capsule")
    pairs = [tuple(p) for p in body.pairs]
    Q = robot.random_configurations(SAMPLES, seed=SEED)
    mesh = MeshOracle(robot, pairs).collisions(Q)
    assert always_overlapping_pairs(robot, body, Q, mesh) == []
    hit = checker_distances(robot, body, Q, cutoff=1e-3) <= 0.0
    assert not np.any(mesh & ~hit), "a mesh collision missed by the shapes"
    jaw = pairs.index(("wrist_link", "moving_jaw_so101_v1_link"))
    free = ~mesh.any(axis=1)
    assert hit[free, jaw].mean() < 0.02  # 0 of 867 at seed 0 (elcaps validate --samples 1000)
    assert hit[free].any(axis=1).mean() < 0.2  # 7.6 % at seed 0


def test_validate_says_how_often_an_always_overlapping_pairs_hulls_intersect():
    """``validate``'s always-overlapping rows carry the share of the hull-distance configurations in which
    the pair's convex hulls intersect (coal's hull distances, counted here independently), merged over
    shards. romeo_small's elbow and wrist-yaw links: hulls that intersect at every joint value, which no
    shapes containing the hulls can keep apart."""
    from elcaps.validation.validate import validate_models

    robot = load_robot(example_robot_data_robots() / "romeo_description/urdf/romeo_small.urdf")
    spheres = fit(robot, shapes="sphere", max_shapes=1, max_overshoot=None)
    Q = robot.random_configurations(40, seed=SEED)
    result = validate_models(robot, {"spheres": spheres}, distance_samples=20, configurations=Q, shard_size=15,
                             switched_off=False)
    rows = {tuple(r["pair"]): r["hulls_intersect"] for r in result.fits["spheres"].always_overlapping}
    assert rows[("LElbowYawLink", "LWristYawLink")] == 1.0
    assert 0.0 < max(v for v in rows.values() if v < 1.0)  # some intersect in part of the configurations only
    pairs = [tuple(p) for p in spheres.pairs]
    hull = MeshOracle(robot, pairs).hull_distances(Q[:20]) < 0.0
    for pair, share in rows.items():
        assert share == pytest.approx(hull[:, pairs.index(pair)].mean())
