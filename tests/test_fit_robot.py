"""``fit(robot)`` on real robots: enclosure, Talos half_sitting against coal, pairs, options, CLI."""

from __future__ import annotations

import json

import coal
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from elcaps.body import BodyModel
from elcaps.errors import InvalidValueError, UnknownLinkError
from elcaps.fitting import fit
from elcaps.geometry.shapes import Shape
from elcaps.robot.model import load_robot
from elcaps.robot.structure import default_pairs
from elcaps.tools.bench import coal_pair_distances


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos")


@pytest.fixture(scope="module")
def talos_auto(talos):
    return fit(talos)


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


def pair_distances(robot, body, q) -> dict[tuple[str, str], float]:
    """Smallest coal distance between the shapes of each active pair at configuration ``q`` (elliptical
    capsules as a dense polytope of support points, which lies inside the shape)."""
    return coal_pair_distances(robot, body, q, support_directions=4000)


def union_contains(shapes: list[Shape], points: np.ndarray) -> np.ndarray:
    inside = np.zeros(len(points), dtype=bool)
    for s in shapes:
        inside |= s.contains(points)
    return inside


# -- Talos ---------------------------------------------------------------------------------------
def test_talos_every_vertex_inside(talos, talos_auto):
    assert talos_auto.links == talos.links
    for link in talos.links:
        v = talos.vertices(link)
        assert bool(np.all(union_contains(talos_auto.shapes_of(link), v))), link


def test_talos_hull_points_inside(talos, talos_auto):
    """The shapes of a link cover its whole convex hull, not only the vertices."""
    rng = np.random.default_rng(0)
    for link in talos.links:
        v = talos.vertices(link)
        hull = v[ConvexHull(v).vertices]
        inner = rng.dirichlet(np.full(len(hull), 0.05), size=500) @ hull
        assert bool(np.all(union_contains(talos_auto.shapes_of(link), inner))), link


def test_talos_half_sitting_is_collision_free(talos, talos_auto):
    q = talos.reference_configuration("half_sitting")
    dist = pair_distances(talos, talos_auto, q)
    assert len(dist) == len(talos_auto.pairs) == len(default_pairs(talos))  # 887 SRDF pairs + 7 kept active
    worst = min(dist, key=dist.get)
    assert dist[worst] > 0, (worst, dist[worst])
    # the tight spots of the posture are really tested
    assert dist[("leg_left_3_link", "leg_right_3_link")] < 0.012


def test_talos_tightness_and_settings(talos, talos_auto):
    ratios = [sum(s.volume for s in talos_auto.shapes_of(l)) / ConvexHull(talos.vertices(l)).volume
              for l in talos.links]
    assert np.median(ratios) <= 1.6
    assert talos_auto.fit["method"] == "auto"
    assert talos_auto.fit["keep_clear"] == ["half_sitting"]
    assert talos_auto.urdf == "talos_data/robots/talos_reduced.urdf"
    assert talos_auto.pairs == [tuple(p) for p in default_pairs(talos)]
    assert all(1 <= len(talos_auto.shapes_of(l)) <= 4 for l in talos.links)


def test_talos_model_round_trip(tmp_path, talos, talos_auto):
    path = talos_auto.save(tmp_path / "talos.json")
    back = BodyModel.load(path, robot_links=talos.links)
    assert len(back.shapes) == len(talos_auto.shapes)
    assert back.pairs == talos_auto.pairs and back.fit == json.loads(path.read_text())["fit"]
    for a, b in zip(back.shapes, talos_auto.shapes, strict=True):
        assert a.link == b.link
        np.testing.assert_allclose(a.shape.packed()[1], b.shape.packed()[1], atol=1e-12)


# -- modes and options on a small robot ----------------------------------------------------------
@pytest.mark.parametrize("mode", ["capsule", "sphere", "ellipsoid", "elliptical_capsule"])
def test_forced_kind(ur5, mode):
    body = fit(ur5, shapes=mode)
    assert {s.shape.kind for s in body.shapes} == {mode}
    for link in ur5.links:
        assert bool(np.all(union_contains(body.shapes_of(link), ur5.vertices(link))))


def test_auto_is_no_larger_than_forced(ur5):
    # separate=False: a swept separator may split a forced fit, and then shapes_of(link)[0] is one part
    auto = fit(ur5, max_overshoot=None, keep_clear=None, separate=False)
    for mode in ("capsule", "sphere", "ellipsoid"):
        forced = fit(ur5, shapes=mode, max_overshoot=None, keep_clear=None, separate=False)
        for link in ur5.links:
            assert auto.shapes_of(link)[0].volume <= forced.shapes_of(link)[0].volume * 1.02


def test_dict_overrides_and_margin(ur5):
    link = ur5.links[1]
    body = fit(ur5, shapes={link: "sphere"}, max_overshoot=None)
    assert [s.kind for s in body.shapes_of(link)] == ["sphere"]
    grown = fit(ur5, shapes={link: "sphere"}, max_overshoot=None, margin=0.01)
    assert grown.shapes_of(link)[0].radius == pytest.approx(body.shapes_of(link)[0].radius + 0.01)
    assert grown.fit["margin"] == 0.01


