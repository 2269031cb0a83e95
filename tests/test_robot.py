"""The robot layer against Pinocchio's own geometry placements, trimesh, and the URDF itself."""

from __future__ import annotations

import itertools
import warnings

import coal
import numpy as np
import pinocchio as pin
import pytest
import trimesh
from scipy.spatial import ConvexHull

from elcaps.errors import (
    ElcapsError,
    MalformedURDFError,
    MissingMeshError,
    RobotFileNotFoundError,
    UnknownRobotError,
)
from elcaps.robot.files import KNOWN_ROBOTS
from elcaps.robot.model import load_robot
from elcaps.robot.srdf import SRDFNameWarning, UnsafeSRDFWarning


@pytest.mark.parametrize("name", ["talos", "panda", "fixture"])
def test_link_vertices_follow_pinocchio_geometry_placements(name, load_cached, data_dir):
    robot = load_robot(data_dir / "fixture_robot.urdf") if name == "fixture" else load_cached(name)
    model, geom = robot.model, robot.collision_model
    data, gdata = model.createData(), pin.GeometryData(geom)
    for q in robot.random_configurations(3, seed=7):
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.updateGeometryPlacements(model, data, geom, gdata)
        compared = 0
        for link in robot.links:
            gids = robot.geometry_ids(link)
            if not all(isinstance(geom.geometryObjects[g].geometry, coal.BVHModelBase) for g in gids):
                continue  # primitives: covered by test_fixture_primitives_are_enclosed_by_their_vertices
            oMf = data.oMf[robot.frame_ids[link]]
            ours = robot.vertices(link) @ oMf.rotation.T + oMf.translation
            theirs = []
            for gid in gids:
                oMg = gdata.oMg[gid]
                theirs.append(np.asarray(geom.geometryObjects[gid].geometry.vertices()) @ oMg.rotation.T
                              + oMg.translation)
            np.testing.assert_allclose(ours, np.vstack(theirs), atol=1e-9)
            compared += 1
        assert compared >= 1


def test_fixture_primitives_are_enclosed_by_their_vertices(data_dir):
    robot = load_robot(data_dir / "fixture_robot.urdf")
    assert robot.links == ["base", "arm", "forearm", "slider"]
    rng = np.random.default_rng(3)
    # Points sampled inside each primitive (in the geometry frame) must lie in the hull of the vertices.
    model, geom = robot.model, robot.collision_model
    for link in robot.links:
        hull = ConvexHull(robot.vertices(link))
        for gid in robot.geometry_ids(link):
            obj = geom.geometryObjects[gid]
            g = obj.geometry
            kind = type(g).__name__
            if kind == "Box":
                local = rng.uniform(-1, 1, (500, 3)) * np.asarray(g.halfSide)
                local[:8] = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * g.halfSide
            elif kind == "Cylinder":
                ang = rng.uniform(0, 2 * np.pi, 500)
                local = np.column_stack([g.radius * np.cos(ang), g.radius * np.sin(ang),
                                         rng.uniform(-g.halfLength, g.halfLength, 500)])
            elif kind == "Sphere":
                d = rng.normal(size=(500, 3))
                local = g.radius * d / np.linalg.norm(d, axis=1, keepdims=True)
            else:
                continue
            frame = model.frames[robot.frame_ids[link]]
            link_from_geom = frame.placement.inverse() * obj.placement
            pts = local @ link_from_geom.rotation.T + link_from_geom.translation
            assert (hull.equations[:, :3] @ pts.T + hull.equations[:, 3:4]).max() <= 1e-12, (link, kind)


def test_mesh_scale_is_applied(data_dir):
    robot = load_robot(data_dir / "fixture_robot.urdf")
    mesh = trimesh.load(data_dir / "box_mesh.stl")
    # forearm: mesh scaled 2x, placed at xyz (0.05, 0, 0), rpy (0, 0.5, 0) in the link frame
    rot = pin.rpy.rpyToMatrix(0, 0.5, 0)
    expected = (2.0 * np.asarray(mesh.vertices)) @ rot.T + [0.05, 0, 0]
    ours = robot.vertices("forearm")
    assert ours.shape == expected.shape
    np.testing.assert_allclose(np.sort(ours, axis=0), np.sort(expected, axis=0), atol=1e-9)


