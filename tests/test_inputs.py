"""Inputs that used to give a silent wrong answer (issue 12, items 3, 5, 6 and the API contract).

Each test compares against an independent reference: Pinocchio's own ``isNormalized`` /
``normalize`` and forward kinematics, the URDF text itself, or a robot loaded from another file.
"""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from elcaps.body import BodyModel, LinkShape
from elcaps.errors import (
    ElcapsError,
    ElcapsWarning,
    InvalidValueError,
    ModelFormatError,
    ModelMismatchError,
    NoCollisionGeometryError,
)
from elcaps.geometry.shapes import EllipticalCapsule
from elcaps.robot.files import example_robot_data_robots, shipped_model_path
from elcaps.robot.model import UNIT_NORM_TOLERANCE, load_robot


def _frames(robot, q):
    """(nlinks, 12) link placements from Pinocchio directly (no elcaps code in between)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return np.array([np.r_[data.oMf[f].rotation.reshape(9), data.oMf[f].translation]
                     for f in robot.frame_ids.values()])


# -- item 3: unit quaternions and (cos, sin) pairs -------------------------------------------------

@pytest.mark.parametrize("name", ["talos", "kin_joints"])
def test_slightly_off_unit_groups_are_normalised_like_pinocchio(name, load_cached, data_dir):
    robot = load_cached(str(data_dir / "kin_joints.urdf") if name == "kin_joints" else name)
    assert robot._unit_slices, "the robot must have quaternion or (cos, sin) coordinates"
    rng = np.random.default_rng(11)
    q = robot.random_configurations(30, seed=3)
    bad = q.copy()
    for sl in robot._unit_slices:  # every group scaled by its own factor within the tolerance
        bad[:, sl] *= rng.uniform(1 - 0.9 * UNIT_NORM_TOLERANCE, 1 + 0.9 * UNIT_NORM_TOLERANCE, (len(q), 1))
    assert not any(pin.isNormalized(robot.model, x, 1e-6) for x in bad)
    before = bad.copy()
    out, single = robot.check_configurations(bad)
    np.testing.assert_array_equal(bad, before)  # the caller's array is not changed
    assert not single
    for x, y in zip(bad, out, strict=True):
        np.testing.assert_allclose(y, pin.normalize(robot.model, x), rtol=0, atol=1e-15)
        assert pin.isNormalized(robot.model, y, 1e-12)
        np.testing.assert_allclose(_frames(robot, y), _frames(robot, pin.normalize(robot.model, x)), atol=1e-14)
    one, single = robot.check_configurations(bad[4])
    assert single
    np.testing.assert_allclose(one[0], pin.normalize(robot.model, bad[4]), rtol=0, atol=1e-15)


def test_unit_configurations_are_returned_unchanged(load_cached):
    robot = load_cached("talos")
    q = robot.random_configurations(50, seed=8)
    out, _ = robot.check_configurations(q)
    assert out is q  # no copy, bit-identical
    out, _ = robot.check_configurations(q[0])
    np.testing.assert_array_equal(out[0], q[0])


@pytest.mark.parametrize("norm", [1.01, 3.0, 0.5, 0.0])
def test_free_flyer_quaternion_far_from_unit_is_rejected(norm, load_cached):
    robot = load_cached("talos")
    q = robot.random_configurations(5, seed=2)
    q[3, 3:7] *= norm
    assert not pin.isNormalized(robot.model, q[3], UNIT_NORM_TOLERANCE)
    with pytest.raises(InvalidValueError) as err:
        robot.check_configurations(q)
    msg = str(err.value)
    assert "root_joint" in msg and "configuration 3" in msg and f"{norm:.6g}" in msg and "q[3:7]" in msg
    with pytest.raises(InvalidValueError, match="root_joint"):
        robot.check_configurations(q[3])


def test_continuous_joint_pair_far_from_unit_is_rejected(data_dir):
    robot = load_robot(data_dir / "fixture_robot.urdf")
    j = robot.model.getJointId("j2")
    i = robot.model.joints[j].idx_q
    q = robot.random_configurations(1, seed=0)[0]
    q[i:i + 2] *= 1.5
    assert not pin.isNormalized(robot.model, q, UNIT_NORM_TOLERANCE)
    with pytest.raises(InvalidValueError, match=r"'j2' continuous-joint \(cos, sin\) pair"):
        robot.check_configurations(q)


# -- API: non-numeric q, wrong lengths --------------------------------------------------------------

@pytest.mark.parametrize("bad", [
    ["a"] * 9, ["0.1"] * 9, [True] * 9, [None] * 9, [[0.1] * 9, [0.2] * 8], {"q": 1}, "0 0 0 0 0 0 0 0 0",
    [0.1 + 1j] * 9,
])
def test_non_numeric_q_raises_invalid_value(bad, load_cached):
    robot = load_cached("panda")
    with pytest.raises(InvalidValueError, match=r"numbers: a configuration of 9 values \(nq of panda\)"):
        robot.check_configurations(bad)


@pytest.mark.parametrize("bad, shown", [([0.1] * 3, "3 values"), ([[0.1] * 3], r"shape \(1, 3\)"),
                                        (np.zeros((2, 10)), r"shape \(2, 10\)"), (np.zeros((2, 3, 9)), "shape")])
def test_wrong_length_says_how_many_values_are_needed(bad, shown, load_cached):
    robot = load_cached("panda")
    with pytest.raises(InvalidValueError, match=shown) as err:
        robot.check_configurations(bad)
    assert "a configuration of 9 values (nq of panda)" in str(err.value)


def test_non_finite_q_names_the_entry(load_cached):
    robot = load_cached("panda")
    q = robot.random_configurations(4, seed=1)
    q[2, 5] = np.nan
    with pytest.raises(InvalidValueError, match=r"q\[2, 5\]"):
        robot.check_configurations(q)
    q[2, 5] = 1e308  # finite: a sum of huge finite values must not be mistaken for a non-finite one
    q[1, 5] = 1e308
    robot.check_configurations(q)


@pytest.mark.parametrize("seed", range(4))
def test_compiled_batch_scan_matches_numpy(seed, load_cached):
    """``scan_batch`` (the batch check's one compiled pass) against numpy on seeded batches with
    non-finite values, huge finite ones and quaternions off unit norm, C-contiguous or not."""
    from elcaps.robot.configurations import _bounds, scan_batch

    robot = load_cached("talos")
    rng = np.random.default_rng(seed)
    spans = tuple((sl.start, sl.stop) for sl in robot._unit_slices)
    for _ in range(20):
        q = robot.random_configurations(int(rng.integers(2, 300)), seed=int(rng.integers(1 << 30)))
        k, j = int(rng.integers(len(q))), int(rng.integers(robot.nq))
        q[k, j] = rng.choice([np.nan, np.inf, -np.inf, 1e308, q[k, j] * (1 + rng.normal() * 1e-6)])
        finite, deviation = scan_batch(q, *_bounds(spans))
        assert finite == bool(np.isfinite(q).all())
        if finite:
            want = max((float(np.abs((q[:, a:b] ** 2).sum(axis=1) - 1.0).max()) for a, b in spans), default=0.0)
            assert deviation == pytest.approx(want, rel=1e-9, abs=1e-15)
        strided = np.repeat(q, 2, axis=0)[::2]  # not C-contiguous: checked by numpy, same verdict
        if finite and deviation <= 2e-12:
            assert robot.check_configurations(strided)[0] is strided
            assert robot.check_configurations(q)[0] is q
        elif not finite:
            with pytest.raises(InvalidValueError):
                robot.check_configurations(q)
            with pytest.raises(InvalidValueError):
                robot.check_configurations(strided)


# -- item 5 (issue): random configurations do not depend on N ---------------------------------------

@pytest.mark.parametrize("name", ["talos", "panda", "kin_joints"])
def test_random_configurations_are_a_prefix_of_longer_runs(name, load_cached, data_dir):
    robot = load_cached(str(data_dir / "kin_joints.urdf") if name == "kin_joints" else name)
    long = robot.random_configurations(70000, seed=5)  # spans two sampling blocks
    for n in (1, 40, 100, 65537):
        np.testing.assert_array_equal(robot.random_configurations(n, seed=5), long[:n])
    assert all(pin.isNormalized(robot.model, x, 1e-12) for x in long[::5000])


def test_random_orientations_are_uniform(load_cached):
    """Shoemake's quaternions against the uniform (Haar) distribution on SO(3): the mean rotation
    matrix is 0, and the trace 1 + 2 cos θ has mean 0 and variance 1."""
    robot = load_cached("talos")
    q = robot.random_configurations(40000, seed=9)[:, 3:7]
    rot = np.array([pin.Quaternion(x[3], x[0], x[1], x[2]).toRotationMatrix() for x in q[:4000]])
    assert np.abs(rot.mean(axis=0)).max() < 0.05  # 4000 samples: std of each entry ≈ 0.009
    cos_theta = 2 * q[:, 3] ** 2 - 1  # cos of the rotation angle
    trace = 1 + 2 * cos_theta
    assert abs(trace.mean()) < 0.03 and abs(trace.var() - 1.0) < 0.05


@pytest.mark.parametrize("bad", [-1, 1.5, True, "3"])
def test_bad_seed_or_count_is_rejected(bad, load_cached):
    robot = load_cached("panda")
    with pytest.raises(InvalidValueError, match="seed"):
        robot.random_configurations(3, seed=bad)
    with pytest.raises(InvalidValueError, match="number of configurations"):
        robot.random_configurations(bad, seed=0)


# -- item 5 (brief 3): a URDF without collision geometry -------------------------------------------

def test_urdf_without_collision_geometry_is_rejected_at_load():
    urdf = example_robot_data_robots() / "human_description" / "robots" / "human.urdf"
    text = urdf.read_text()
    assert "<visual" in text and "<collision" not in text  # the reference: the file itself
    with pytest.raises(NoCollisionGeometryError) as err:
        load_robot(urdf)
    assert "human.urdf" in str(err.value) and "collision" in str(err.value)
    assert err.value.visual_links > 0


def test_one_collision_link_loads(tmp_path, data_dir):
    """Decision: a robot with one collision link loads (nothing to pair is decided by pairs/check)."""
    text = (data_dir / "fixture_robot.urdf").read_text()
    import re

    kept = 0

    def drop(match):
        nonlocal kept
        kept += 1
        return match.group(0) if kept == 1 else ""

    one = re.sub(r"<collision>.*?</collision>", drop, text, flags=re.S)
    path = tmp_path / "one.urdf"
    path.write_text(one)
    assert one.count("<collision>") == 1
    assert len(load_robot(path).links) == 1


# -- item 6: model files ----------------------------------------------------------------------------

def _panda_doc():
    return json.loads(shipped_model_path("panda").read_text())


@pytest.mark.parametrize("field, value, shown", [
    ("a", "0.05", "'0.05'"), ("b", True, "True"), ("c", None, "None"), ("a", float("nan"), "nan"),
    ("length", float("inf"), "inf"), ("a", -0.01, "-0.01"), ("b", 0.0, "0.0"), ("a", 1e300, r"1e\+300"),
    ("center", [0.0, 0.0], r"\[0.0, 0.0\]"), ("center", ["0", 0.0, 0.0], "'0'"),
    ("center", [True, 0.0, 0.0], "True"), ("center", 0.1, "0.1"),
    ("rotation", [[1, 0, 0], [0, 1, 0], [0, 0, 1.01]], "orthonormal"),
    ("rotation", [[1, 0, 0], [0, 1, 0], [0, 0, -1]], "determinant"),
    ("rotation", [[1, 0, 0], [0, 1, 0]], "3x3"),
])
def test_bad_shape_fields_name_the_shape_field_and_value(tmp_path, field, value, shown):
    doc = _panda_doc()
    doc["shapes"][3][field] = value
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelFormatError) as err:
        BodyModel.load(path)
    msg = str(err.value)
    assert "shapes[3]" in msg and doc["shapes"][3]["link"] in msg and f"invalid {field}" in msg
    import re

    assert re.search(shown, msg), msg


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.update(shapes=5), "'shapes' is 5"),
    (lambda d: d.update(pairs="x"), "'pairs' is 'x'"),
    (lambda d: d.update(fit=[1]), "'fit' is"),
    (lambda d: d.update(robot=3), "'robot' is 3"),
    (lambda d: d["shapes"][0].update(link=7), "'link' is 7"),
    (lambda d: d["pairs"].append(list(d["pairs"][0])), "listed twice"),
    (lambda d: d["pairs"].append([d["pairs"][0][0]] * 2), "itself"),
    (lambda d: d["pairs"].append([d["pairs"][0][0], "ghost"]), "'ghost', which carries no shape"),
    (lambda d: d.update(urdf_identity={"urdf": "x", "links": {"l": [1, 2]}}), "urdf_identity"),
    (lambda d: d.update(urdf_identity=[]), "urdf_identity"),
])
def test_bad_document_structure(tmp_path, edit, message):
    doc = _panda_doc()
    edit(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelFormatError, match=message):
        BodyModel.load(path)


def _body_for(robot) -> BodyModel:
    """A one-shape-per-link model (shapes are irrelevant to the identity check)."""
    shapes = [LinkShape(link, EllipticalCapsule([0, 0, 0], np.eye(3), 0.05, 0.05, 0.05, 0.1)) for link in robot.links]
    return BodyModel(robot.name, robot.urdf_path.name, shapes, [tuple(robot.links[:2])]).stamped(robot)


def test_model_of_panda_urdf_on_panda_collision_urdf_is_detected(tmp_path, load_cached):
    panda = load_cached("panda")
    other = load_robot(panda.urdf_path.parent / "panda_collision.urdf")
    # the reference: the two URDFs declare different collision geometry for the same links
    assert set(other.links) & set(panda.links)
    assert any(len(panda.vertices(k)) != len(other.vertices(k)) for k in set(other.links) & set(panda.links))
    path = _body_for(panda).save(tmp_path / "panda.json")
    assert json.loads(path.read_text())["urdf_identity"]["urdf"] == "panda.urdf"
    assert BodyModel.load(path, robot=panda).urdf_identity is not None  # its own URDF: accepted
    with pytest.raises(ModelMismatchError, match=r"panda_collision\.urdf"):
        BodyModel.load(path, robot=other)


def test_identity_detects_moved_added_and_removed_geometry(tmp_path, data_dir):
    base = load_robot(data_dir / "fixture_robot.urdf")
    body = _body_for(base)
    text = (data_dir / "fixture_robot.urdf").read_text()
    assert body.check_robot(base) is None
    # same geometry under another file name: accepted
    (tmp_path / "copy.urdf").write_text(text)
    for f in data_dir.glob("*.stl"):
        (tmp_path / f.name).symlink_to(f)
    assert body.check_robot(load_robot(tmp_path / "copy.urdf")) is None
    # geometry moved by 1 mm: rejected, naming the link
    rng = np.random.default_rng(0)
    ident = json.loads(json.dumps(body.urdf_identity))
    link = rng.choice(base.links)
    ident["links"][link][1] += 1e-3
    moved = BodyModel(body.robot, body.urdf, body.shapes, body.pairs, urdf_identity=ident)
    with pytest.raises(ModelMismatchError, match=f"{link}': collision geometry bounds moved by 0.001"):
        moved.check_robot(base)
    ident["links"][link][1] -= 1e-3 - 1e-8  # within tolerance: accepted
    assert BodyModel(body.robot, body.urdf, body.shapes, body.pairs, urdf_identity=ident).check_robot(base) is None
    # a link the model does not know would go unchecked: rejected
    del ident["links"][link]
    with pytest.raises(ModelMismatchError, match=f"{link}' has collision geometry in the URDF"):
        BodyModel(body.robot, body.urdf, body.shapes, body.pairs, urdf_identity=ident).check_robot(base)


def test_old_model_without_identity_loads_and_says_the_check_was_skipped(tmp_path, load_cached):
    panda = load_cached("panda")
    doc = _panda_doc()
    doc.pop("urdf_identity", None)  # the shipped models are stamped now: make an old-style file
    path = tmp_path / "old.json"
    path.write_text(json.dumps(doc))
    with pytest.warns(ElcapsWarning, match="records no urdf_identity"):
        body = BodyModel.load(path, robot=panda)
    assert body.urdf_identity is None
    # round trip keeps the file an elcaps.model/1 document that old readers accept (extra key)
    again = body.stamped(panda).save(tmp_path / "new.json")
    assert json.loads(again.read_text())["format"] == "elcaps.model/1"


def test_errors_are_elcaps_errors():
    for cls in (NoCollisionGeometryError, ModelMismatchError):
        assert issubclass(cls, ElcapsError)
