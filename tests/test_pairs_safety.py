"""Pair rules that cannot hide a collision (issues 12 and 13): coal on the meshes is the reference.

- the generated matrix keeps every pair whose meshes collide in some but not all configurations;
- a fresh sample finds no collision on a pair it switches off (direct parent–child pairs aside);
- the README workflow (pairs -> SRDF -> Checker) calls no mesh collision free;
- SRDFs: known-unsafe ones warn, other robots' ones raise, unknown names warn, mutations raise only ElcapsError.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from elcaps.collision_matrix import audit_pairs, generate_pairs, mesh_collisions, upper_bound
from elcaps.errors import ElcapsError, MalformedSRDFError
from elcaps.robot.model import load_robot
from elcaps.robot.srdf import SRDFNameWarning, UnsafeSRDFWarning, read_disabled_pairs, read_group_state_joints
from elcaps.robot.structure import all_pairs, check_srdf, default_pairs, direct_adjacent_pairs, srdf_disabled_pairs

GEN_SAMPLES = 2000
PANDA_KEPT = [("panda_link5", "panda_hand"), ("panda_link5", "panda_link7"), ("panda_link5", "panda_rightfinger")]


@pytest.fixture(scope="module")
def matrices(load_cached):
    cache = {}

    def get(name: str, samples: int = GEN_SAMPLES):
        if (name, samples) not in cache:
            cache[name, samples] = generate_pairs(load_cached(name), samples=samples, seed=0, progress=False)
        return cache[name, samples]

    return get


def _audited(robot, matrix):
    """The generated matrix's switched-off pairs other than direct parent–child ones."""
    direct = set(direct_adjacent_pairs(robot))
    return {p: r for p, r in matrix.disabled.items() if p not in direct}


def assert_nothing_hidden(robot, matrix, samples: int, seed: int) -> None:
    audit = audit_pairs(robot, _audited(robot, matrix), samples=samples, seed=seed)
    assert audit.unsafe == [], {p: audit.collisions[p] for p in audit.unsafe}
    # what is still off never collided, or is in contact by design: at the robot's reference posture
    # (Talos's torso_2_link-base_link at half_sitting) or in nearly every configuration of the fresh sample
    posture = set(audit.posture)
    for p, k in audit.collisions.items():
        assert k == 0 or p in posture or k >= 0.999 * samples, (p, k)


def test_panda_keeps_the_pairs_the_default_pose_hides(load_cached, matrices):
    m = matrices("panda")
    for p in PANDA_KEPT:
        assert p in m.active, (p, m.disabled.get(p))
    assert "at the default pose" in m.kept[("panda_link5", "panda_hand")]
    assert m.oracle == "meshes" and not m.warnings


def test_panda_workflow_calls_no_mesh_collision_free(load_cached, matrices, tmp_path):
    """pairs -> SRDF -> robot with that SRDF -> Checker: every mesh collision outside the SRDF's pairs is seen."""
    from elcaps.body import BodyModel
    from elcaps.check.checker import Checker
    from elcaps.robot.files import shipped_model_path

    robot = load_cached("panda")
    srdf = matrices("panda").write_srdf(str(tmp_path / "panda.srdf"))
    with_srdf = load_robot("panda", srdf=srdf)
    active = default_pairs(with_srdf)
    assert set(active) == set(matrices("panda").active)
    body = BodyModel.load(shipped_model_path("panda"), robot.links).with_pairs(active)
    checker = Checker(with_srdf, body)
    Q = robot.random_configurations(4000, seed=42)
    off = read_disabled_pairs(srdf)
    in_contact = [p for p, r in off.items() if r in ("Default", "Always")]
    checked = [p for p in all_pairs(robot) if p not in set(direct_adjacent_pairs(robot)) and p not in in_contact]
    mesh = mesh_collisions(robot, checked, Q).any(axis=1)
    free = ~np.asarray(checker.in_collision(Q), dtype=bool)
    assert mesh.sum() > 100  # the sample does contain collisions
    assert int(np.count_nonzero(mesh & free)) == 0


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_generated_pairs_hide_no_collision(load_cached, matrices, name):
    """20,000 fresh configurations (seed 99): no switched-off pair collides on the meshes in some of them."""
    assert_nothing_hidden(load_cached(name), matrices(name), samples=20_000, seed=99)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["talos", pytest.param("g1", marks=pytest.mark.heavy)])  # g1: 73 s here
def test_generated_pairs_hide_no_collision_humanoids(load_cached, matrices, name):
    robot = load_cached(name)
    assert_nothing_hidden(robot, matrices(name, 2000), samples=3000, seed=99)


