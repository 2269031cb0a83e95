"""Collision pairs: adjacency, SRDF in and out, the generated matrix (counted by hand on fixtures)."""

from __future__ import annotations

import json
import math

import numpy as np
import pinocchio as pin
import pytest

from elcaps.collision_matrix import REASONS, compare_with_srdf, generate_pairs, mesh_collisions
from elcaps.errors import (
    InvalidValueError,
    MalformedSRDFError,
    RobotFileNotFoundError,
    UnknownLinkError,
)
from elcaps.robot.model import load_robot
from elcaps.robot.srdf import SRDFNameWarning, read_disabled_pairs, write_srdf
from elcaps.robot.structure import (
    adjacent_pairs,
    all_pairs,
    default_configuration,
    default_pairs,
    direct_adjacent_pairs,
    ordered_pair,
    rigid_pairs,
)

# Hand counts, from the geometry written in each fixture's header comment, under elcaps' rules (a
# pair is off only if it never collides or collides in every sample; MoveIt's counts in MOVEIT below).
EXPECTED = {
    "chain": {
        "pairs": 6,
        "reasons": {"Adjacent": 3},
        "adjacent": {("base", "link1"), ("link1", "link2"), ("link2", "link3")},
        "never": 3,
        "sometimes": set(),
    },
    "tree": {
        "pairs": 28,
        "reasons": {"Adjacent": 7, "Default": 1, "Rigid": 1},
        "adjacent": {("torso", "head"), ("torso", "slider"), ("torso", "left_arm"), ("torso", "right_arm"),
                     ("left_arm", "left_hand"), ("left_arm", "left_pad"), ("right_arm", "right_pad")},
        "never": 17,
        # head-slider is free in 1 % of the slider's range: not "Always" (MoveIt's 95 % would say so)
        "sometimes": {("torso", "left_hand"), ("head", "slider")},
        "named": {("torso", "right_pad"): "Default", ("left_hand", "left_pad"): "Rigid"},
    },
    "gap": {
        "pairs": 6,
        "reasons": {"Adjacent": 4},
        "adjacent": {("base", "upper"), ("base", "side"), ("upper", "side"), ("upper", "tool")},
        "never": 2,
        "sometimes": set(),
    },
}
TREE_RATE = (0.3 - math.asin(0.05 / 0.45)) / 0.6  # P(left shoulder angle < -asin(0.05/0.45)), angle ~ U(-0.3, 0.3)


@pytest.fixture(scope="module")
def fixture_robot(data_dir):
    cache = {}

    def get(name: str):
        if name not in cache:
            cache[name] = load_robot(data_dir / f"pairs_{name}.urdf")
        return cache[name]

    return get


def pinocchio_link_pairs(robot, srdf_path=None) -> set[tuple[str, str]]:
    """Link pairs left by Pinocchio's addAllCollisionPairs (+ removeCollisionPairs with ``srdf_path``)."""
    gm = robot.collision_model.copy()
    gm.addAllCollisionPairs()
    if srdf_path is not None:
        pin.removeCollisionPairs(robot.model, gm, str(srdf_path))
    name = [robot.model.frames[g.parentFrame].name for g in gm.geometryObjects]
    return {ordered_pair(robot, name[cp.first], name[cp.second]) for cp in gm.collisionPairs}


# -- adjacency and the cheap default ------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_adjacent_pairs_by_hand(fixture_robot, name):
    robot = fixture_robot(name)
    assert len(all_pairs(robot)) == EXPECTED[name]["pairs"]
    assert set(adjacent_pairs(robot)) == EXPECTED[name]["adjacent"]


def test_adjacent_includes_parent_with_geometry(fixture_robot):
    for name in EXPECTED:
        robot = fixture_robot(name)
        adj = set(adjacent_pairs(robot))
        for link in robot.links:
            parent = robot.parent_with_geometry(link)
            if parent is not None:
                assert ordered_pair(robot, link, parent) in adj


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_default_pairs_without_srdf(fixture_robot, name):
    robot = fixture_robot(name)
    off = EXPECTED[name]["adjacent"] | set(rigid_pairs(robot))
    expected = [p for p in all_pairs(robot) if p not in off]
    assert default_pairs(robot) == expected
    assert ("left_hand", "left_pad") not in default_pairs(fixture_robot("tree"))  # rigid, not adjacent


