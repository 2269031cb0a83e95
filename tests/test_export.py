"""Exports: the URDF, MJCF and GeometryModel forms of a fitted model measure what elcaps measures.

References: coal through Pinocchio (on the exported URDF loaded back, and on ``to_geometry_model``)
and MuJoCo's ``mj_collision`` on the exported MJCF, on seeded random configurations of Panda.
"""

from __future__ import annotations

import dataclasses
import functools
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from elcaps.body import BodyModel
from elcaps.check.checker import Checker
from elcaps.export import enclosing_mesh, enclosing_tolerance, shape_tolerances, to_geometry_model
from elcaps.export.urdf import export_urdf
from elcaps.geometry.shapes import Ellipsoid, EllipticalCapsule
from elcaps.robot.files import shipped_model_path

ROT = np.array([[0.36, 0.48, -0.8], [-0.8, 0.6, 0.0], [0.48, 0.64, 0.6]])
MESHED = [Ellipsoid([0.1, 0, 0], ROT, [0.1, 0.05, 0.02]), EllipticalCapsule([0, 0, 0.1], ROT, 0.1, 0.04, 0.03, 0.2),
          EllipticalCapsule([0, 0, 0], np.eye(3), 0.02, 0.05, 0.08, 0.01)]


@functools.cache
def _fitted(mode: str):
    from elcaps.fitting import fit
    from elcaps.robot.model import load_robot

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = load_robot("panda")
        body = BodyModel.load(shipped_model_path("panda")) if mode == "shipped" else fit(robot, shapes=mode)
    return robot, body


def _link_pair_min(robot, gm, q, pairs, link_of):
    """(N, P) coal distances through Pinocchio, the smallest over each link pair's geometries."""
    data, gd = robot.model.createData(), pin.GeometryData(gm)
    # coal's GJK well below the checks' 1e-6 m (its default stops at 1e-6), but not at 1e-13: there, warm
    # started from the previous configuration, it returned 0.0 for shapes 0.52 m apart (the 66-shape panda
    # model, panda_link2_2–panda_link5_0, configuration 18 of seed 13; 6 such zeros in 300 configurations,
    # none at 1e-8 … 1e-12): coal is wrong there, not the export
    for req in gd.distanceRequests:
        req.gjk_tolerance, req.gjk_max_iterations = 1e-10, 1000
        req.epa_tolerance, req.epa_max_iterations = 1e-10, 1000
    col = {frozenset(p): k for k, p in enumerate(pairs)}
    out = np.full((len(q), len(pairs)), np.inf)
    for n, qk in enumerate(q):
        pin.computeDistances(robot.model, data, gm, gd, qk)
        for cp, res in zip(gm.collisionPairs, gd.distanceResults, strict=True):
            k = col[frozenset((link_of(cp.first), link_of(cp.second)))]
            out[n, k] = min(out[n, k], res.min_distance)
    return out


def _link_tolerance(body):
    tol = shape_tolerances(body)
    per: dict[str, float] = {}
    for ls, t in zip(body.shapes, tol, strict=True):
        per[ls.link] = max(per.get(ls.link, 0.0), t)
    return per


# -- the enclosing meshes ---------------------------------------------------------------------------
@pytest.mark.parametrize("shape", MESHED, ids=lambda s: s.kind)
@pytest.mark.parametrize("subdivisions", [1, 3])
def test_enclosing_mesh_contains_the_shape_and_stays_within_the_bound(shape, subdivisions):
    import trimesh

    verts, faces, tol = enclosing_mesh(shape, subdivisions)
    assert tol == enclosing_tolerance(shape, subdivisions) > 0
    mesh = trimesh.Trimesh(verts, faces)
    assert mesh.is_convex and mesh.is_watertight
    # the shape is inside: its support points in 2000 random directions (in its own frame) satisfy every face
    local = type(shape)(np.zeros(3), np.eye(3), *(
        (shape.radii,) if isinstance(shape, Ellipsoid) else (shape.a, shape.b, shape.c, shape.length)))
    d = np.random.default_rng(0).normal(size=(2000, 3))
    pts = np.array([local.support(v) for v in d])
    normals = mesh.face_normals
    offsets = np.einsum("ij,ij->i", normals, verts[faces[:, 0]])
    assert (pts @ normals.T - offsets).max() <= 1e-12
    # every vertex is within tol of a point of the shape (a point on the surface of a shifted ellipsoid)
    _, _, radii, half = local._frame()
    best = np.full(len(verts), np.inf)
    for shift in (-half, half):
        u = (verts - [0, 0, shift]) / radii
        on = u / np.linalg.norm(u, axis=1, keepdims=True) * radii + [0, 0, shift]
        best = np.minimum(best, np.linalg.norm(verts - on, axis=1))
    assert best.max() <= tol * (1 + 1e-12)
    assert best.max() > 0.5 * tol  # the bound is tight, not loose