def test_given_pairs_are_kept(ur5):
    pairs = [(ur5.links[0], ur5.links[3])]
    assert fit(ur5, pairs=pairs, max_overshoot=None).pairs == pairs


@pytest.mark.parametrize("kwargs, error", [
    ({"shapes": "cube"}, InvalidValueError),
    ({"shapes": {"no_such_link": "sphere"}}, UnknownLinkError),
    ({"shapes": {"base_link": "cube"}}, InvalidValueError),
    ({"margin": -0.1}, InvalidValueError),
    ({"margin": float("nan")}, InvalidValueError),
    ({"max_overshoot": 0}, InvalidValueError),
    ({"max_shapes": 0}, InvalidValueError),
    ({"pairs": [("base_link", "nope")]}, UnknownLinkError),
    ({"keep_clear": "sometimes"}, InvalidValueError),
    ({"refine": -1}, InvalidValueError),
    ({"refine": 1.5}, InvalidValueError),
    ({"refine": 1, "refine_samples": 0}, InvalidValueError),
])
def test_bad_arguments(ur5, kwargs, error):
    with pytest.raises(error):
        fit(ur5, **kwargs)


# -- pair-aware refinement (sampled clearance half-spaces) ---------------------------------------
def hull_false_positives(robot, body, Q) -> int:
    """(configuration, pair) samples where the shapes collide (the checker) but the links'
    convex hulls are apart (coal): the judge is independent of the fitter."""
    from elcaps.check.checker import Checker

    hit = Checker(robot, body).distances(Q) <= 0
    hulls = {}
    for link in robot.links:
        pts = coal.StdVec_Vec3s()
        pts.extend(list(robot.vertices(link)))
        hulls[link] = coal.Convex.convexHull(pts, False, None)
    count = 0
    for i, q in enumerate(Q):
        poses = robot.link_placements(q)
        for p in np.flatnonzero(hit[i]):
            a, b = body.pairs[p]
            ta = coal.Transform3s(poses[a].rotation, poses[a].translation)
            tb = coal.Transform3s(poses[b].rotation, poses[b].translation)
            res = coal.CollisionResult()
            if coal.collide(hulls[a], ta, hulls[b], tb, coal.CollisionRequest(), res) == 0:
                count += 1
    return count