def test_pairs_are_ordered_by_links(fixture_robot):
    robot = fixture_robot("tree")
    idx = {link: i for i, link in enumerate(robot.links)}
    for pairs in (all_pairs(robot), adjacent_pairs(robot), default_pairs(robot)):
        keys = [(idx[a], idx[b]) for a, b in pairs]
        assert all(i < j for i, j in keys) and keys == sorted(keys)


@pytest.mark.parametrize("name, expected", [("talos", 887), ("panda", None), ("ur5", None)])
def test_default_pairs_match_pinocchio_with_srdf(load_cached, name, expected):
    # accept_srdf: the SRDF followed exactly (the default keeps known-colliding pairs on, test_pairs_safety)
    robot = load_cached(name)
    ours = default_pairs(robot, accept_srdf=True)
    theirs = pinocchio_link_pairs(robot, robot.srdf_path)
    assert set(ours) == theirs and len(ours) == len(set(ours))
    if expected is not None:
        assert len(ours) == expected


def test_default_pairs_with_fixture_srdf(data_dir, fixture_robot, tmp_path):
    robot = fixture_robot("tree")
    disabled = {("torso", "head"): "Adjacent", ("left_arm", "slider"): "Never", ("imu", "torso"): "Never"}
    srdf = write_srdf(tmp_path / "tree.srdf", "pairs_tree", disabled)
    with pytest.warns(SRDFNameWarning, match="imu"):  # a link the URDF does not have: said once, at load
        with_srdf = load_robot(data_dir / "pairs_tree.urdf", srdf=srdf)
    # an SRDF written by elcaps lists every pair its matrix switched off: only those and the direct
    # parent-child pairs are off (through-gap adjacent and rigid pairs it does not list stay on)
    off = {("torso", "head"), ("slider", "left_arm")} | set(direct_adjacent_pairs(robot))
    assert default_pairs(with_srdf) == [p for p in all_pairs(robot) if p not in off]
    direct = set(direct_adjacent_pairs(robot))
    # Pinocchio's addAllCollisionPairs skips same-joint (rigid) pairs; elcaps checks those the SRDF keeps on
    assert set(default_pairs(with_srdf)) - (pinocchio_link_pairs(with_srdf, srdf) - direct) <= set(rigid_pairs(robot))
    # the same pairs written by hand (no elcaps mark): MoveIt's structural rules apply on top
    hand = tmp_path / "hand.srdf"
    hand.write_text(srdf.read_text().replace("written by elcaps", "written by hand"))
    with pytest.warns(SRDFNameWarning):
        by_hand = load_robot(data_dir / "pairs_tree.urdf", srdf=hand)
    off |= set(rigid_pairs(robot)) | set(adjacent_pairs(robot))
    assert default_pairs(by_hand) == [p for p in all_pairs(robot) if p not in off]


def test_default_pairs_of_paper_humanoid_contain_table_one(load_cached):
    """The paper humanoid gets the structural default pairs (all but adjacent and rigid), a superset of
    the paper's Table I likely pairs: Table I leaves out pairs whose meshes collide (lower arm against
    lower leg), so it is what the paper's case study checks, not what a fit gets."""
    from elcaps.paper import humanoid as paper_humanoid

    robot = load_cached("paper-humanoid")
    table = {frozenset(p) for p in paper_humanoid.table_one_pairs(likely_only=True)}
    default = {frozenset(p) for p in default_pairs(robot)}
    assert table < default
    assert default == {frozenset(p) for p in all_pairs(robot)} - {frozenset(p) for p in adjacent_pairs(robot)} \
        - {frozenset(p) for p in rigid_pairs(robot)}
    assert frozenset(("left_lower_arm", "left_lower_leg")) in default - table