# -- URDF --------------------------------------------------------------------------------------------
def _reloaded(tmp_path, mode, **kwargs):
    from elcaps.robot.model import load_robot
    from elcaps.tools.bench import mesh_geometry_model

    robot, body = _fitted(mode)
    out = export_urdf(robot, body, tmp_path / "panda_elcaps.urdf", **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        again = load_robot(out.urdf)
    gm = mesh_geometry_model(again, body.pairs)
    link_of = {g: link for link in again.links for g in again.geometry_ids(link)}.__getitem__
    return robot, body, again, gm, link_of, out


@pytest.mark.parametrize("mode", ["capsule", "sphere"])
def test_urdf_round_trip_distances_equal_elcaps_on_capsules_and_spheres(tmp_path, mode):
    robot, body, again, gm, link_of, out = _reloaded(tmp_path, mode)
    assert out.meshes == []
    assert sorted(again.links) == sorted(body.links)
    q = robot.random_configurations(40, seed=11)
    ours = Checker(robot, body).distances(q)
    pairs = Checker(robot, body).pairs
    coal_d = _link_pair_min(again, gm, q, pairs, link_of)
    apart = ours > 0
    assert apart.sum() > 200
    assert np.abs(coal_d - ours)[apart].max() <= 1e-9
    clear = np.abs(ours) > 1e-9
    assert np.array_equal((coal_d < 0)[clear], (ours < 0)[clear])


def test_urdf_keeps_visuals_and_replaces_collisions(tmp_path):
    robot, body, _again, _gm, _link_of, out = _reloaded(tmp_path, "capsule")
    before, after = ET.parse(robot.urdf_path).getroot(), ET.parse(out.urdf).getroot()
    assert ([m.get("filename") for m in before.iter("mesh") if m in set(before.iterfind(".//visual//mesh"))]
            == [m.get("filename") for m in after.iterfind(".//visual//mesh")])
    n_capsules = sum(1 for ls in body.shapes if ls.shape.length > 0)
    assert len(after.findall(".//collision/geometry/cylinder")) == n_capsules
    assert len(after.findall(".//collision/geometry/sphere")) == 2 * n_capsules + sum(
        1 for ls in body.shapes if ls.shape.length == 0)


def test_urdf_capsule_tags_option(tmp_path):
    robot, body = _fitted("capsule")
    out = export_urdf(robot, body, tmp_path / "tags.urdf", capsule_tags=True)
    root = ET.parse(out.urdf).getroot()
    caps = root.findall(".//collision/geometry/capsule")
    assert len(caps) == sum(1 for ls in body.shapes if ls.shape.length > 0)
    assert not root.findall(".//collision/geometry/cylinder")
    lengths = sorted(float(c.get("length")) for c in caps)
    assert np.allclose(lengths, sorted(ls.shape.length for ls in body.shapes if ls.shape.length > 0), atol=1e-15)


def test_urdf_meshed_shapes_coal_never_closer_than_the_bound(tmp_path):
    robot, body, again, gm, link_of, out = _reloaded(tmp_path, "shipped")
    assert len(out.meshes) == len(body.shapes)
    assert all(p.parent == out.urdf.parent / "panda_elcaps_meshes" for p in out.meshes)
    tol = _link_tolerance(body)
    q = robot.random_configurations(15, seed=12)
    checker = Checker(robot, body)
    ours = checker.distances(q)
    bound = np.array([tol[a] + tol[b] for a, b in checker.pairs])
    coal_d = _link_pair_min(again, gm, q, checker.pairs, link_of)
    apart = ours > bound  # the meshes are then apart too: coal's mesh distance is the solids' distance
    assert apart.sum() > 50
    err = (coal_d - ours)[apart]
    assert err.min() >= -np.broadcast_to(bound, ours.shape)[apart].max() - 1e-9
    assert np.all(coal_d[apart] >= (ours - bound)[apart] - 1e-9)
    assert np.all(coal_d[apart] <= ours[apart] + 1e-9)  # the meshes enclose the shapes


# -- Pinocchio GeometryModel -------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["capsule", "ellipsoid", "shipped"])
def test_to_geometry_model_distances_equal_checker(mode):
    robot, body = _fitted(mode)
    gm = to_geometry_model(robot, body)
    checker = Checker(robot, body)
    assert len(gm.collisionPairs) == checker.n_shape_pairs
    names = [g.name.rsplit("_", 1)[0] for g in gm.geometryObjects]
    q = robot.random_configurations(30, seed=13)
    ours = checker.distances(q)
    coal_d = _link_pair_min(robot, gm, q, checker.pairs, names.__getitem__)
    apart = ours > 0
    if mode == "capsule":
        assert np.abs(coal_d - ours)[apart].max() <= 1e-9
    elif mode == "ellipsoid":  # coal's GJK on ellipsoids stops at its default tolerance
        assert np.abs(coal_d - ours)[apart].max() <= 1e-6
    else:
        tol = _link_tolerance(body)
        bound = np.array([tol[a] + tol[b] for a, b in checker.pairs])
        assert np.all(coal_d[apart] <= ours[apart] + 1e-6)
        assert np.all((coal_d - ours + bound)[apart] >= -1e-6)


# -- MJCF --------------------------------------------------------------------------------------------
def _mujoco_hits(robot, body, q):
    """Whether MuJoCo finds a contact in the exported MJCF at each configuration (the benchmark's loop)."""
    pytest.importorskip("mujoco")
    from elcaps.tools.bench_mujoco import mujoco_loop

    run, hits = mujoco_loop(robot, body, q)
    run()
    return hits


def _check_mjcf_agreement(mode, n, seed):
    robot, body = _fitted(mode)
    q = robot.random_configurations(n, seed=seed)
    checker = Checker(robot, body)
    ours = np.asarray(checker.in_collision(q))
    assert 0.1 < ours.mean() < 0.9
    theirs = _mujoco_hits(robot, body, q)
    if mode == "capsule":
        assert np.array_equal(theirs, ours)
    else:  # MuJoCo's convex solver on ellipsoids: disagreements only within its 1e-6 tolerance of contact
        d = checker.min_distance(q[theirs != ours])
        assert np.all(np.abs(d) < 1e-6)


@pytest.mark.parametrize("mode", ["capsule", "ellipsoid"])
def test_mjcf_mj_collision_agrees_with_in_collision(mode):
    _check_mjcf_agreement(mode, 300, seed=21)


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["capsule", "ellipsoid"])
def test_mjcf_mj_collision_agrees_with_in_collision_10000(mode):
    _check_mjcf_agreement(mode, 10000, seed=22)


