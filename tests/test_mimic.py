"""Mimic joints (URDF ``<mimic>``): loaded as Pinocchio mimic joints, posed by the compiled
kinematics exactly as Pinocchio poses them, and used by the Checker."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest

import elcaps
from elcaps.body import BodyModel
from elcaps.robot.files import example_robot_data_share, shipped_model_path
from elcaps.robot.fk_kernels import MIMIC_REVOLUTE, se3_to_flat
from elcaps.robot.kinematics import compile_kinematics
from elcaps.robot.model import MimicJointWarning, load_robot

ROBOTS = example_robot_data_share() / "example-robot-data" / "robots"

SYNTHETIC = """<robot name="mimics">
  <link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="a"><collision><geometry><box size="0.05 0.05 0.2"/></geometry></collision></link>
  <link name="b"><collision><geometry><box size="0.05 0.05 0.2"/></geometry></collision></link>
  <link name="c"><collision><geometry><box size="0.05 0.05 0.2"/></geometry></collision></link>
  <link name="d"><collision><geometry><box size="0.05 0.05 0.2"/></geometry></collision></link>
  <joint name="j_a" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="j_b" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0.1 0 0.2" rpy="0.3 -0.2 0.1"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
    <mimic joint="j_a" multiplier="0.5" offset="0.3"/></joint>
  <joint name="j_c" type="prismatic"><parent link="a"/><child link="c"/>
    <origin xyz="0 0.1 0.2" rpy="0 0.4 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
    <mimic joint="j_a" multiplier="-2.0" offset="0.01"/></joint>
  <joint name="j_d" type="revolute"><parent link="b"/><child link="d"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
    <mimic joint="j_a" multiplier="-1.0" offset="-0.2"/></joint>
</robot>
"""


def _pinocchio_frames(robot, q):
    """(N, F, 12) world placements of robot.links' frames from Pinocchio (mimic joints included)."""
    data = robot.model.createData()
    out = []
    for row in q:
        pin.forwardKinematics(robot.model, data, row)
        pin.updateFramePlacements(robot.model, data)
        out.append([se3_to_flat(data.oMf[robot.frame_ids[link]]) for link in robot.links])
    return np.array(out)


def _assert_compiled_matches_pinocchio(robot, n=200, seed=3):
    fids = [robot.frame_ids[link] for link in robot.links]
    kin = compile_kinematics(robot.model, sorted({robot.model.frames[f].parentJoint for f in fids} - {0}))
    q = robot.random_configurations(n, seed=seed)
    got = kin.frame_placements(robot.model, q, fids)
    np.testing.assert_allclose(got, _pinocchio_frames(robot, q), rtol=0, atol=1e-12)
    return kin


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    path = tmp_path_factory.mktemp("mimic") / "mimics.urdf"
    path.write_text(SYNTHETIC)
    return load_robot(path, mimic=True)


def test_synthetic_mimics_scaling_and_offset(synthetic):
    assert synthetic.nq == 1 and synthetic.model.njoints == 5
    kin = _assert_compiled_matches_pinocchio(synthetic)
    assert MIMIC_REVOLUTE in kin.code.tolist()  # multiplier 0.5: the scaled code is exercised
    # the mimic really moves: link b's pose changes with j_a
    p = _pinocchio_frames(synthetic, np.array([[0.0], [1.0]]))
    assert np.abs(p[0] - p[1]).max() > 0.1


@pytest.mark.parametrize("urdf", ["panda_description/urdf/panda.urdf", "pr2_description/urdf/pr2.urdf",
                                  "baxter_description/urdf/baxter.urdf",
                                  "tiago_pro_description/robots/tiago_pro.urdf"])
def test_compiled_kinematics_matches_pinocchio_with_mimics(urdf):
    with warnings.catch_warnings():
        warnings.simplefilter("error", MimicJointWarning)
        robot = load_robot(ROBOTS / urdf, mimic=True)
    assert any(j.shortname() == "JointModelMimic" for j in robot.model.joints)
    _assert_compiled_matches_pinocchio(robot)


def test_panda_fingers_are_coupled():
    robot = elcaps.robot.model.load_robot("panda", mimic=True)
    assert robot.nq == 8 and robot.nv == 8
    assert robot.neutral().shape == (8,) and robot.lower.shape == (8,)
    q = robot.random_configurations(50, seed=5)
    assert np.all(q >= robot.lower) and np.all(q <= robot.upper)
    checked, _ = robot.check_configurations(q)
    assert checked.shape == (50, 8)
    # the two fingers stay symmetric about the hand: their opening equals twice q[7]
    for row in q[:10]:
        poses = robot.link_placements(row)
        hand = poses["panda_hand"]
        left = hand.actInv(poses["panda_leftfinger"]).translation
        right = hand.actInv(poses["panda_rightfinger"]).translation
        assert abs((left[1] - right[1]) - 2 * row[7]) < 1e-12
    # Pinocchio's Jacobians and geometry placements accept the mimic model
    data, gdata = robot.model.createData(), robot.collision_model.createData()
    pin.computeJointJacobians(robot.model, data, q[0])
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gdata, q[0])


def test_mimic_off_is_the_default_and_keeps_pinocchios_model():
    assert load_robot("panda").nq == load_robot("panda", mimic=False).nq == 9


def test_unbuildable_mimics_warn_and_fall_back():
    with pytest.warns(MimicJointWarning, match="independent joints"):
        robot = load_robot(ROBOTS / "romeo_description/urdf/romeo.urdf", mimic=True)
    _assert_compiled_matches_pinocchio(robot, n=20)


def test_talos_fixed_mimics_are_named():
    with pytest.warns(MimicJointWarning, match="gripper_left_fingertip_2_joint"):
        robot = load_robot("talos", mimic=True)
    assert robot.nq == 39


def test_checker_on_panda_matches_distance_on_pinocchio_poses():
    robot = load_robot("panda", mimic=True)
    body = BodyModel.load(shipped_model_path("panda"), robot.links)
    body.check_robot(robot)
    checker = elcaps.Checker(robot, body)
    q = robot.random_configurations(20, seed=9)
    d = checker.distances(q)
    for k in range(len(q)):
        poses = robot.link_placements(q[k])
        world = {}
        for ls in body.shapes:
            m = poses[ls.link]
            world.setdefault(ls.link, []).append(ls.shape.transformed(m.rotation, m.translation))
        ref = [min(elcaps.distance(a, b).distance for a in world[la] for b in world[lb]) for la, lb in checker.pairs]
        np.testing.assert_allclose(d[k], ref, rtol=0, atol=1e-9)
