"""The paper's humanoid: URDF loading, dimensions of Tables II/III, shipped files, Table I pairs."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from elcaps.body import BodyModel
from elcaps.errors import InvalidValueError
from elcaps.geometry.shapes import Capsule, EllipticalCapsule
from elcaps.paper.humanoid import (
    DIMENSIONS,
    TORSOS,
    arm_joint_names,
    arm_pairs,
    link_shapes,
    model_path,
    paper_humanoid_body,
    table_one_pairs,
)
from elcaps.paper.humanoid_files import dimensions_markdown, urdf_text
from elcaps.robot.files import shipped_robots_dir

LINKS = {"body", "shoulder_girdle", "neck", "head", "right_upper_arm", "right_lower_arm", "left_upper_arm",
         "left_lower_arm", "right_thigh", "right_lower_leg", "left_thigh", "left_lower_leg"}

# Table I transcribed by hand, independently of the module's row strings: (row, column) likely.
LIKELY_SEGMENTS = [
    ("UA_l", "UA_r"), ("UA_l", "LA_r"), ("LA_l", "UA_r"), ("LA_l", "LA_r"),
    ("B", "UA_r"), ("B", "LA_r"), ("B", "UA_l"), ("B", "LA_l"),
    ("HN", "UA_r"), ("HN", "LA_r"), ("HN", "UA_l"), ("HN", "LA_l"),
    ("T_r", "UA_r"), ("T_r", "LA_r"), ("T_r", "UA_l"), ("T_r", "LA_l"),
    ("L_r", "UA_r"), ("L_r", "UA_l"),
    ("T_l", "UA_r"), ("T_l", "LA_r"), ("T_l", "UA_l"), ("T_l", "LA_l"), ("T_l", "T_r"), ("T_l", "L_r"),
    ("L_l", "UA_r"), ("L_l", "UA_l"), ("L_l", "T_r"), ("L_l", "L_r"),
]
UNLIKELY_SEGMENTS = [
    ("T_r", "B"), ("T_r", "HN"), ("L_r", "LA_r"), ("L_r", "LA_l"), ("L_r", "B"), ("L_r", "HN"),
    ("T_l", "B"), ("T_l", "HN"), ("L_l", "LA_r"), ("L_l", "LA_l"), ("L_l", "B"), ("L_l", "HN"),
]
SEG = {"UA_r": ["right_upper_arm"], "LA_r": ["right_lower_arm"], "UA_l": ["left_upper_arm"],
       "LA_l": ["left_lower_arm"], "B": ["body", "shoulder_girdle"], "HN": ["head", "neck"],
       "T_r": ["right_thigh"], "L_r": ["right_lower_leg"], "T_l": ["left_thigh"], "L_l": ["left_lower_leg"]}


def _expand(segment_pairs):
    out = set()
    for r, c in segment_pairs:
        for a in SEG[r]:
            for b in SEG[c]:
                if {a, b} not in ({"right_upper_arm", "shoulder_girdle"}, {"left_upper_arm", "shoulder_girdle"}):
                    out.add(frozenset((a, b)))
    return out


@pytest.fixture(scope="module")
def humanoid(load_cached):
    return load_cached("paper-humanoid")


def test_load_robot(humanoid):
    assert set(humanoid.links) == LINKS
    assert humanoid.model.nq == 16  # fixed base: 4 joints per limb
    assert all(humanoid.model.joints[j].shortname().startswith("JointModelR") for j in range(1, 17))
    for link in LINKS:
        assert len(humanoid.vertices(link)) > 100


@pytest.mark.parametrize("torso", TORSOS)
def test_shipped_models_load_and_match_code(humanoid, torso):
    body = BodyModel.load(model_path(torso), humanoid.links)
    ref = paper_humanoid_body(torso)
    assert body.pairs == ref.pairs == table_one_pairs(True)
    assert [s.link for s in body.shapes] == [s.link for s in ref.shapes]
    for a, b in zip(body.shapes, ref.shapes, strict=True):
        da, db = a.shape.to_dict(), b.shape.to_dict()
        for k in da:
            assert np.allclose(da[k], db[k], atol=1e-12) if k != "shape" else da[k] == db[k]


def test_shipped_urdf_and_dimensions_in_sync():
    folder = shipped_robots_dir() / "paper_humanoid"
    assert (folder / "paper_humanoid.urdf").read_text() == urdf_text()
    assert (folder / "DIMENSIONS.md").read_text() == dimensions_markdown()


def test_table_two_and_equation_one():
    shapes = {s.link: s.shape for s in link_shapes("elliptical")}
    torso = shapes["body"]
    assert isinstance(torso, EllipticalCapsule)
    assert torso.a == pytest.approx(0.2225) and torso.b == pytest.approx(0.095)
    assert torso.a <= DIMENSIONS["shoulder_girdle_length"].value / 2 - 0.010 + 1e-12  # eq. (1)
    lt = DIMENSIONS["torso_length"].value
    assert torso.length + 2 * torso.c == pytest.approx(lt)  # eq. (2)
    ua, la = shapes["right_upper_arm"], shapes["right_lower_arm"]
    assert ua.length == pytest.approx(0.365) and la.length == pytest.approx(0.270)
    circ = {s.link: s.shape for s in link_shapes("circular")}["body"]
    assert isinstance(circ, Capsule) and circ.radius == pytest.approx(0.2225)
    assert circ.length + 2 * circ.radius == pytest.approx(lt)
    # the circular torso is wider than the elliptical one front to back, same elsewhere for the other links
    for link in LINKS - {"body"}:
        assert shapes[link].to_dict() == {s.link: s.shape for s in link_shapes("circular")}[link].to_dict()


def test_every_dimension_has_a_source():
    for name, dim in DIMENSIONS.items():
        assert dim.source.strip(), name
        assert math.isfinite(dim.value)
        assert f"`{name}`" in dimensions_markdown()


def test_equation_one_enforced():
    with pytest.raises(InvalidValueError):
        link_shapes("elliptical", {"body_width": 0.46})
    with pytest.raises(InvalidValueError):
        link_shapes("oval")
    with pytest.raises(InvalidValueError):
        link_shapes("elliptical", {"no_such_dimension": 1.0})


def test_joint_ranges_table_three(humanoid):
    want = {"gh_adduction": (-40, 180), "gh_flexion": (-60, 180), "gh_rotation": (-90, 90), "elbow_flexion": (0, 150)}
    for side in ("right", "left"):
        for name, (lo, hi) in want.items():
            j = humanoid.model.joints[humanoid.model.getJointId(f"{side}_{name}")]
            assert math.degrees(humanoid.lower[j.idx_q]) == pytest.approx(lo)
            assert math.degrees(humanoid.upper[j.idx_q]) == pytest.approx(hi)


@pytest.mark.parametrize("side,sign", [("right", -1.0), ("left", 1.0)])
def test_arm_kinematics(humanoid, side, sign):
    """Pinocchio FK: shoulder at (0, ±L_SG/2, L_T), arm hanging at q = 0, straight out at abduction 90°,
    forward at flexion 90°."""
    model, data = humanoid.model, humanoid.model.createData()
    lt = DIMENSIONS["torso_length"].value
    wrist = model.getFrameId(f"{side}_wrist")
    idx = [model.joints[model.getJointId(j)].idx_q for j in arm_joint_names(side)]

    def at(deg):
        q = humanoid.neutral()
        q[idx] = np.radians(deg)
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[wrist].translation.copy()

    shoulder = np.array([0.0, sign * 0.2325, lt])
    assert np.allclose(at([0, 0, 0, 0]), shoulder + [0, 0, -0.635])
    assert np.allclose(at([90, 0, 0, 0]), shoulder + [0, sign * 0.635, 0])
    assert np.allclose(at([0, 90, 0, 0]), shoulder + [0.635, 0, 0])
    assert np.allclose(at([0, 0, 0, 90]), shoulder + [0.270, 0, -0.365])


def test_meshes_are_the_exact_shapes(humanoid):
    """Every collision vertex of the URDF lies on the surface of its link's analytic shape
    (elliptical-torso meshes; STL stores float32), so a fitter can recover the shapes."""
    shapes = {s.link: s.shape for s in link_shapes("elliptical")}
    for link in LINKS:
        v = humanoid.vertices(link)
        d = shapes[link].signed_distance_bound(v)
        assert np.abs(d).max() < 1e-6, link


def test_table_one_pairs():
    likely = {frozenset(p) for p in table_one_pairs(True)}
    every = {frozenset(p) for p in table_one_pairs(False)}
    assert likely == _expand(LIKELY_SEGMENTS)
    assert every == _expand(LIKELY_SEGMENTS + UNLIKELY_SEGMENTS)
    assert len(table_one_pairs(True)) == len(likely) == 34
    assert len(table_one_pairs(False)) == 54
    # the table is symmetric under swapping right and left
    swap = {frozenset(a.replace("right", "@").replace("left", "right").replace("@", "left") for a in p)
            for p in likely}
    assert swap == likely


def test_arm_pairs():
    right = arm_pairs("right")
    assert len(right) == 17
    assert all({"right_upper_arm", "right_lower_arm"} & set(p) for p in right)
    assert ("right_upper_arm", "shoulder_girdle") not in right and ("shoulder_girdle", "right_upper_arm") not in right
    assert {frozenset(p) for p in right} == {p for p in _expand(LIKELY_SEGMENTS)
                                              if p & {"right_upper_arm", "right_lower_arm"}}
    with pytest.raises(InvalidValueError):
        arm_pairs("middle")


def test_shipped_pairs_file_is_table_one(humanoid):
    """robots/paper_humanoid/pairs.json is the paper's Table I (the pairs the paper's case study checks;
    a fit gets the structural default pairs, a superset: see test_pairs)."""
    from elcaps.robot.files import shipped_pairs
    from elcaps.robot.structure import default_pairs

    assert shipped_pairs("paper-humanoid") == table_one_pairs(True)
    assert shipped_pairs("panda") is None
    robot = humanoid
    assert set(default_pairs(robot)) > {tuple(sorted(p, key=robot.links.index)) for p in table_one_pairs(True)}
