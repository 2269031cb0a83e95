"""``elcaps validate``: the coal mesh oracle, the counts, the enclosure checks, the report and the CLI.

The engine (:func:`validate_models`) is also run with a stand-in written here — one enclosing
sphere per link, distances in numpy through Pinocchio's placements — so that the statistics are
tested against something independent of the fitter and the compiled checker.
"""

from __future__ import annotations

import json
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from elcaps.body import BodyModel, LinkShape
from elcaps.geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Sphere
from elcaps.robot.mesh_oracle import MeshOracle
from elcaps.robot.structure import default_pairs
from elcaps.scale import run_configurations
from elcaps.validation.validate import confusion, validate_models, vertex_enclosure


# -- stand-in: one bounding sphere per link, numpy distances ---------------------------------------
def sphere_model(robot, scale: float = 1.0) -> BodyModel:
    shapes = []
    for link in robot.links:
        v = robot.vertices(link)
        center = (v.min(axis=0) + v.max(axis=0)) / 2
        radius = float(np.linalg.norm(v - center, axis=1).max())
        shapes.append(LinkShape(link, Sphere(center, radius * scale)))
    return BodyModel(robot.name, str(robot.urdf_path), shapes, default_pairs(robot), {"method": "test spheres"})


def sphere_distances(robot, body, Q, cutoff=None) -> np.ndarray:
    """Signed distance between the (single) spheres of each pair, (N, nq) -> (N, P)."""
    out = np.empty((len(Q), len(body.pairs)))
    if cutoff is not None:
        return np.minimum(sphere_distances(robot, body, Q), cutoff)
    for i, q in enumerate(Q):
        pose = robot.link_placements(q)
        world = {}
        for link in body.links:
            (s,) = body.shapes_of(link)
            world[link] = (pose[link].rotation @ s.center + pose[link].translation, s.radius)
        for k, (a, b) in enumerate(body.pairs):
            (ca, ra), (cb, rb) = world[a], world[b]
            out[i, k] = np.linalg.norm(ca - cb) - ra - rb
    return out


@pytest.fixture(scope="module")
def panda(load_cached):
    return load_cached("panda")


@pytest.fixture(scope="module")
def sphere_result(panda):
    return validate_models(panda, {"spheres": sphere_model(panda), "half": sphere_model(panda, 0.5)},
                           samples=200, seed=3, distance_samples=40, mesh_distance_samples=2,
                           distance_function=sphere_distances)


# -- the oracle against coal called directly ------------------------------------------------------
def _placements(robot, q):
    data, gdata = robot.model.createData(), pin.GeometryData(robot.collision_model)
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gdata, q)
    return [coal.Transform3s(m.rotation, m.translation) for m in gdata.oMg]


@pytest.mark.parametrize(("name", "n"), [("panda", 60), ("talos", 6)])
def test_oracle_collisions_match_coal_per_geometry_pair(name, n, load_cached):
    robot = load_cached(name)
    pairs = default_pairs(robot)
    oracle = MeshOracle(robot, pairs)
    Q = robot.random_configurations(n, seed=11)
    got = oracle.collisions(Q)
    geoms = robot.collision_model.geometryObjects
    for i, q in enumerate(Q):
        tf = _placements(robot, q)
        for k, (a, b) in enumerate(pairs):
            hit = False
            for ga in robot.geometry_ids(a):
                for gb in robot.geometry_ids(b):
                    res = coal.CollisionResult()
                    coal.collide(geoms[ga].geometry, tf[ga], geoms[gb].geometry, tf[gb], coal.CollisionRequest(), res)
                    hit |= res.isCollision()
            assert got[i, k] == hit, (i, a, b)
    assert got.any(), "random configurations should make some pairs collide"