# -- the generated matrix -----------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_generated_matrix_by_hand(fixture_robot, name):
    robot = fixture_robot(name)
    exp = EXPECTED[name]
    # torso-right_pad collides in ~99.99 % of configurations (2 of 20,000 apart): 2000 samples may miss
    # it twice and still pass the 99.9 % rule (P(> 2 apart) ~ 0.1 %); 400 samples allow none (P ~ 4 %)
    m = generate_pairs(robot, samples=2000, seed=1, oracle="meshes", progress=False)
    assert m.reasons == {r: exp["reasons"].get(r, 0) for r in REASONS}
    assert {p for p, r in m.disabled.items() if r == "Adjacent"} == exp["adjacent"]
    for pair, reason in exp.get("named", {}).items():
        assert m.disabled[pair] == reason
    assert len(m.never) == exp["never"]
    assert set(m.active) == set(m.never) | exp["sometimes"]
    assert m.n_pairs == exp["pairs"] and not set(m.active) & set(m.disabled)
    dropped = generate_pairs(robot, samples=2000, seed=1, oracle="meshes", drop_never=True, progress=False)
    assert set(dropped.active) == exp["sometimes"]
    assert dropped.reasons["Never"] == exp["never"]
    assert {p for p, r in dropped.disabled.items() if r == "Never"} == set(m.never)


def test_moveit_default_gives_moveit_counts(fixture_robot):
    """MoveIt's rules on the tree (the fixture header's counts): Default, adjacency and 95 % Always by themselves."""
    m = generate_pairs(fixture_robot("tree"), samples=400, seed=1, progress=False, moveit_default=True)
    assert m.reasons == {**{r: 0 for r in REASONS}, "Adjacent": 7, "Default": 1, "Rigid": 1, "Always": 1}
    assert m.disabled[("head", "slider")] == "Always" and m.always_fraction == 0.95 and m.moveit_default


def test_sometimes_rate_matches_geometry(fixture_robot):
    """Monte Carlo rate of the tree's torso-left_hand pair against its closed form (4 sigma)."""
    n = 4000
    m = generate_pairs(fixture_robot("tree"), samples=n, seed=7, oracle="meshes", progress=False)
    sigma = math.sqrt(TREE_RATE * (1 - TREE_RATE) / n)
    assert abs(m.collision_rate[("torso", "left_hand")] - TREE_RATE) < 4 * sigma
    slider = (0.3 - 0.003) / 0.3  # slider coordinate ~ U(0, 0.3), colliding above 0.003
    assert abs(m.collision_rate[("head", "slider")] - slider) < 4 * math.sqrt(slider * (1 - slider) / n)


def test_same_seed_same_matrix(fixture_robot):
    robot = fixture_robot("tree")
    a = generate_pairs(robot, samples=300, seed=3, oracle="meshes", progress=False)
    b = generate_pairs(robot, samples=300, seed=3, oracle="meshes", progress=False)
    c = generate_pairs(robot, samples=300, seed=4, oracle="meshes", progress=False)
    assert a == b
    assert a.to_dict() == b.to_dict()
    assert a.collision_rate[("torso", "left_hand")] != c.collision_rate[("torso", "left_hand")]


def test_always_fraction_threshold(fixture_robot):
    robot = fixture_robot("tree")
    rate = generate_pairs(robot, samples=300, seed=0, oracle="meshes", progress=False).collision_rate
    r = rate[("torso", "left_hand")]
    low = generate_pairs(robot, samples=300, seed=0, oracle="meshes", always_fraction=r, progress=False)
    high = generate_pairs(robot, samples=300, seed=0, oracle="meshes", always_fraction=r + 1e-3, progress=False)
    assert low.disabled[("torso", "left_hand")] == "Always"
    assert ("torso", "left_hand") in high.active


def test_default_configuration_is_within_limits(load_cached):
    robot = load_cached("panda")
    q0, neutral = default_configuration(robot), robot.neutral()
    assert np.all(q0 >= robot.lower) and np.all(q0 <= robot.upper)
    moved = np.flatnonzero(q0 != neutral)
    assert list(moved) == [3]  # panda_joint4's limits exclude 0
    assert q0[3] == pytest.approx(0.5 * (robot.lower[3] + robot.upper[3]))