def test_moveit_default_hides_the_panda_collisions(load_cached):
    robot = load_cached("panda")
    m = generate_pairs(robot, samples=500, seed=0, progress=False, moveit_default=True)
    assert m.disabled[("panda_link5", "panda_hand")] == "Default"
    audit = audit_pairs(robot, _audited(robot, m), samples=2000, seed=3)
    assert ("panda_link5", "panda_hand") in audit.unsafe and ("panda_link5", "panda_link7") in audit.unsafe


def test_audit_rates_against_direct_count(load_cached):
    robot = load_cached("panda")
    pairs = {("panda_link5", "panda_hand"): "Default", ("panda_link1", "panda_link4"): "Never"}
    audit = audit_pairs(robot, pairs, samples=1500, seed=8)
    hits = mesh_collisions(robot, list(pairs), robot.random_configurations(1500, seed=8))
    assert [audit.collisions[p] for p in pairs] == [int(c) for c in hits.sum(axis=0)]
    assert audit.unsafe == [p for p, c in zip(pairs, hits.sum(axis=0), strict=True) if 0 < c < 1500]
    doc = json.loads(json.dumps(audit.to_dict()))
    assert doc["audited"] == 2 and doc["safe"] == (not audit.unsafe)


def test_upper_bound_is_clopper_pearson():
    assert upper_bound(0, 1000) == pytest.approx(1 - 0.05 ** (1 / 1000))
    assert upper_bound(0, 1000) == pytest.approx(3 / 1000, rel=0.01)
    rng = np.random.default_rng(0)
    p, n = 0.02, 400  # coverage of the bound by simulation: at least 95 %
    k = rng.binomial(n, p, size=2000)
    assert np.mean([upper_bound(int(x), n) >= p for x in k]) >= 0.95


# -- SRDFs ----------------------------------------------------------------------------------------
def test_known_unsafe_srdf_warns_once_at_load(load_cached):
    with pytest.warns(UnsafeSRDFWarning, match="arm_left_5_link–wrist_left_ft_link.*keeps them active"):
        robot = load_robot("talos")
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnsafeSRDFWarning)
        srdf_disabled_pairs(robot), default_pairs(robot)  # already warned for this robot and file


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_default_pairs_keep_the_known_colliding_srdf_pairs_active(load_cached, name):
    # fails on the old default_pairs, which followed the SRDF: panda_link5–panda_hand/link7 off
    from elcaps.fitting.fit import default_pairs as fit_default_pairs
    from elcaps.robot.structure import srdf_unsafe_pairs

    robot = load_cached(name)
    unsafe = srdf_unsafe_pairs(robot)
    assert unsafe and set(unsafe) <= set(srdf_disabled_pairs(robot))
    active = default_pairs(robot)
    assert set(unsafe) <= set(active) and fit_default_pairs(robot) == active  # what fit(robot) uses
    accepted = default_pairs(robot, accept_srdf=True)
    assert not set(unsafe) & set(accepted) and set(active) - set(accepted) == set(unsafe)
    if name == "panda":
        assert {("panda_link5", "panda_hand"), ("panda_link5", "panda_link7")} <= set(active)
    # the kept pairs really collide on the meshes (coal, fresh sample)
    hits = mesh_collisions(robot, unsafe, robot.random_configurations(600, seed=5))
    assert hits.any(axis=0).all()


def test_another_robots_srdf_is_an_error(load_cached):
    with pytest.raises(MalformedSRDFError, match="another robot"):
        check_srdf(load_cached("panda"), load_cached("ur5").srdf_path)


def test_unknown_names_warn(load_cached, tmp_path):
    robot = load_cached("panda")
    text = robot.srdf_path.read_text()
    text = text.replace("</robot>", '<disable_collisions link1="panda_link1" link2="nope_link" reason="Never"/>'
                                    '<group_state name="ghost" group="x"><joint name="nope_joint" value="0"/>'
                                    "</group_state></robot>")
    path = tmp_path / "p.srdf"
    path.write_text(text)
    with pytest.warns(SRDFNameWarning, match="nope_link") as rec:
        found = check_srdf(robot, path)
    assert "nope_joint" in str(rec[0].message)
    assert found == {"unknown_links": ["nope_link"], "unknown_joints": ["ghost: nope_joint"]}
    assert read_group_state_joints(path)["ghost"] == ["nope_joint"]


