"""``--q`` by joint name or as numbers (also negative, without ``=``), ``--state``, ``--q-file``."""

from __future__ import annotations

import json
import math

import numpy as np
import pinocchio as pin
import pytest

from elcaps.body import BodyModel
from elcaps.check.checker import Checker
from elcaps.cli.common import parse_q_tokens, read_q_file, state_configuration
from elcaps.cli.main import main
from elcaps.errors import ElcapsError
from elcaps.robot.files import shipped_model_path


def _run(argv, capsys):
    status = main(argv)
    out, err = capsys.readouterr()
    return status, out, err


def test_joint_tokens_set_those_joints_and_leave_the_others_at_neutral(load_cached):
    robot = load_cached("talos")
    q = parse_q_tokens(["arm_left_4_joint=-1.2", "arm_right_4_joint=-0.7"], robot)
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    # reference: Pinocchio's own joint indexing
    for name, value in (("arm_left_4_joint", -1.2), ("arm_right_4_joint", -0.7)):
        assert q[model.joints[model.getJointId(name)].idx_q] == value
    changed = np.flatnonzero(q != robot.neutral())
    assert sorted(changed) == sorted(model.joints[model.getJointId(n)].idx_q
                                     for n in ("arm_left_4_joint", "arm_right_4_joint"))


def test_continuous_joint_by_name_is_stored_as_cos_sin(data_dir):
    from elcaps.robot.model import load_robot

    robot = load_robot(data_dir / "kin_joints.urdf")
    model = robot.model
    cont = [model.names[j] for j in range(1, model.njoints) if model.joints[j].nq == 2
            and model.joints[j].shortname().startswith("JointModelRUB")]
    if not cont:
        pytest.skip("no continuous joint in the fixture")
    q = parse_q_tokens([f"{cont[0]}=0.3"], robot)
    i = model.joints[model.getJointId(cont[0])].idx_q
    assert q[i] == pytest.approx(math.cos(0.3)) and q[i + 1] == pytest.approx(math.sin(0.3))


@pytest.mark.parametrize("tokens, words", [
    (["arm_left_9_joint=1"], ["arm_left_9_joint", "arm_left_4_joint"]),  # names the bad one, lists valid ones
    (["arm_left_4_joint=abc"], ["arm_left_4_joint", "finite number"]),
    (["arm_left_4_joint=1", "arm_left_4_joint=2"], ["each joint once"]),
    (["root_joint=1"], ["root_joint", "one coordinate"]),
    (["arm_left_4_joint=1", "0.5"], ["not both"]),
])
def test_bad_joint_tokens_name_the_joint(load_cached, tokens, words):
    robot = load_cached("talos")
    with pytest.raises(ElcapsError) as exc:
        parse_q_tokens(tokens, robot)
    for w in words:
        assert w in str(exc.value)


def test_state_and_its_error(load_cached):
    robot = load_cached("talos")
    assert np.array_equal(state_configuration(robot, "half_sitting"), robot.reference_configuration("half_sitting"))
    with pytest.raises(ElcapsError, match="half_sitting") as exc:
        state_configuration(robot, "crouch")
    assert "crouch" in str(exc.value)
    with pytest.raises(ElcapsError, match="has no SRDF"):
        state_configuration(load_cached("g1"), "half_sitting")


def test_q_file_npy_and_csv(load_cached, tmp_path):
    robot = load_cached("panda")
    q = robot.random_configurations(6, seed=4)
    np.save(tmp_path / "traj.npy", q)
    np.savetxt(tmp_path / "traj.csv", q, delimiter=",", fmt="%.17g", header="panda trajectory")
    assert np.array_equal(read_q_file(str(tmp_path / "traj.npy"), robot), q)
    assert np.array_equal(read_q_file(str(tmp_path / "traj.csv"), robot), q)
    np.save(tmp_path / "bad.npy", q[:, :5])
    with pytest.raises(ElcapsError, match=r"\(N, 9\).*got shape \(6, 5\)"):
        read_q_file(str(tmp_path / "bad.npy"), robot)
    (tmp_path / "words.csv").write_text("a,b\n")
    with pytest.raises(ElcapsError, match=r"words\.csv"):
        read_q_file(str(tmp_path / "words.csv"), robot)