def test_default_q_decides_default(fixture_robot):
    robot = fixture_robot("tree")
    q = default_configuration(robot)
    q[robot.model.joints[robot.model.getJointId("slide")].idx_q] = 0.2  # slider ball inside the head
    m = generate_pairs(robot, samples=100, oracle="meshes", progress=False, default_q=q, moveit_default=True)
    assert m.disabled[("head", "slider")] == "Default" and m.reasons["Default"] == 2 and m.reasons["Always"] == 0
    safe = generate_pairs(robot, samples=100, oracle="meshes", progress=False, default_q=q)
    assert ("head", "slider") in safe.active and "at the default pose" in safe.kept[("head", "slider")]


def test_default_q_reference_configuration(load_cached):
    robot = load_cached("talos")
    neutral = generate_pairs(robot, samples=0, oracle="meshes", progress=False, moveit_default=True)
    sitting = generate_pairs(robot, samples=0, oracle="meshes", progress=False, default_q="half_sitting",
                             moveit_default=True)
    cands = [p for p in all_pairs(robot) if p not in set(adjacent_pairs(robot))]
    hit = mesh_collisions(robot, cands, robot.reference_configuration("half_sitting"))[0]
    expected = {p for p, h in zip(cands, hit, strict=True) if h}
    assert {p for p, r in sitting.disabled.items() if r == "Default"} == expected
    assert ("arm_left_7_link", "leg_left_3_link") in neutral.disabled  # the hand rests on the thigh at q = 0
    assert ("arm_left_7_link", "leg_left_3_link") in sitting.active


def test_user_disabled_wins(fixture_robot):
    robot = fixture_robot("tree")
    m = generate_pairs(robot, samples=50, oracle="meshes", progress=False,
                       user_disabled=[("head", "torso"), ("left_hand", "torso")])
    assert m.disabled[("torso", "head")] == "User" and m.disabled[("torso", "left_hand")] == "User"
    assert m.reasons["User"] == 2 and m.reasons["Adjacent"] == 6


def test_zero_samples_only_structural(fixture_robot):
    m = generate_pairs(fixture_robot("tree"), samples=0, oracle="meshes", progress=False)
    # no samples, no evidence: torso-right_pad collides at the default pose but stays active
    assert m.reasons["Always"] == 0 and m.reasons["Default"] == 0 and m.never == [] and len(m.active) == 28 - 8
    assert ("torso", "right_pad") in m.kept
    moveit = generate_pairs(fixture_robot("tree"), samples=0, oracle="meshes", progress=False, moveit_default=True)
    assert len(moveit.active) == 28 - 9 and moveit.disabled[("torso", "right_pad")] == "Default"


def test_mesh_collisions_against_coal(load_cached):
    """Link-pair aggregation equals coal called directly on every geometry pair (panda: multi-geometry links)."""
    import coal

    robot = load_cached("panda")
    pairs = all_pairs(robot)
    q = robot.random_configurations(20, seed=5)
    got = mesh_collisions(robot, pairs, q)
    data = robot.model.createData()
    gm = robot.collision_model
    gd = gm.createData()
    for i in range(len(q)):
        pin.updateGeometryPlacements(robot.model, data, gm, gd, q[i])
        for k, (a, b) in enumerate(pairs):
            hit = False
            for ga in robot.geometry_ids(a):
                for gb in robot.geometry_ids(b):
                    req, res = coal.CollisionRequest(), coal.CollisionResult()
                    hit |= coal.collide(gm.geometryObjects[ga].geometry, gd.oMg[ga],
                                        gm.geometryObjects[gb].geometry, gd.oMg[gb], req, res) > 0
            assert got[i, k] == hit


