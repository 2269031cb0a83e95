"""``fit(robot, cover="mesh")``: shapes that contain every triangle of the mesh, not its hull.

- every triangle of every collision mesh lies in the union of its link's shapes: each piece (a
  triangle, long ones halved) has its three vertices in one shape, the pieces tile the meshes
  (same area), and random points of coal's own triangles lie inside;
- the mesh cover rejects no more free configurations than the hull fit, with 0 false negatives
  (coal on the meshes decides the truth; panda and ur5 here, talos and g1 under ``slow``);
- the model file records the cover; an old file means "hull"; ``Checker(exact="hulls")`` refuses
  a mesh-cover model, ``exact="meshes"`` agrees with coal on it.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from elcaps.body import BodyModel
from elcaps.check.checker import Checker
from elcaps.errors import InvalidValueError, ModelFormatError
from elcaps.fitting import fit
from elcaps.fitting.cover import link_pieces, uncovered_pieces
from elcaps.robot.mesh_oracle import MeshOracle
from elcaps.validation.validate import checker_distances
from helpers import quiet_robot

SAMPLES = 300
SEED = 7


_robot = quiet_robot


_CACHE: dict[str, tuple] = {}


def _fits(name: str):
    if name not in _CACHE:
        robot = _robot(name)
        _CACHE[name] = (robot, fit(robot), fit(robot, cover="mesh", refine=1))
    return _CACHE[name]


def _triangles(robot, link: str) -> list[np.ndarray]:
    """(T, 3, 3) triangles of each mesh of ``link`` in the link frame, read from coal."""
    out = []
    model = robot.model
    frame = model.frames[robot.frame_ids[link]]
    for gid in robot.geometry_ids(link):
        obj = robot.collision_model.geometryObjects[gid]
        g = obj.geometry
        if not hasattr(g, "tri_indices"):
            continue
        m = frame.placement.inverse() * obj.placement
        verts = np.asarray(g.vertices()) @ m.rotation.T + m.translation
        tris = np.array([[t[0], t[1], t[2]] for t in (g.tri_indices(i) for i in range(g.num_tris))])
        out.append(verts[tris])
    return out


def _area(tri: np.ndarray) -> float:
    return float(np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum() / 2)


def _check_triangles(robot, body: BodyModel) -> None:
    """Every triangle of every mesh inside the union: the certificate (each piece — a triangle, or
    a half of a long one — has its three vertices in one shape), checked again from coal's own
    triangles at random points of each, and the pieces' area equals the meshes' (they tile them)."""
    rng = np.random.default_rng(0)
    for link in robot.links:
        shapes = body.shapes_of(link)
        pieces = link_pieces(robot, link)
        assert len(uncovered_pieces(shapes, pieces)) == 0, link
        tris = _triangles(robot, link)
        if tris:
            mesh_area = sum(_area(t) for t in tris)
            piece_area = _area(pieces.vertices[pieces.triangles])
            assert piece_area == pytest.approx(mesh_area, rel=1e-9), link
        for tri in tris:
            w = rng.dirichlet(np.ones(3), size=(len(tri), 8))  # 8 random points of each triangle
            pts = np.einsum("tsk,tkj->tsj", w, tri).reshape(-1, 3)
            pts = np.vstack([pts, tri.reshape(-1, 3)])
            inside = np.any([s.contains(pts) for s in shapes], axis=0)
            assert inside.all(), f"{link}: {int((~inside).sum())} mesh points outside every shape"
        assert np.all(np.any([s.contains(robot.vertices(link)) for s in shapes], axis=0))


def _rejection(robot, body: BodyModel, Q: np.ndarray, mesh: np.ndarray) -> int:
    hit = checker_distances(robot, body, Q, cutoff=1e-3) <= 0.0
    assert not np.any(mesh & ~hit), "a mesh collision missed by the shapes"
    return int(hit[~mesh.any(axis=1)].any(axis=1).sum())


def _compare(name: str) -> None:
    robot, hull, mesh_fit = _fits(name)
    assert mesh_fit.cover == "mesh" and hull.cover == "hull"
    _check_triangles(robot, mesh_fit)
    pairs = [tuple(p) for p in hull.pairs]
    assert sorted(map(tuple, mesh_fit.pairs)) == sorted(pairs)
    Q = robot.random_configurations(SAMPLES, seed=SEED)
    mesh = MeshOracle(robot, pairs).collisions(Q)
    rej_mesh = _rejection(robot, mesh_fit.with_pairs(pairs), Q, mesh)
    rej_hull = _rejection(robot, hull, Q, mesh)
    assert rej_mesh <= rej_hull, f"{name}: cover='mesh' rejects {rej_mesh} free configurations, hull fit {rej_hull}"


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_mesh_cover_encloses_triangles_and_rejects_less(name):
    _compare(name)


@pytest.mark.slow
@pytest.mark.heavy  # mesh-cover fits of talos and g1 take 10-15 min each: out of CI's budget
@pytest.mark.parametrize("name", ["talos", "g1"])
def test_mesh_cover_humanoids(name):
    _compare(name)


def test_mesh_cover_model_file_and_exact_tiers(tmp_path):
    robot, hull, body = _fits("ur5")
    path = body.save(tmp_path / "ur5_mesh.json")
    loaded = BodyModel.load(path)
    assert loaded.cover == "mesh" and loaded.fit["cover"] == "mesh"
    doc = json.loads(path.read_text())
    del doc["fit"]["cover"]  # a file written before the field: its shapes contain the hulls
    assert BodyModel.from_dict(doc).cover == "hull"
    doc["fit"]["cover"] = "surface"
    with pytest.raises(ModelFormatError, match="cover"):
        BodyModel.from_dict(doc)
    with pytest.raises(InvalidValueError, match="exact"):
        Checker(robot, loaded, exact="hulls")
    Checker(robot, hull, exact="hulls")  # a hull cover keeps the hull tier
    Q = robot.random_configurations(200, seed=SEED + 1)
    truth = MeshOracle(robot, [tuple(p) for p in loaded.pairs]).collisions(Q).any(axis=1)
    assert truth.any() and not truth.all()
    np.testing.assert_array_equal(Checker(robot, loaded, exact="meshes").in_collision(Q), truth)


def test_bad_cover_is_refused():
    robot = _robot("ur5")
    with pytest.raises(InvalidValueError, match="cover"):
        fit(robot, cover="surface")


def test_cli_fit_cover_mesh_and_exact_hulls_refused(tmp_path, capsys):
    from elcaps.cli.main import main

    out = tmp_path / "ur5_mesh.json"
    assert main(["fit", "ur5", "-o", str(out), "--json", "--cover", "mesh"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["fit"]["cover"] == "mesh" and BodyModel.load(out).cover == "mesh"
    assert main(["check", "ur5", "--model", str(out), "--random", "3", "--exact", "hulls"]) == 2
    err = [line for line in capsys.readouterr().err.strip().splitlines() if "warning:" not in line]
    assert len(err) == 1 and "exact" in err[0] and "cover='mesh'" in err[0]
    assert main(["check", "ur5", "--model", str(out), "--random", "3", "--exact", "meshes", "--json"]) == 0