def test_cli_check_accepts_every_form_and_matches_the_checker(load_cached, tmp_path, capsys):
    robot = load_cached("panda")
    body = BodyModel.load(shipped_model_path("panda"))
    checker = Checker(robot, body)
    q = robot.random_configurations(5, seed=8)
    q[0, 0] = -0.25  # a negative first value, given without "="
    text = ",".join(repr(float(v)) for v in q[0])
    status, out, _ = _run(["check", "panda", "--model", "shipped", "--q", text, "--json"], capsys)
    assert status == 0
    np.testing.assert_array_equal(json.loads(out)["distances"], checker.distances(q[:1]))
    np.save(tmp_path / "traj.npy", q)
    status, out, _ = _run(["check", "panda", "--model", "shipped", "--q-file", str(tmp_path / "traj.npy")], capsys)
    assert status == 0
    d = checker.distances(q)
    _, p = np.unravel_index(np.argmin(d), d.shape)
    hits = int(np.sum(checker.in_collision(q)))
    last = out.strip().splitlines()[-1]
    assert last.startswith(f"5 configurations, {hits} colliding; closest pair {' - '.join(checker.pairs[p])}")
    status, out, _ = _run(["check", "panda", "--model", "shipped", "--q", "panda_joint4=-2.0", "--json"], capsys)
    assert status == 0
    expected = robot.neutral()
    expected[3] = -2.0
    np.testing.assert_array_equal(json.loads(out)["configurations"], [expected])


def test_cli_check_state_and_errors_are_one_line(capsys):
    status, out, _ = _run(["check", "talos", "--model", "shipped", "--state", "half_sitting"], capsys)
    assert status == 0 and out.strip().splitlines()[-1].startswith("1 configuration, ")
    status, _, err = _run(["check", "talos", "--model", "shipped", "--state", "sitting"], capsys)
    errors = [line for line in err.splitlines() if ": error: " in line]  # warnings are lines of their own
    assert status == 2 and len(errors) == 1 and "half_sitting" in errors[0] and "'sitting'" in errors[0]
    status, _, err = _run(["check", "panda", "--model", "shipped", "--q", "panda_joint9=1"], capsys)
    assert status == 2 and "panda_joint9" in err and "panda_joint1" in err


def test_cli_check_warns_once_for_coordinates_outside_the_joint_limits(load_cached, capsys):
    robot = load_cached("panda")
    model = robot.model  # reference: Pinocchio's own limits and joint indexing
    j = model.getJointId("panda_joint4")
    i = model.joints[j].idx_q
    q = robot.neutral()
    q[i] = model.upperPositionLimit[i] + 0.5
    q[i + 1] = model.lowerPositionLimit[i + 1] - 0.1
    assert robot.outside_limits(q).tolist() == [k in (i, i + 1) for k in range(robot.nq)]
    assert robot.joint_of_coordinate(i) == "panda_joint4"
    owner = {k: str(model.names[jj]) for jj in range(1, model.njoints)  # every coordinate's joint, by Pinocchio
             for k in range(model.joints[jj].idx_q, model.joints[jj].idx_q + model.joints[jj].nq)}
    assert [robot.joint_of_coordinate(k) for k in range(robot.nq)] == [owner[k] for k in range(robot.nq)]
    status, out, err = _run(["check", "panda", "--model", "shipped", "--q", ",".join(map(repr, q.tolist()))], capsys)
    warnings = [line for line in err.splitlines() if "outside the limits" in line]
    assert status == 0 and out.strip().splitlines()[-1].startswith("1 configuration, ")
    assert len(warnings) == 1 and f"q[{i}]" in warnings[0] and "panda_joint4" in warnings[0]
    assert "1 more coordinate outside" in warnings[0]
    inside = robot.random_configurations(1, seed=4)[0]  # within the limits: no warning
    status, _, err = _run(["check", "panda", "--model", "shipped", "--q", ",".join(map(repr, inside.tolist()))],
                          capsys)
    assert status == 0 and "outside the limits" not in err
    status, _, err = _run(["check", "panda", "--model", "shipped", "--random", "3"], capsys)
    assert status == 0 and "outside the limits" not in err


def test_cli_render_takes_joint_tokens(tmp_path, capsys):
    out = tmp_path / "p.png"
    status, _, _ = _run(["render", "panda", "--model", "shipped", "-o", str(out), "--q", "panda_joint4=-2.0"], capsys)
    assert status == 0 and out.read_bytes()[:4] == b"\x89PNG"