def test_link_tree_of_panda_is_a_chain(load_cached):
    robot = load_cached("panda")
    chain = [f"panda_link{i}" for i in range(8)]
    for parent, child in itertools.pairwise(chain):
        assert robot.link_parent[child] == parent
    assert robot.link_parent["panda_link0"] is None
    # the hand hangs from link7 via the fixed link8 (no geometry): collapsed adjacency
    assert robot.link_parent["panda_link8"] == "panda_link7"
    assert robot.parent_with_geometry("panda_hand") == "panda_link7"
    assert robot.parent_with_geometry("panda_leftfinger") == "panda_hand"


def test_fixture_tree_follows_fixed_joints(data_dir):
    robot = load_robot(data_dir / "fixture_robot.urdf")
    assert robot.link_parent == {"base": None, "arm": "base", "empty": "arm", "forearm": "empty", "slider": "forearm"}
    assert robot.parent_with_geometry("forearm") == "arm"


@pytest.mark.parametrize("name", ["talos", "g1", "panda", "ur5", "fixture"])
def test_random_configurations_within_limits(name, load_cached, data_dir):
    robot = load_robot(data_dir / "fixture_robot.urdf") if name == "fixture" else load_cached(name)
    q = robot.random_configurations(500, seed=1)
    assert q.shape == (500, robot.nq) and q.dtype == np.float64
    assert np.all(q >= robot.lower - 1e-12) and np.all(q <= robot.upper + 1e-12)
    np.testing.assert_array_equal(q, robot.random_configurations(500, seed=1))
    assert not np.array_equal(q, robot.random_configurations(500, seed=2))
    for qi in q[:20]:
        # Pinocchio's own normalisation check (unit quaternions, unit (cos, sin) pairs)
        assert pin.isNormalized(robot.model, qi, 1e-9)
    # each bounded joint's samples cover its range
    for joint in robot.model.joints[1:]:
        if joint.nq == 1:
            i = joint.idx_q
            span = robot.upper[i] - robot.lower[i]
            assert q[:, i].max() - q[:, i].min() > 0.8 * span


def test_continuous_joint_samples_full_circle(data_dir):
    robot = load_robot(data_dir / "fixture_robot.urdf")
    q = robot.random_configurations(2000, seed=0)
    j = robot.model.joints[robot.model.getJointId("j2")]
    ang = np.arctan2(q[:, j.idx_q + 1], q[:, j.idx_q])
    assert ang.min() < -3.0 and ang.max() > 3.0


def test_known_robots_load(load_cached):
    for name in ("talos", "g1", "panda", "ur5"):
        robot = load_cached(name)
        assert robot.links and all(robot.vertices(link).shape[1] == 3 for link in robot.links)
    assert load_cached("talos").nq == 39 and load_cached("panda").nq == 9


def test_talos_half_sitting_reference(load_cached):
    q = load_cached("talos").reference_configuration("half_sitting")
    assert q.shape == (39,)


def test_unknown_robot_lists_known_names():
    with pytest.raises(UnknownRobotError) as err:
        load_robot("no_such_robot")
    for name in KNOWN_ROBOTS:
        assert name in str(err.value)


def test_missing_file():
    with pytest.raises(RobotFileNotFoundError, match=r"nothing_here\.urdf"):
        load_robot("/tmp/nothing_here.urdf")


@pytest.mark.parametrize("fixture", ["malformed.urdf", "dangling_joint.urdf"])
def test_malformed_urdf(fixture, data_dir):
    with pytest.raises(MalformedURDFError, match=fixture):
        load_robot(data_dir / fixture)


def test_missing_mesh_names_mesh_and_link(data_dir):
    with pytest.raises(MissingMeshError) as err:
        load_robot(data_dir / "missing_mesh.urdf")
    assert err.value.mesh == "meshes/no_such_hand.stl" and err.value.link == "hand"
    assert "no_such_hand.stl" in str(err.value) and "hand" in str(err.value)


def test_missing_srdf(data_dir):
    with pytest.raises(RobotFileNotFoundError):
        load_robot(data_dir / "fixture_robot.urdf", srdf=data_dir / "nope.srdf")