def test_oracle_hull_distance_bounds_mesh_distance(panda):
    pairs = default_pairs(panda)
    oracle = MeshOracle(panda, pairs)
    Q = panda.random_configurations(4, seed=5)
    hull, mesh, hit = oracle.hull_distances(Q), oracle.mesh_distances(Q), oracle.collisions(Q)
    assert hull.shape == mesh.shape == (4, len(pairs))
    assert np.all(hull <= mesh + 1e-9)  # each hull contains its mesh
    assert np.all(mesh >= 0) and np.all(mesh[hit] == 0) and np.all(hull[hit] <= 1e-9)
    assert np.all(mesh[~hit] > 0)
    # hull distance against a direct coal call on the hulls of the raw vertices
    tf = _placements(panda, Q[0])
    geoms = panda.collision_model.geometryObjects
    meshes_only = [all(isinstance(geoms[g].geometry, coal.BVHModelBase)
                       for g in panda.geometry_ids(a) + panda.geometry_ids(b)) for a, b in pairs]
    k = int(np.argmax(np.where(meshes_only, hull[0], -np.inf)))
    expected = np.inf
    for ga in panda.geometry_ids(pairs[k][0]):
        for gb in panda.geometry_ids(pairs[k][1]):
            ha, hb = (coal.Convex.convexHull(_vec(geoms[g].geometry.vertices()), False, None) for g in (ga, gb))
            req = coal.DistanceRequest()
            req.gjk_tolerance = 1e-12
            req.gjk_convergence_criterion = coal.GJKConvergenceCriterion.DualityGap
            req.gjk_convergence_criterion_type = coal.GJKConvergenceCriterionType.Absolute
            expected = min(expected, coal.distance(ha, tf[ga], hb, tf[gb], req, coal.DistanceResult()))
    assert hull[0, k] == pytest.approx(expected, abs=1e-9)


def test_oracle_hull_distance_survives_gjk_failure(load_cached):
    # coal's GJK with an absolute 1e-12 gap reports 0 for these hulls about 1.06 m apart
    talos = load_cached("talos")
    q = talos.random_configurations(5000, seed=0)[226:227]
    oracle = MeshOracle(talos, [("gripper_right_base_link", "leg_right_4_link")])
    hull, mesh = oracle.hull_distances(q)[0, 0], oracle.mesh_distances(q)[0, 0]
    # the configuration of the original report (1.06 m apart) moved when sampling became prefix-stable;
    # the bound still holds on the configuration drawn now
    assert mesh > 0.1 and mesh - 1e-6 <= hull <= mesh + 1e-9


def _vec(points):
    out = coal.StdVec_Vec3s()
    out.extend(list(np.asarray(points, dtype=np.float64).reshape(-1, 3)))
    return out


# -- counts and enclosure --------------------------------------------------------------------------
def test_confusion_counts_by_hand():
    rng = np.random.default_rng(0)
    mesh, shapes = rng.random((50, 7)) < 0.3, rng.random((50, 7)) < 0.5
    got = confusion(mesh, shapes)
    for k in range(7):
        fn = sum(m and not s for m, s in zip(mesh[:, k], shapes[:, k], strict=True))
        fp = sum(s and not m for m, s in zip(mesh[:, k], shapes[:, k], strict=True))
        tp = sum(m and s for m, s in zip(mesh[:, k], shapes[:, k], strict=True))
        assert list(got[k]) == [fn, fp, tp, 50 - fn - fp - tp]


@pytest.mark.parametrize("kind", ["sphere", "capsule", "ellipsoid", "elliptical_capsule"])
def test_vertex_enclosure_counts_outside_points(panda, kind):
    body = sphere_model(panda)
    link = panda.links[2]
    v = panda.vertices(link)
    c = v.mean(axis=0)
    r = float(np.linalg.norm(v - c, axis=1).max())
    shape = {
        "sphere": Sphere(c, r), "capsule": Capsule(c - [0, 0, 0.01], c + [0, 0, 0.01], r),
        "ellipsoid": Ellipsoid(c, np.eye(3), [r, r, r]),
        "elliptical_capsule": EllipticalCapsule(c, np.eye(3), r, r, r, 0.02),
    }[kind]
    shrunk = {"sphere": Sphere(c, r / 2), "capsule": Capsule(shape.p0, shape.p1, r / 2) if kind == "capsule" else None,
              "ellipsoid": Ellipsoid(c, np.eye(3), [r / 2] * 3),
              "elliptical_capsule": EllipticalCapsule(c, np.eye(3), r / 2, r / 2, r / 2, 0.02)}[kind]
    others = [s for s in body.shapes if s.link != link]
    total, outside, links, excess = vertex_enclosure(panda, BodyModel("p", "", [*others, LinkShape(link, shape)]))
    assert outside == 0 and links == {} and excess <= 1e-9
    assert total == sum(len(panda.vertices(l)) for l in panda.links)
    bad = BodyModel("p", "", [*others, LinkShape(link, shrunk)])
    _, outside, links, excess = vertex_enclosure(panda, bad)
    expected = int(np.count_nonzero(shrunk.signed_distance_bound(v) > 1e-9))
    assert outside == expected > 0 and links == {link: expected} and excess > 0
    # a link without shapes counts all its vertices as outside
    _, outside, links, _ = vertex_enclosure(panda, BodyModel("p", "", others))
    assert links == {link: len(v)}


