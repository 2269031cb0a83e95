"""Compiled batched kinematics against Pinocchio's forwardKinematics + updateFramePlacements."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from elcaps.errors import UnsupportedJointError
from elcaps.robot.kinematics import JOINT_CODES, compile_kinematics

ROBOTS = ["talos", "g1", "panda", "ur5", "kin_joints"]


def _robot(load_cached, data_dir, name):
    return load_cached(str(data_dir / "kin_joints.urdf") if name == "kin_joints" else name)


def _random_q(model: pin.Model, n: int, seed: int) -> np.ndarray:
    """Configurations from Pinocchio's own sampler with bounded translations (unit quaternions,
    continuous joints as (cos, sin))."""
    pin.seed(seed)
    lo = np.maximum(model.lowerPositionLimit, -1.5)
    hi = np.minimum(model.upperPositionLimit, 1.5)
    return np.array([pin.randomConfiguration(model, lo, hi) for _ in range(n)])


def _pinocchio_frames(model, q, frame_ids):
    data = model.createData()
    out = np.empty((len(q), len(frame_ids), 12))
    for k, qk in enumerate(q):
        pin.forwardKinematics(model, data, qk)
        pin.updateFramePlacements(model, data)
        for i, f in enumerate(frame_ids):
            out[k, i, :9] = data.oMf[f].rotation.reshape(9)
            out[k, i, 9:] = data.oMf[f].translation
    return out


@pytest.mark.parametrize("name", ROBOTS)
def test_frames_equal_pinocchio(load_cached, data_dir, name):
    robot = _robot(load_cached, data_dir, name)
    model = robot.model
    kin = compile_kinematics(model)
    frames = list(range(len(model.frames)))  # every frame: joints, bodies, fixed joints
    q = np.vstack([_random_q(model, 20, seed=3), robot.random_configurations(20, seed=4)])
    ours = kin.frame_placements(model, q, frames)
    ref = _pinocchio_frames(model, q, frames)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_joint_placements_equal_pinocchio(load_cached, data_dir, name):
    robot = _robot(load_cached, data_dir, name)
    model = robot.model
    kin = compile_kinematics(model)
    q = _random_q(model, 10, seed=5)
    ours = kin.joint_placements(q)
    data = model.createData()
    for k, qk in enumerate(q):
        pin.forwardKinematics(model, data, qk)
        for i, j in enumerate(kin.joint_ids):
            np.testing.assert_allclose(ours[k, i, :9], data.oMi[int(j)].rotation.reshape(9), atol=1e-12, rtol=0)
            np.testing.assert_allclose(ours[k, i, 9:], data.oMi[int(j)].translation, atol=1e-12, rtol=0)


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _every_joint_model(seed: int = 1) -> pin.Model:
    """A chain (under a free-flyer) of every joint type the compiled kinematics supports, each
    joint with a random placement and an extra frame with a random placement."""
    rng = np.random.default_rng(seed)

    def se3():
        return pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * 0.3)

    joints = [
        pin.JointModelRX(), pin.JointModelRY(), pin.JointModelRZ(),
        pin.JointModelRevoluteUnaligned(*_unit(rng.normal(size=3))),
        pin.JointModelRUBX(), pin.JointModelRUBY(), pin.JointModelRUBZ(),
        pin.JointModelPX(), pin.JointModelPY(), pin.JointModelPZ(),
        pin.JointModelPrismaticUnaligned(*_unit(rng.normal(size=3))),
        pin.JointModelSpherical(), pin.JointModelTranslation(), pin.JointModelPlanar(),
    ]
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelFreeFlyer(), se3(), "root")
    for i, joint in enumerate(joints):
        jid = model.addJoint(jid, joint, se3(), f"j{i}")
        model.addJointFrame(jid)
        model.addFrame(pin.Frame(f"f{i}", jid, se3(), pin.FrameType.OP_FRAME))
    # RevoluteUnboundedUnaligned cannot be built from Python with an axis: take it from a URDF
    return model


def test_every_supported_joint_type():
    model = _every_joint_model()
    kinds = {j.shortname() for j in model.joints[1:]}
    assert len(kinds) == 15
    kin = compile_kinematics(model)
    q = _random_q(model, 25, seed=7)
    frames = list(range(len(model.frames)))
    np.testing.assert_allclose(kin.frame_placements(model, q, frames), _pinocchio_frames(model, q, frames),
                               rtol=0, atol=1e-12)


def test_fixture_covers_urdf_joint_types(load_cached, data_dir):
    robot = _robot(load_cached, data_dir, "kin_joints")
    kinds = {j.shortname() for j in robot.model.joints[1:]}
    assert {"JointModelRevoluteUnboundedUnaligned", "JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned",
            "JointModelPX", "JointModelRUBY", "JointModelRUBZ", "JointModelPlanar"} <= kinds
    assert set(JOINT_CODES) >= kinds


def test_only_needed_joints_are_compiled(load_cached):
    model = load_cached("talos").model
    jid = model.getJointId("arm_left_4_joint")
    kin = compile_kinematics(model, [jid])
    expected = []
    j = jid
    while j > 0:
        expected.append(j)
        j = model.parents[j]
    assert sorted(kin.joint_ids.tolist()) == sorted(expected)
    assert kin.index_of(0) == -1
    # parents before children, parent indices point into the compiled arrays
    for i, p in enumerate(kin.parent):
        assert p < i
        if p >= 0:
            assert model.parents[int(kin.joint_ids[i])] == kin.joint_ids[p]


def test_unsupported_joint_raises():
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "ok")
    model.addJoint(jid, pin.JointModelSphericalZYX(), pin.SE3.Identity(), "zyx")
    with pytest.raises(UnsupportedJointError, match="zyx"):
        compile_kinematics(model)
    # a joint nothing depends on is not compiled, so it does not matter
    assert compile_kinematics(model, [jid]).njoints == 1


def test_batch_equals_single(load_cached):
    model = load_cached("g1").model
    kin = compile_kinematics(model)
    q = _random_q(model, 300, seed=9)  # more than one parallel chunk
    batch = kin.joint_placements(q)
    for k in (0, 150, 299):
        assert np.array_equal(batch[k], kin.joint_placements(q[k:k + 1])[0])


def test_sincos_within_two_ulp_of_numpy():
    """The kinematics' branch-free sin/cos (robot/sincos.py) against numpy's: random angles over several
    ranges, the quadrant boundaries (multiples of π/4) and their neighbours, ±0 (the sign of a zero sine
    is not kept), and the values from which it hands over to numpy (equal there, non-finite included)."""
    import numba as nb

    from elcaps.robot.sincos import REDUCE_MAX, sincos

    @nb.njit
    def both(x, out):
        for i in range(x.shape[0]):
            out[i, 0], out[i, 1] = sincos(x[i])

    rng = np.random.default_rng(11)
    edges = np.arange(-400, 401) * (np.pi / 4)
    x = np.concatenate([rng.uniform(-np.pi, np.pi, 20000), rng.uniform(-60.0, 60.0, 20000),
                        rng.uniform(-REDUCE_MAX, REDUCE_MAX, 20000), edges, np.nextafter(edges, np.inf),
                        np.nextafter(edges, -np.inf), [0.0, -0.0, 1e-300, -1e-300]])
    out = np.empty((len(x), 2))
    both(x, out)
    ref = np.column_stack([np.sin(x), np.cos(x)])
    ulp = np.spacing(np.maximum(np.abs(ref), np.finfo(float).tiny))
    err = np.abs(out - ref)
    assert ((err <= 2 * ulp) | (err <= 1e-27)).all()  # (near a zero, the reduction's 1e-29 m-scale error)
    assert (err <= 2 * ulp).mean() > 0.98
    assert np.abs(out - ref).max() <= 2.3e-16
    assert out[-4, 0] == 0.0 and out[-3, 0] == 0.0 and out[-4, 1] == 1.0  # sin(±0) = 0, cos(0) = 1
    big = np.array([REDUCE_MAX, -3 * REDUCE_MAX, 1e300, np.inf, -np.inf, np.nan])
    got = np.empty((len(big), 2))
    both(big, got)
    with np.errstate(invalid="ignore"):
        np.testing.assert_array_equal(got, np.column_stack([np.sin(big), np.cos(big)]))