def _mutations(data: bytes, rng: np.random.Generator):
    yield data[: int(rng.integers(0, len(data)))]  # truncation
    flipped = bytearray(data)
    for i in rng.integers(0, len(data), size=int(rng.integers(1, 6))):
        flipped[i] = int(rng.integers(0, 256))
    yield bytes(flipped)  # byte flips
    text = data.decode("utf-8", "replace")
    for attr in ("link1=", "link2=", "name=", "reason=", "value="):
        pos = [i for i in range(len(text)) if text.startswith(attr, i)]
        if pos:
            i = pos[int(rng.integers(0, len(pos)))]
            end = text.find('"', text.find('"', i) + 1)
            yield (text[:i] + text[end + 1:]).encode()  # a deleted attribute


@pytest.mark.parametrize("name", ["talos", "panda", "ur5"])
def test_srdf_fuzz_raises_only_elcaps_errors(load_cached, tmp_path, name):
    robot = load_cached(name)
    data = robot.srdf_path.read_bytes()
    rng = np.random.default_rng(2024)
    tried = 0
    for round_ in range(12):
        for k, mutated in enumerate(_mutations(data, rng)):
            path = tmp_path / f"m{round_}_{k}.srdf"
            path.write_bytes(mutated)
            for read in (read_disabled_pairs, read_group_state_joints,
                         lambda p: check_srdf(robot, p), lambda p: srdf_disabled_pairs(robot, p)):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    try:
                        read(path)
                    except ElcapsError:
                        pass
            tried += 1
    assert tried >= 50


# -- command line ---------------------------------------------------------------------------------
def test_cli_flags_in_messages(data_dir, capsys, tmp_path):
    from elcaps.cli.main import main

    urdf = str(data_dir / "pairs_gap.urdf")
    assert main(["pairs", urdf, "--default-config", "nope", "--no-progress"]) == 2
    assert "--default-config" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:  # argparse's type= rule: one line, status 2
        main(["pairs", urdf, "--samples", "-3"])
    assert exit_info.value.code == 2 and "--samples" in capsys.readouterr().err
    assert main(["pairs", urdf, "--always-fraction", "2"]) == 2 and "--always-fraction" in capsys.readouterr().err
    assert main(["pairs", urdf, "--srdf-out", str(tmp_path), "--samples", "5"]) == 2
    assert "--srdf-out" in capsys.readouterr().err


def test_cli_audit_of_generated_pairs(data_dir, capsys):
    from elcaps.cli.main import main

    rc = main(["pairs", str(data_dir / "pairs_tree.urdf"), "--audit", "--samples", "300", "--audit-samples", "300",
               "--moveit-default", "--json", "--no-progress"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 1  # MoveIt's 95 % Always switches head-slider off: it is free in 1 % of the range
    assert [u["pair"] for u in doc["audit"]["unsafe"]] == [["head", "slider"]]


@pytest.mark.slow
def test_cli_audit_names_talos_srdf_pairs(capsys):
    from elcaps.cli.main import main

    rc = main(["pairs", "talos", "--audit", "--audit-samples", "2000", "--json", "--no-progress"])
    doc = json.loads(capsys.readouterr().out)
    unsafe = {tuple(u["pair"]) for u in doc["audit"]["unsafe"]}
    assert rc == 1
    for p in [("arm_left_5_link", "wrist_left_ft_link"), ("arm_right_5_link", "wrist_right_ft_link"),
              ("gripper_left_motor_double_link", "gripper_left_fingertip_1_link"),
              ("gripper_right_motor_double_link", "gripper_right_fingertip_1_link")]:
        assert p in unsafe


def test_generated_srdf_keeps_the_robots_postures(load_cached, tmp_path):
    """``pairs --srdf-out`` carries the SRDF's group states over: loaded in place of the original, the
    file keeps ``half_sitting``, so the pairs in contact there (by design) stay off, and ``default_pairs``
    is exactly the generated active list."""
    import elcaps
    from elcaps.robot.structure import default_pairs

    talos = load_cached("talos")
    matrix = generate_pairs(talos, samples=30, seed=3, progress=False)
    out = tmp_path / "talos.srdf"
    matrix.write_srdf(str(out))
    again = elcaps.load_robot("talos", srdf=out)
    assert list(again.reference_configurations()) == ["half_sitting"]
    np.testing.assert_array_equal(again.reference_configuration("half_sitting"),
                                  talos.reference_configuration("half_sitting"))
    assert set(default_pairs(again)) == set(matrix.active)
    assert ("torso_2_link", "base_link") in matrix.disabled