# -- the engine with the stand-in ------------------------------------------------------------------
def test_enclosing_spheres_pass(sphere_result, panda):
    f = sphere_result.fits["spheres"]
    assert f.passed and f.false_negatives == 0 and f.enclosure == 1.0 and f.distance_violations == 0
    assert f.counts.sum() == 200 * len(default_pairs(panda))
    assert f.true_positives == round(sphere_result.mesh_collision_rate * f.counts.sum())
    assert f.false_positives > 0  # spheres are loose
    assert len(f.hull_gaps) > 0 and np.all(f.hull_gaps <= 1e-9) and f.gap_p95 <= 0
    assert len(f.mesh_gaps) > 0 and np.all(f.mesh_gaps <= 1e-9)


def test_shrunken_spheres_fail(sphere_result):
    f, good = sphere_result.fits["half"], sphere_result.fits["spheres"]
    assert not f.passed and not sphere_result.passed
    assert f.false_negatives > 0 and f.enclosure < 1.0 and f.distance_violations > 0
    # same configurations and pairs: the meshes' verdicts agree between fits
    assert np.array_equal(f.counts[:, 0] + f.counts[:, 2], good.counts[:, 0] + good.counts[:, 2])
    assert f.false_positives <= good.false_positives


def test_counts_match_direct_comparison(sphere_result, panda):
    body = sphere_model(panda)
    Q = run_configurations(panda, 200, seed=3)  # the run's configurations, shard after shard
    shapes = sphere_distances(panda, body, Q) <= 0
    mesh = MeshOracle(panda, body.pairs).collisions(Q)
    assert np.array_equal(sphere_result.fits["spheres"].counts, confusion(mesh, shapes))
    cfg = sphere_result.to_dict()["fits"]["spheres"]["configurations"]
    assert cfg["false_positives"] == int(np.sum(shapes.any(1) & ~mesh.any(1)))
    assert cfg["true_positives"] == int(np.sum(shapes.any(1) & mesh.any(1)))


def test_result_json_keys(sphere_result):
    doc = json.loads(json.dumps(sphere_result.to_dict()))
    assert {"robot", "samples", "fits", "time", "passed"} <= set(doc)
    assert doc["robot"] == "panda" and doc["samples"] == 200
    for f in doc["fits"].values():
        assert {"false_negatives", "false_positives", "true_positives", "true_negatives", "enclosure",
                "gap_median", "gap_p95", "configurations", "pairs"} <= set(f)
        assert sum(f[k] for k in ("false_negatives", "false_positives", "true_positives", "true_negatives")) \
            == 200 * doc["pairs"]


def test_report_files_written_atomically(sphere_result, tmp_path):
    from elcaps.validation.report import write_report

    paths = write_report(sphere_result, tmp_path / "rep")
    names = sorted(p.name for p in (tmp_path / "rep").iterdir())
    assert names == ["false_positives.png", "gaps.png", "validation.json", "validation.md"]  # no temp files
    for key in ("gaps", "false_positives"):
        assert paths[key].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = paths["markdown"].read_text()
    assert "gaps.png" in text and "false_positives.png" in text and "| half | **no** |" in text
    assert json.loads(paths["json"].read_text())["fits"]["spheres"]["passed"] is True


