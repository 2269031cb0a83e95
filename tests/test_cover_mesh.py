"""``fit(robot, cover="mesh")``: shapes that contain every triangle of the mesh, not its hull.

- every triangle of every collision mesh lies in one shape of its link: checked here from the
  meshes themselves (coal's triangles, not :func:`elcaps.fitting.cover.link_pieces`), on the
  three vertices and on random points of each triangle;
- the mesh cover rejects no more free configurations than the hull fit, with 0 false negatives
  (coal on the meshes decides the truth; panda and ur5 here, talos and g1 under ``slow``);
- the model file records the cover; an old file means "hull"; ``Checker(exact="hulls")`` refuses
  a mesh-cover model, ``exact="meshes"`` agrees with coal on it.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from elcaps.body import BodyModel
from elcaps.check.checker import Checker
from elcaps.errors import InvalidValueError, ModelFormatError
from elcaps.fitting import fit
from elcaps.robot.mesh_oracle import MeshOracle
from elcaps.robot.model import load_robot
from elcaps.validation.validate import checker_distances

SAMPLES = 300
SEED = 7


def _robot(name: str):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_robot(name)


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


def _check_triangles(robot, body: BodyModel) -> None:
    rng = np.random.default_rng(0)
    for link in robot.links:
        shapes = body.shapes_of(link)
        for tri in _triangles(robot, link):
            inside = np.stack([np.stack([s.contains(tri[:, k]) for k in range(3)], axis=1).all(axis=1)
                               for s in shapes])  # (S, T): all three vertices in shape s
            assert inside.any(axis=0).all(), f"{link}: {int((~inside.any(axis=0)).sum())} triangles in no shape"
            owner = inside.argmax(axis=0)
            w = rng.dirichlet(np.ones(3), size=len(tri))  # a random point of each triangle
            pts = np.einsum("tk,tkj->tj", w, tri)
            for s, shape in enumerate(shapes):
                sel = owner == s
                assert np.all(shape.contains(pts[sel])), f"{link}: a triangle point outside its shape"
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