def test_panda_matrix_agrees_with_shipped_srdf(load_cached):
    robot = load_cached("panda")
    m = generate_pairs(robot, samples=1000, seed=0, oracle="meshes", progress=False)
    agree = compare_with_srdf(robot, m, count_never=True)
    theirs = read_disabled_pairs(robot.srdf_path)
    assert agree["both"] + agree["only_theirs"] == len(theirs)
    assert agree["both"] + agree["only_ours"] == len(m.disabled) + len(m.never)
    assert agree["both"] >= 0.8 * len(theirs)


# -- SRDF out and back in -----------------------------------------------------------------------
@pytest.mark.parametrize("name", ["tree", "gap", "panda"])
@pytest.mark.parametrize("drop_never", [False, True])
def test_srdf_round_trip_through_pinocchio(fixture_robot, load_cached, tmp_path, name, drop_never):
    robot = load_cached(name) if name == "panda" else fixture_robot(name)
    m = generate_pairs(robot, samples=200, seed=2, oracle="meshes", drop_never=drop_never, progress=False)
    path = write_srdf(tmp_path / f"{name}.srdf", robot.name, m.disabled)
    assert pinocchio_link_pairs(robot, path) == set(m.active)
    back = read_disabled_pairs(path)
    assert back == m.disabled
    assert not list(tmp_path.glob(".*.tmp"))


def test_read_shipped_srdf(load_cached):
    robot = load_cached("talos")
    pairs = read_disabled_pairs(robot.srdf_path)
    assert len(pairs) > 400
    assert set(pairs.values()) <= {"Adjacent", "Default", "Never", "Always", "User", ""}


def test_write_srdf_escapes_and_is_atomic(tmp_path):
    path = tmp_path / "x.srdf"
    path.write_text("old")
    write_srdf(path, 'r"&<', {("a&b", "c<d"): 'why "not"'})
    assert read_disabled_pairs(path) == {("a&b", "c<d"): 'why "not"'}


# -- bad input ----------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, error", [
    ({"samples": -1}, InvalidValueError),
    ({"samples": 2.5}, InvalidValueError),
    ({"seed": "x"}, InvalidValueError),
    ({"oracle": "fcl"}, InvalidValueError),
    ({"always_fraction": 0.0}, InvalidValueError),
    ({"always_fraction": 1.5}, InvalidValueError),
    ({"user_disabled": [("torso", "nope")]}, UnknownLinkError),
    ({"user_disabled": [("torso", "torso")]}, InvalidValueError),
    ({"user_disabled": ["torso"]}, InvalidValueError),
    ({"body": "not a model", "oracle": "shapes"}, InvalidValueError),
    ({"default_q": "no_such_pose"}, InvalidValueError),
    ({"default_q": np.zeros(5)}, InvalidValueError),
    ({"default_q": np.zeros((2, 3))}, InvalidValueError),
])
def test_generate_pairs_bad_input(fixture_robot, kwargs, error):
    with pytest.raises(error):
        generate_pairs(fixture_robot("tree"), progress=False, **{"samples": 10, "oracle": "meshes", **kwargs})


def test_srdf_bad_input(tmp_path):
    with pytest.raises(RobotFileNotFoundError):
        read_disabled_pairs(tmp_path / "missing.srdf")
    bad = tmp_path / "bad.srdf"
    bad.write_text("<robot><disable_collisions link1='a'/></robot>")
    with pytest.raises(MalformedSRDFError):
        read_disabled_pairs(bad)
    bad.write_text("<robot><disable_collisions")
    with pytest.raises(MalformedSRDFError):
        read_disabled_pairs(bad)
    with pytest.raises(RobotFileNotFoundError):
        write_srdf(tmp_path / "no" / "dir.srdf", "r", {})
    with pytest.raises(InvalidValueError):
        write_srdf(tmp_path / "x.srdf", "r", {("a",): "User"})