def test_errors_share_one_base():
    for cls in (MalformedURDFError, MissingMeshError, RobotFileNotFoundError, UnknownRobotError):
        assert issubclass(cls, ElcapsError)


def test_cli_bad_input_is_one_line_and_exit_2(capsys):
    from elcaps.cli.main import main

    assert main(["demo", "--robot", "no_such_robot"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown robot" in err[0]


def test_shape_packed_round_trip():
    from elcaps.geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Sphere, shape_from_dict, shape_from_packed

    rot = pin.rpy.rpyToMatrix(0.1, 0.2, 0.3)
    shapes = [Sphere([1, 2, 3], 0.1), Capsule([0, 0, 0], [0.1, 0.2, 0.3], 0.05),
              Ellipsoid([0, 1, 0], rot, [0.1, 0.2, 0.3]), EllipticalCapsule([0, 0, 1], rot, 0.2, 0.1, 0.05, 0.3)]
    rng = np.random.default_rng(0)
    pts = rng.normal(scale=0.3, size=(2000, 3)) + [0, 0.5, 0.5]
    for s in shapes:
        back = shape_from_packed(*s.packed())
        np.testing.assert_array_equal(back.contains(pts), s.contains(pts))
        assert abs(back.volume - s.volume) < 1e-15
        again = shape_from_dict(s.to_dict())
        np.testing.assert_array_equal(again.contains(pts), s.contains(pts))


def test_unknown_reference_configuration_names_the_known_ones(load_cached):
    from elcaps.errors import InvalidValueError

    robot = load_cached("talos")
    assert "half_sitting" in robot.reference_configurations()
    with pytest.raises(InvalidValueError, match="half_sitting"):
        robot.reference_configuration("no_such_posture")


def test_repr_is_one_line(load_cached):
    """``repr(robot)``: name, nq, links, pairs, the SRDF — not Pinocchio's model dump."""
    text = repr(load_cached("talos"))
    assert "\n" not in text and len(text) < 120
    assert text == "Robot('talos', nq=39, 52 links, 1326 link pairs, talos.srdf)"


# -- SRDF warnings: once per (file, kind, message) per process ------------------------------------
def _srdf_warnings(srdf, action: str, loads: int = 1) -> list[warnings.WarningMessage]:
    """The SRDF warnings of ``loads`` loads of panda with ``srdf``, in a fresh ``catch_warnings`` (as
    pytest opens one per test, which resets Python's own once-per-location registry)."""
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter(action)
        for _ in range(loads):
            load_robot("panda", srdf=srdf)
    return [w for w in rec if issubclass(w.category, (UnsafeSRDFWarning, SRDFNameWarning))]


def test_known_unsafe_srdf_warns_once_per_process(load_cached, tmp_path):
    srdf = tmp_path / "panda.srdf"
    srdf.write_bytes(load_cached("panda").srdf_path.read_bytes())  # the audited bytes, a path of its own
    assert _srdf_warnings(srdf, "ignore") == []  # hidden: not counted as shown
    first = _srdf_warnings(srdf, "default", loads=2)
    assert [w.category for w in first] == [UnsafeSRDFWarning] and str(srdf) in str(first[0].message)
    assert _srdf_warnings(srdf, "default", loads=3) == []  # the same robot again: already said
    assert len(_srdf_warnings(srdf, "always", loads=2)) == 2  # a filter that asks for every one gets it
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnsafeSRDFWarning)
        with pytest.raises(UnsafeSRDFWarning):
            load_robot("panda", srdf=srdf)
    other = tmp_path / "copy.srdf"
    other.write_bytes(srdf.read_bytes())
    assert len(_srdf_warnings(other, "default")) == 1  # another file is another warning


def test_srdf_name_warning_once_per_process(load_cached, tmp_path):
    text = load_cached("panda").srdf_path.read_text()
    srdf = tmp_path / "names.srdf"
    srdf.write_text(text.replace("</robot>", '<disable_collisions link1="panda_link1" link2="nope_link" '
                                             'reason="Never"/></robot>'))
    first = _srdf_warnings(srdf, "default")
    assert [w.category for w in first] == [SRDFNameWarning] and "nope_link" in str(first[0].message)
    assert _srdf_warnings(srdf, "default", loads=2) == []