def test_mjcf_meshed_elliptical_capsules_disagree_only_within_the_bound():
    robot, body = _fitted("shipped")
    q = robot.random_configurations(300, seed=23)
    checker = Checker(robot, body)
    ours = np.asarray(checker.in_collision(q))
    theirs = _mujoco_hits(robot, body, q)
    assert not np.any(ours & ~theirs)  # the meshes enclose the shapes: no collision of elcaps is missed
    tol = _link_tolerance(body)
    bound = max(tol[a] + tol[b] for a, b in checker.pairs)
    assert np.all(checker.min_distance(q[theirs & ~ours]) < bound)


def test_mjcf_excludes_exactly_the_inactive_pairs():
    mujoco = pytest.importorskip("mujoco")
    from elcaps.export.mjcf import mjcf_text

    robot, body = _fitted("capsule")
    fewer = body.with_pairs(body.pairs[::2])
    q = robot.random_configurations(300, seed=24)
    ours = np.asarray(Checker(robot, fewer).in_collision(q))
    assert np.array_equal(_mujoco_hits(robot, fewer, q), ours)
    assert mujoco.MjModel.from_xml_string(mjcf_text(robot, fewer)).nexclude > 0


def test_mjcf_nearly_zero_length_capsule_becomes_its_enclosing_sphere():
    """g1's fit has capsules 1e-17 m long, which MuJoCo refuses ("fromto points too close")."""
    mujoco = pytest.importorskip("mujoco")
    from elcaps.body import LinkShape
    from elcaps.export.mjcf import MIN_FROMTO, mjcf_text
    from elcaps.geometry.shapes import Capsule

    robot, body = _fitted("capsule")
    first = body.shapes[0]
    p0 = np.array([0.01, -0.02, 0.03])
    tiny = Capsule(p0, p0 + np.array([1e-17, 0.0, 0.0]), 0.05)
    assert 0 < tiny.length < MIN_FROMTO
    model = dataclasses.replace(body, shapes=[LinkShape(first.link, tiny), *body.shapes[1:]])
    m = mujoco.MjModel.from_xml_string(mjcf_text(robot, model))
    g = m.geom(f"{first.link}_0")
    assert int(g.type[0]) == int(mujoco.mjtGeom.mjGEOM_SPHERE)
    assert g.size[0] >= tiny.radius + 0.5 * tiny.length
    q = robot.random_configurations(300, seed=25)
    assert np.array_equal(_mujoco_hits(robot, model, q), np.asarray(Checker(robot, model).in_collision(q)))


# -- SRDF and the command line ----------------------------------------------------------------------
def test_cli_export_srdf_round_trips_the_active_pairs(tmp_path, capsys):
    from elcaps.cli.main import main
    from elcaps.robot.model import load_robot
    from elcaps.robot.structure import default_pairs

    _robot, body = _fitted("shipped")
    out = tmp_path / "panda.srdf"
    assert main(["export", "panda", "--model", "shipped", "--to", "srdf", "-o", str(out)]) == 0
    again = load_robot("panda", srdf=out, accept_srdf=True)
    assert sorted(map(sorted, default_pairs(again))) == sorted(map(sorted, body.pairs))
    assert main(["export", "panda", "--model", "shipped", "--to", "mjcf", "-o", str(tmp_path / "p.xml")]) == 0
    assert main(["export", "panda", "--model", "shipped", "--to", "urdf", "-o", str(tmp_path / "p.urdf")]) == 0
    assert len(list((tmp_path / "p_meshes").iterdir())) == len(body.shapes)
    assert "within" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["export", "panda", "--to", "step", "-o", str(tmp_path / "x")])
    assert exc.value.code == 2