# -- command line -------------------------------------------------------------------------------
def test_cli_json_and_srdf_out(data_dir, tmp_path, capsys):
    from elcaps.cli.main import main

    out = tmp_path / "tree.srdf"
    rc = main(["pairs", str(data_dir / "pairs_tree.urdf"), "--oracle", "meshes", "--samples", "200",
               "--srdf-out", str(out), "--json", "--no-progress"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert doc["active"] == len(doc["pairs"]) == 19
    assert doc["disabled"] == {"User": 0, "Adjacent": 7, "Default": 1, "Rigid": 1, "Always": 0, "Never": 0}
    assert doc["never"] == 17 and doc["total"] == 28
    assert len(read_disabled_pairs(out)) == 9


def test_cli_text_and_bad_input(data_dir, capsys):
    from elcaps.cli.main import main

    rc = main(["pairs", str(data_dir / "pairs_gap.urdf"), "--oracle", "meshes", "--samples", "50",
               "--drop-never", "--disable", "base", "tool", "--no-progress"])
    text = capsys.readouterr().out
    assert rc == 0 and "0 active" in text
    with pytest.raises(SystemExit) as exc:  # argparse's type= rule: one line, status 2
        main(["pairs", str(data_dir / "pairs_gap.urdf"), "--oracle", "meshes", "--samples", "-5"])
    assert exc.value.code == 2
    assert main(["pairs", str(data_dir / "pairs_gap.urdf"), "--oracle", "meshes", "--disable", "base", "x"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and "Traceback" not in err


# -- the fitted-shapes oracle -------------------------------------------------------------------
@pytest.mark.parametrize("name", ["tree", "gap", "panda"])
def test_shapes_oracle_is_conservative(fixture_robot, load_cached, name):
    """Shapes enclose the meshes: every mesh collision is a shape collision, so rates can only grow."""
    robot = load_cached(name) if name == "panda" else fixture_robot(name)
    meshes = generate_pairs(robot, samples=300, seed=0, oracle="meshes", progress=False)
    shapes = generate_pairs(robot, samples=300, seed=0, oracle="shapes", progress=False)
    for p, r in shapes.collision_rate.items():
        assert r >= meshes.collision_rate.get(p, 0.0)
    by_contact = {p for p, r in meshes.disabled.items() if r in ("Default", "Always")}
    assert by_contact <= {p for p, r in shapes.disabled.items() if r in ("Default", "Always")}
    assert shapes.warnings and not meshes.warnings
    assert set(shapes.never) <= set(meshes.never)
    assert np.isclose(sum(shapes.reasons.values()) + len(shapes.active), meshes.n_pairs)


def test_shapes_oracle_with_given_body(fixture_robot):
    from elcaps.fitting import fit

    robot = fixture_robot("tree")
    body = fit(robot)
    a = generate_pairs(robot, body=body, samples=300, seed=5, oracle="shapes", progress=False)
    b = generate_pairs(robot, body=body.with_pairs([]), samples=300, seed=5, oracle="shapes", progress=False)
    assert a == b and a.oracle == "shapes" and a.warnings
    moveit = generate_pairs(robot, body=body, samples=300, seed=5, oracle="shapes", progress=False,
                            always_fraction=0.95)
    assert moveit.disabled[("head", "slider")] == "Always"
    partial = type(body)(body.robot, body.urdf, [s for s in body.shapes if s.link != "head"], [])
    with pytest.raises(InvalidValueError):
        generate_pairs(robot, body=partial, samples=10, oracle="shapes", progress=False)


def test_cli_default_oracle_is_meshes_and_shapes_warns(data_dir, capsys):
    from elcaps.cli.main import main

    rc = main(["pairs", str(data_dir / "pairs_gap.urdf"), "--samples", "100", "--json", "--no-progress"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0 and doc["oracle"] == "meshes" and doc["warnings"] == []
    assert doc["disabled"]["Adjacent"] == 4 and doc["active"] + doc["disabled_total"] == 6
    rc = main(["pairs", str(data_dir / "pairs_gap.urdf"), "--samples", "100", "--oracle", "shapes", "--json",
               "--no-progress"])
    assert rc == 0 and "can disable a pair whose meshes collide" in json.loads(capsys.readouterr().out)["warnings"][0]
    rc = main(["pairs", str(data_dir / "pairs_gap.urdf"), "--samples", "20", "--oracle", "shapes", "--no-progress"])
    assert rc == 0 and "WARNING" in capsys.readouterr().out