def test_reduce_planes_contain_the_hull():
    from elcaps.fitting.refine import reduce_planes

    rng = np.random.default_rng(3)
    v = rng.normal(size=(200, 3)) * [0.1, 0.05, 0.2]
    n = rng.normal(size=(300, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    gaps = rng.uniform(0.0, 0.03, size=300)
    margins = rng.uniform(-0.002, 1.0, size=300) * gaps
    raw = np.column_stack([n, (n @ v.T).max(axis=1) + margins, margins, gaps])
    pl = reduce_planes(v, raw, min_margin=0.004, cone=np.cos(np.radians(30)), max_planes=10)
    assert 1 <= len(pl) <= 10
    pl = pl / np.linalg.norm(pl[:, :3], axis=1, keepdims=True)  # rows are weighted
    # every kept half-space holds every vertex with at least the floor margin
    floor = np.minimum(0.004, 0.45 * gaps)
    assert np.all(pl[:, 3] - (pl[:, :3] @ v.T).max(axis=1) >= 0.45 * 0.005 - 1e-12)
    # kept normals are pairwise outside each other's cone, the tightest usable one is kept
    cos = pl[:, :3] @ pl[:, :3].T
    assert np.all(cos[~np.eye(len(pl), dtype=bool)] <= np.cos(np.radians(30)) + 1e-12)
    eff = np.where(gaps >= 0.005, np.maximum(margins, floor), np.inf)
    assert pl[0, :3] @ n[np.argmin(eff)] == pytest.approx(1.0)


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


def test_refinement_keeps_enclosure_and_cuts_false_positives(panda):
    base = fit(panda)
    refined = fit(panda, refine=3)
    info = refined.fit["refine"]
    # one count per model (after 0 … 3 rounds), each on configurations of its own; the fewest is kept.
    # Here the third round made it worse (17 against 35 pairs when written), so the model is round two's
    assert info["rounds"] == 3 and len(info["pairs_separated"]) == 4 and info["pairs_separated"][0] > 0
    assert info["kept_round"] == int(np.argmin(info["pairs_separated"]))
    if info["kept_round"] < 3:
        earlier = fit(panda, refine=info["kept_round"])
        def rows(body):
            return [(e.link, e.shape.to_dict()) for e in body.shapes]

        assert rows(refined) == rows(earlier)
    assert refined.pairs == base.pairs
    rng = np.random.default_rng(1)
    for link in panda.links:
        v = panda.vertices(link)
        assert bool(np.all(union_contains(refined.shapes_of(link), v))), link
        hull = v[ConvexHull(v).vertices]
        inner = rng.dirichlet(np.full(len(hull), 0.05), size=200) @ hull
        assert bool(np.all(union_contains(refined.shapes_of(link), inner))), link
    Q = panda.random_configurations(300, seed=77)  # not the refinement's configurations
    before, after = hull_false_positives(panda, base, Q), hull_false_positives(panda, refined, Q)
    assert before > 0
    assert after < 0.8 * before, (before, after)


def union_volume(shapes: list[Shape], rng: np.random.Generator, samples: int = 40_000) -> float:
    """Volume of a union of shapes: exact for one, Monte Carlo in the bounding box for several."""
    if len(shapes) == 1:
        return shapes[0].volume
    dirs = np.vstack([np.eye(3), -np.eye(3)])
    ext = np.array([[s.support(d) @ d for d in dirs] for s in shapes])
    lo, hi = -ext[:, 3:].max(axis=0), ext[:, :3].max(axis=0)
    return float(np.prod(hi - lo) * union_contains(shapes, rng.uniform(lo, hi, size=(samples, 3))).mean())


@pytest.mark.heavy  # 61 s here; refinement in the default run: test_refinement_keeps_enclosure_and_cuts_false_positives
def test_talos_refined(talos, talos_auto):
    refined = fit(talos, refine=1)
    for link in talos.links:
        assert bool(np.all(union_contains(refined.shapes_of(link), talos.vertices(link)))), link
    q = talos.reference_configuration("half_sitting")
    dist = pair_distances(talos, refined, q)
    assert min(dist.values()) > 0, min(dist, key=dist.get)
    rng = np.random.default_rng(2)
    ratios = [union_volume(refined.shapes_of(l), rng) / ConvexHull(talos.vertices(l)).volume for l in talos.links]
    assert np.median(ratios) <= 1.6
    Q = talos.random_configurations(100, seed=5)
    before, after = hull_false_positives(talos, talos_auto, Q), hull_false_positives(talos, refined, Q)
    assert after < 0.7 * before, (before, after)


# -- command line ----------------------------------------------------------------------------------
def test_cli_fit_json(tmp_path, capsys):
    from elcaps.cli.main import main

    out = tmp_path / "ur5.json"
    assert main(["fit", "ur5", "-o", str(out), "--json", "--shapes", "capsule", "--margin", "0.001"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {"robot", "model", "links", "median_ratio"} <= set(doc)
    assert doc["robot"] == "ur5" and doc["model"] == str(out)
    robot = load_robot("ur5")
    assert [r["link"] for r in doc["links"]] == robot.links
    for row in doc["links"]:
        assert {"link", "shape", "volume", "hull_volume", "ratio"} <= set(row)
        assert row["ratio"] == pytest.approx(row["volume"] / row["hull_volume"])
        assert row["ratio"] >= 1
    assert doc["median_ratio"] == pytest.approx(np.median([r["ratio"] for r in doc["links"]]))
    body = BodyModel.load(out, robot_links=robot.links)
    assert {s.shape.kind for s in body.shapes} == {"capsule"}


def test_cli_fit_bad_input(tmp_path, capsys):
    from elcaps.cli.main import main

    with pytest.raises(SystemExit) as exc:  # argparse's type= rule: one line, status 2
        main(["fit", "ur5", "-o", str(tmp_path / "x.json"), "--margin", "-1"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "margin" in err and "Traceback" not in err
    assert main(["fit", "no_such_robot", "-o", str(tmp_path / "x.json")]) == 2


def test_cli_fit_refine(tmp_path, capsys):
    from elcaps.cli.main import main

    out = tmp_path / "panda.json"
    assert main(["fit", "panda", "-o", str(out), "--json", "--refine", "1", "--refine-samples", "100"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["fit"]["refine"]["rounds"] == 1 and doc["fit"]["refine"]["samples"] == 100
    robot = load_robot("panda")
    body = BodyModel.load(out, robot_links=robot.links)
    assert body.fit["refine"] == doc["fit"]["refine"]
    for link in robot.links:
        assert bool(np.all(union_contains(body.shapes_of(link), robot.vertices(link)))), link
    with pytest.raises(SystemExit) as exc:
        main(["fit", "panda", "-o", str(out), "--refine", "-1"])
    assert exc.value.code == 2
    assert "refine" in capsys.readouterr().err


def test_fit_survives_coal_refusing_a_swept_hull():
    """romeo_small: coal's hull builder refuses a swept point set ("Too many neighbors"); the fit goes
    on without that separator (it crashed the fit before) and still encloses every vertex."""
    from elcaps.robot.files import example_robot_data_robots
    from elcaps.robot.model import load_robot

    robot = load_robot(example_robot_data_robots() / "romeo_description/urdf/romeo_small.urdf")
    body = fit(robot)
    for link in robot.links:
        assert bool(np.all(union_contains(body.shapes_of(link), robot.vertices(link)))), link