def test_bad_arguments(panda):
    from elcaps.errors import InvalidValueError, UnknownLinkError

    body = sphere_model(panda)
    with pytest.raises(InvalidValueError):
        validate_models(panda, {"s": body}, samples=0, distance_function=sphere_distances)
    with pytest.raises(UnknownLinkError):
        validate_models(panda, {"s": body.with_pairs([("panda_link0", "nope")])}, samples=2,
                        distance_function=sphere_distances)


# -- the real pipeline: fitter + compiled checker, through the CLI ---------------------------------
def test_checker_distances_match_stand_in(panda):
    from elcaps.validation.validate import checker_distances

    body = sphere_model(panda)
    Q = panda.random_configurations(30, seed=2)
    assert np.allclose(checker_distances(panda, body, Q), sphere_distances(panda, body, Q), atol=1e-9)


def _scaled(shape, s: float):
    if isinstance(shape, Sphere):
        return Sphere(shape.center, shape.radius * s)
    if isinstance(shape, Capsule):
        return Capsule(shape.p0, shape.p1, shape.radius * s)
    if isinstance(shape, Ellipsoid):
        return Ellipsoid(shape.center, shape.rotation, shape.radii * s)
    return EllipticalCapsule(shape.center, shape.rotation, shape.a * s, shape.b * s, shape.c * s, shape.length)


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_cli_fitted_model_passes_and_shrunken_fails(robot, tmp_path, capsys):
    from elcaps.cli.main import main
    from elcaps.fitting import fit
    from elcaps.robot.model import load_robot

    r = load_robot(robot)
    body = fit(r)
    good = tmp_path / "good.json"
    body.save(good)
    shrunk = BodyModel(body.robot, body.urdf, [LinkShape(s.link, _scaled(s.shape, 0.5)) for s in body.shapes],
                       body.pairs, body.fit)
    bad = tmp_path / "bad.json"
    shrunk.save(bad)
    common = ["validate", robot, "--samples", "200", "--distance-samples", "20", "--json", "--no-progress"]

    assert main([*common, "--model", str(good)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["fits"]) == {"model", "capsule"}
    for f in doc["fits"].values():
        assert f["false_negatives"] == 0 and f["enclosure"] == 1.0 and f["passed"]

    assert main([*common, "--model", str(bad), "--report", str(tmp_path / "rep")]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["fits"]["model"]["false_negatives"] > 0 and doc["fits"]["model"]["enclosure"] < 1.0
    assert (tmp_path / "rep" / "validation.md").is_file()


def test_cli_auto_fit_json_keys(capsys):
    from elcaps.cli.main import main

    assert main(["validate", "ur5", "--samples", "100", "--distance-samples", "10", "--json", "--no-progress"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {"robot", "samples", "fits", "time"} <= set(doc)
    assert set(doc["fits"]) == {"auto", "capsule"}


def test_cli_bad_input_exit_2(tmp_path, capsys):
    from elcaps.cli.main import main

    assert main(["validate", "no-such-robot", "--json"]) == 2
    assert main(["validate", "ur5", "--model", str(tmp_path / "missing.json")]) == 2
    Path(tmp_path / "junk.json").write_text("{not json")
    assert main(["validate", "ur5", "--model", str(tmp_path / "junk.json")]) == 2
    with pytest.raises(SystemExit) as exc:
        main(["validate", "ur5", "--samples", "-3"])
    assert exc.value.code == 2
    capsys.readouterr()


@pytest.mark.slow
def test_paper_humanoid_auto_fit_has_no_false_negative_and_fewer_false_positives():
    from elcaps.robot.model import load_robot
    from elcaps.validation.validate import validate

    # accept_disabled: the paper's Table I pairs leave out pairs whose meshes collide now and then
    # (counted in result.switched_off; docs/validation.md), so only the shapes are judged here
    result = validate(load_robot("paper-humanoid"), samples=1000, seed=4, distance_samples=50, accept_disabled=True)
    auto, capsule = result.fits["auto"], result.fits["capsule"]
    assert result.passed and auto.false_negatives == 0 == capsule.false_negatives
    assert auto.enclosure == 1.0 == capsule.enclosure
    # the paper's claim, in general form: elliptical shapes flag fewer free pairs than circular capsules
    assert auto.false_positives < capsule.false_positives
    assert np.array_equal(auto.counts[:, 0] + auto.counts[:, 2], capsule.counts[:, 0] + capsule.counts[:, 2])


# -- the two kinds of miss and the free rejection, against coal called directly ---------------------
def _coal_link_pair_hits(robot, Q):
    """{frozenset(link pair): (N,) bool} from pin.computeCollisions on every geometry pair."""
    geom = robot.collision_model.copy()
    n_geom = len(geom.geometryObjects)
    for i in range(n_geom):  # every geometry pair (addAllCollisionPairs skips same-joint ones)
        for j in range(i + 1, n_geom):
            geom.addCollisionPair(pin.CollisionPair(i, j))
    data, gdata = robot.model.createData(), pin.GeometryData(geom)
    link_of = {g: robot.model.frames[o.parentFrame].name for g, o in enumerate(geom.geometryObjects)}
    out: dict[frozenset, np.ndarray] = {}
    for i, q in enumerate(Q):
        pin.computeCollisions(robot.model, data, geom, gdata, q, False)
        for k, cp in enumerate(geom.collisionPairs):
            a, b = link_of[cp.first], link_of[cp.second]
            if a == b:
                continue
            hit = out.setdefault(frozenset((a, b)), np.zeros(len(Q), dtype=bool))
            hit[i] |= gdata.collisionResults[k].isCollision()
    return out


@pytest.fixture(scope="module")
def panda_srdf_accepted():
    return load_robot_accepting("panda")


def load_robot_accepting(name):
    import warnings

    from elcaps.robot.model import load_robot

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_robot(name, accept_srdf=True)


def test_switched_off_and_free_rejection_counts_match_coal(panda_srdf_accepted):
    from elcaps.robot.structure import all_pairs, direct_adjacent_pairs, rigid_pairs

    robot = panda_srdf_accepted
    body = sphere_model(robot, 0.5)  # pairs: the SRDF followed exactly (link5–hand/link7 off)
    assert ("panda_link5", "panda_hand") not in body.pairs
    n, seed = 150, 21
    result = validate_models(robot, {"half": body}, samples=n, seed=seed, distance_samples=0,
                             distance_function=sphere_distances)
    Q = run_configurations(robot, n, seed)
    coal_hits = _coal_link_pair_hits(robot, Q)
    active = {frozenset(p) for p in body.pairs}
    off = [p for p in all_pairs(robot) if frozenset(p) not in active]
    design = {frozenset(p) for p in direct_adjacent_pairs(robot) + rigid_pairs(robot)}
    none = np.zeros(n, dtype=bool)
    missed = none.copy()
    for p in off:
        hit = coal_hits.get(frozenset(p), none)
        if frozenset(p) not in design and not hit.all():
            missed |= hit
    so = result.switched_off
    assert so.pairs == off
    assert [int(k) for k in so.collisions] == [int(coal_hits.get(frozenset(p), none).sum()) for p in off]
    f = result.fits["half"]
    assert f.missed_switched_off == so.rest_configs == int(missed.sum()) > 0  # link5–hand folds in 150 samples
    assert not f.passed and not result.passed
    # free rejection: configurations free on the meshes of the active pairs that the spheres reject
    mesh_any = np.any([coal_hits.get(frozenset(p), none) for p in body.pairs], axis=0)
    shape_hit = sphere_distances(robot, body, Q) <= 0
    assert f.free_configs == int((~mesh_any).sum())
    assert f.free_rejected == int((~mesh_any & shape_hit.any(axis=1)).sum())
    assert f.switched_off_called_free == int((missed & ~shape_hit.any(axis=1)).sum())
    top = f.free_rejection_pairs[0]
    k = body.pairs.index(tuple(top["pair"]))
    assert top["jointly"] == int((~mesh_any & shape_hit[:, k]).sum()) == shape_hit[~mesh_any].sum(axis=0).max()
    alone = ~mesh_any & shape_hit[:, k] & (shape_hit.sum(axis=1) == 1)
    assert top["alone"] == int(alone.sum())
    # accepting the switched-off pairs: counted, not a failure
    accepted = validate_models(robot, {"half": body}, samples=n, seed=seed, distance_samples=0,
                               distance_function=sphere_distances, accept_disabled=True)
    assert accepted.fits["half"].missed_switched_off == f.missed_switched_off and accepted.passed == (
        f.false_negatives == 0 and f.vertices_outside == 0 and f.distance_violations == 0)
    doc = result.to_dict()
    assert doc["switched_off"]["missed_configurations"] == f.missed_switched_off
    assert list(doc["fits"]["half"])[:2] == ["free_rejection", "free_rejection_pairs"]


def test_report_leads_with_free_rejection_and_names_missed_pairs(panda_srdf_accepted, tmp_path):
    from elcaps.validation.report import write_report

    robot = panda_srdf_accepted
    result = validate_models(robot, {"half": sphere_model(robot, 0.5)}, samples=120, seed=21, distance_samples=5,
                             distance_function=sphere_distances)
    text = write_report(result, tmp_path)["markdown"].read_text()
    assert text.index("## Free rejection") < text.index("## Collisions missed") < text.index("## Per pair")
    assert "panda_link5 – panda_hand" in text.split("## Collisions missed")[1].split("## Per pair")[0]


def test_cli_accept_srdf_counts_switched_off_collisions_without_failing(capsys):
    from elcaps.cli.main import main

    code = main(["validate", "panda", "--samples", "150", "--seed", "21", "--distance-samples", "0",
                 "--no-capsule", "--no-progress", "--accept-srdf", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and doc["accept_disabled"] and doc["switched_off"]["missed_configurations"] > 0
    assert {tuple(r["pair"]) for r in doc["switched_off"]["missed"]} >= {("panda_link5", "panda_hand")}


# -- the exact tier in validate, bench and demo (issue 15 parts 1 and 3) ----------------------------
@pytest.fixture(scope="module")
def panda_auto(panda):
    from elcaps.fitting import fit

    return fit(panda, shapes="auto", max_shapes=1)


@pytest.mark.parametrize("mode", ["meshes", "hulls"])
def test_exact_free_rejection_matches_coal(panda, panda_auto, mode):
    """validate_models(exact=...): the tier's verdicts against coal per link pair (an oracle of its
    own here: every geometry pair through pin.computeCollisions). With "meshes" the tier gives coal's
    verdict, so its free rejection and its false positives are 0; with "hulls" it misses nothing."""
    n, seed = 200, 41
    result = validate_models(panda, {"auto": panda_auto}, samples=n, seed=seed, distance_samples=0,
                             switched_off=False, exact=mode)
    f = result.fits["auto"]
    Q = run_configurations(panda, n, seed)
    coal_hits = _coal_link_pair_hits(panda, Q)
    none = np.zeros(n, dtype=bool)
    mesh = np.stack([coal_hits.get(frozenset(p), none) for p in panda_auto.pairs], axis=1)
    free = ~mesh.any(axis=1)
    assert f.free_configs == int(free.sum()) > 0 and f.free_rejected > 0  # the shapes alone reject some
    assert f.exact == mode and f.exact_false_negatives == 0 and f.passed
    assert f.exact_free_rejected <= f.free_rejected
    assert int(f.exact_counts[:, 2].sum()) == int(mesh.sum())  # every mesh collision found
    if mode == "meshes":
        assert f.exact_free_rejected == 0 and int(f.exact_counts[:, 1].sum()) == 0
        assert f.exact_free_rejection == 0.0 and f.exact_free_rejection_pairs == []
    doc = result.to_dict()["fits"]["auto"]
    assert doc["exact"]["mode"] == mode and doc["exact"]["free_rejected"] == f.exact_free_rejected
    from elcaps.cli.validate import free_rejection_lines

    lines = free_rejection_lines(result)
    assert "shapes alone" in lines[0] and f"exact tier ({mode})" in lines[1]


def test_exact_report_and_bad_mode(panda, panda_auto, tmp_path):
    from elcaps.errors import ElcapsError
    from elcaps.validation.report import write_report

    result = validate_models(panda, {"auto": panda_auto}, samples=60, seed=3, distance_samples=2,
                             switched_off=False, exact="hulls")
    text = write_report(result, tmp_path)["markdown"].read_text()
    section = text.split("## Free rejection")[1].split("##")[0]
    assert "shapes alone" in section and "shapes + exact tier (hulls)" in section
    with pytest.raises(ElcapsError, match="exact"):
        validate_models(panda, {"auto": panda_auto}, samples=5, exact="mesh")


def test_exact_benchmark_rows_and_agreement(panda, panda_auto):
    """run_exact_benchmark: coal and the tier on the same configurations; the tier's verdict equals
    coal's with "meshes" (0 missed, 0 extra), the free rows are free for coal too."""
    from elcaps.tools.bench import run_exact_benchmark

    res = run_exact_benchmark(panda, panda_auto, "meshes", samples=100, coal_samples=40, free_samples=30)
    assert res["free_samples"] == 30 and res["free_drawn"] >= 100
    c = res["checks"]
    assert c["all_missed_vs_coal"] == c["all_extra_vs_coal"] == c["free_missed_vs_coal"] == 0
    assert c["free_extra_vs_coal"] == 0 and c["free_coal_collision_fraction"] == 0.0
    assert c["all_fused_equals_checker"] and c["free_fused_equals_checker"]
    assert set(res["targets"]) == {"all", "free"} and res["targets"]["free"]["target"] == 10.0
    res = run_exact_benchmark(panda, panda_auto, "hulls", samples=100, coal_samples=40, free_samples=20)
    assert res["checks"]["all_missed_vs_coal"] == res["checks"]["free_missed_vs_coal"] == 0
    assert res["checks"]["all_fused_equals_checker"] and res["checks"]["free_fused_equals_checker"]
    assert any("fused" in r["name"] for r in res["rows"])


def test_cli_validate_exact_json(capsys):
    from elcaps.cli.main import main

    status = main(["validate", "panda", "--samples", "60", "--distance-samples", "0", "--no-capsule",
                   "--no-progress", "--exact", "meshes", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert status == 0
    exact = doc["fits"]["auto"]["exact"]
    assert exact["mode"] == "meshes" and exact["free_rejected"] == 0 and exact["false_negatives"] == 0


@pytest.mark.slow  # two panda fits: ~30 s on a loaded 2-core machine
def test_demo_shows_free_rejection_with_and_without_the_tier(capsys, tmp_path):
    """demo (panda, small): the free rejection of the shapes alone and with the exact tier, not the bare
    collision percentage; the tier's free rejection never exceeds the shapes'."""
    from elcaps.cli.main import main

    status = main(["demo", "--robot", "panda", "--samples", "300", "--validate-samples", "120", "--no-picture",
                   "--out", str(tmp_path / "demo"), "--exact", "meshes"])
    out = capsys.readouterr().out
    assert status == 0
    assert "in self-collision by the shapes" not in out
    lines = [line for line in out.splitlines() if "free rejection, auto" in line]
    assert len(lines) == 2 and "shapes alone" in lines[0] and "exact tier (meshes): 0 of" in lines[1]


@pytest.mark.slow  # coal and the hull tier on 941 Talos configurations: ~40 s on a loaded machine
def test_exact_hulls_coal_tolerance_is_not_a_miss(load_cached):
    """Talos, seed 0, configuration 940: coal calls gripper_left_motor_double_link–fingertip_1_link's
    meshes colliding while their hulls (which contain them) are 4.1e-7 m apart. validate --exact hulls
    counts it as coal's tolerance, not as a missed collision; every other mesh collision is found."""
    robot = load_cached("talos")
    body = sphere_model(robot, 1.5).with_pairs([("gripper_left_motor_double_link", "gripper_left_fingertip_1_link"),
                                                 ("arm_left_5_link", "arm_left_7_link")])
    q = robot.random_configurations(941, seed=0)[940:]
    result = validate_models(robot, {"big": body}, configurations=q, distance_samples=0, switched_off=False,
                             distance_function=sphere_distances, exact="hulls")
    assert result.samples == 1 and result.shard_size is None
    f = result.fits["big"]
    assert f.exact_coal_tolerance == 1 and f.exact_false_negatives == 0
    assert int(f.exact_counts[:, 0].sum()) == 1 and f.false_negatives == 0
