"""The batched checker against independent references: coal's capsule distances on shapes posed
by Pinocchio, the narrow phase's scalar kernel, central finite differences for the Jacobians."""

from __future__ import annotations

import dataclasses

import coal
import numba
import numpy as np
import pinocchio as pin
import pytest

from elcaps.body import BodyModel, LinkShape
from elcaps.check.checker import Checker
from elcaps.errors import InvalidValueError, UnknownLinkError, UnsupportedJointError
from elcaps.geometry.narrowphase.kernels import _gjk_epa
from elcaps.geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Sphere, frame_from_axis
from elcaps.robot.structure import default_pairs

KINDS = ("sphere", "capsule", "ellipsoid", "elliptical_capsule")


# -- test bodies, built here independently of the fitter ------------------------------------------
def _pca(v):
    m = v.mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov((v - m).T))
    rot = vecs[:, [1, 0, 2]]  # z = principal axis (largest eigenvalue)
    if np.linalg.det(rot) < 0:
        rot[:, 0] *= -1
    return m, rot, (v - m) @ rot


def enclosing_shape(v: np.ndarray, kind: str, scale: float = 1.0):
    """A shape of ``kind`` along the vertices' principal axes enclosing all of ``v`` (K, 3)
    (when ``scale`` is 1; ``scale`` < 1 shrinks its radii)."""
    m, rot, y = _pca(v)
    if kind == "sphere":
        return Sphere(m, scale * (np.linalg.norm(v - m, axis=1).max() + 1e-9))
    rad = np.hypot(y[:, 0], y[:, 1])
    r = rad.max() + 1e-9
    t0 = (y[:, 2] + np.sqrt(r * r - rad ** 2)).min()
    t1 = (y[:, 2] - np.sqrt(r * r - rad ** 2)).max()
    if t0 > t1:
        t0 = t1 = (t0 + t1) / 2
    if kind == "capsule":
        cap = Capsule(m + t0 * rot[:, 2], m + t1 * rot[:, 2], r)
        r = r + max(float(cap.signed_distance_bound(v).max()), 0.0) + 1e-9
        return Capsule(cap.p0, cap.p1, scale * r)
    a0, b0 = np.abs(y[:, 0]).max() + 1e-6, np.abs(y[:, 1]).max() + 1e-6
    if kind == "ellipsoid":
        c0 = np.abs(y[:, 2]).max() + 1e-6
        rho = np.sqrt((y[:, 0] / a0) ** 2 + (y[:, 1] / b0) ** 2 + (y[:, 2] / c0) ** 2).max()
        return Ellipsoid(m, rot, np.array([a0, b0, c0]) * rho * (1 + 1e-9) * scale)
    mid, h = (t0 + t1) / 2, (t1 - t0) / 2
    zz = y[:, 2] - mid
    zc = zz - np.clip(zz, -h, h)
    c0 = max(float(np.abs(zc).max()), 0.3 * min(a0, b0), 1e-3)
    rho = np.sqrt((y[:, 0] / a0) ** 2 + (y[:, 1] / b0) ** 2 + (zc / c0) ** 2).max() * (1 + 1e-9) * scale
    return EllipticalCapsule(m + mid * rot[:, 2], rot, a0 * rho, b0 * rho, c0 * rho, 2 * h)


def make_body(robot, kinds=("capsule",), scale=1.0, extra_shape=False) -> BodyModel:
    """One shape per link (kinds cycled over the links); ``extra_shape`` gives the first link a
    second shape, so that a link-pair distance is a minimum over shape pairs."""
    shapes = [LinkShape(link, enclosing_shape(robot.vertices(link), kinds[i % len(kinds)], scale))
              for i, link in enumerate(robot.links)]
    if extra_shape:
        link = robot.links[0]
        v = robot.vertices(link)
        shapes.append(LinkShape(link, Sphere(v.max(axis=0), 0.05 * scale)))
    return BodyModel(robot.name, str(robot.urdf_path), shapes, default_pairs(robot))


@pytest.fixture(scope="module")
def talos(load_cached):
    return load_cached("talos")


@pytest.fixture(scope="module")
def panda(load_cached):
    return load_cached("panda")


@pytest.fixture(scope="module")
def fixture_robot(load_cached, data_dir):
    return load_cached(str(data_dir / "kin_joints.urdf"))


CASES = [("talos", ("capsule",)), ("talos", KINDS), ("panda", ("capsule", "sphere")), ("panda", KINDS),
         ("fixture", KINDS)]


def _robot(request, name):
    return request.getfixturevalue("fixture_robot" if name == "fixture" else name)


# -- references ------------------------------------------------------------------------------------
def _coal_geometry(shape):
    if isinstance(shape, Sphere):
        return coal.Sphere(shape.radius), np.eye(3), shape.center
    return (coal.Capsule(shape.radius, shape.length), frame_from_axis(shape.p1 - shape.p0), (shape.p0 + shape.p1) / 2)


def reference_distances(robot, body, q):
    """(P,) per-link-pair distances from shapes posed with Pinocchio's frame placements: coal for
    sphere/capsule pairs, the narrow phase's GJK / EPA for the others (``_gjk_epa``: not the Newton
    solver nor its depth certificate, which the checker uses)."""
    poses = robot.link_placements(q)
    world = {}
    for ls in body.shapes:
        m = poses[ls.link]
        world.setdefault(ls.link, []).append(ls.shape.transformed(m.rotation, m.translation))
    out = []
    wa, wb, n = np.empty(3), np.empty(3), np.empty(3)
    for la, lb in body.pairs:
        best = np.inf
        for sa in world[la]:
            for sb in world[lb]:
                if isinstance(sa, (Sphere, Capsule)) and isinstance(sb, (Sphere, Capsule)):
                    ga, ra, ta = _coal_geometry(sa)
                    gb, rb, tb = _coal_geometry(sb)
                    res = coal.DistanceResult()
                    coal.distance(ga, coal.Transform3s(ra, ta), gb, coal.Transform3s(rb, tb),
                                  coal.DistanceRequest(), res)
                    d = res.min_distance
                else:
                    ka, pa = sa.packed()
                    kb, pb = sb.packed()
                    d = _gjk_epa(ka, pa, kb, pb, wa, wb, n) if ka <= kb else _gjk_epa(kb, pb, ka, pa, wb, wa, n)
                best = min(best, d)
        out.append(best)
    return np.array(out)


# -- distances -------------------------------------------------------------------------------------
@pytest.mark.parametrize(("name", "kinds"), CASES)
def test_distances_match_reference(request, name, kinds):
    robot = _robot(request, name)
    body = make_body(robot, kinds, scale=0.6, extra_shape=True)
    checker = Checker(robot, body)
    assert checker.pairs == body.pairs
    q = robot.random_configurations(6, seed=11)
    d = checker.distances(q)
    assert d.shape == (6, len(body.pairs))
    for k in range(len(q)):
        np.testing.assert_allclose(d[k], reference_distances(robot, body, q[k]), rtol=0, atol=1e-9)


@pytest.mark.parametrize("keep", [1.0, 0.1, 0.02])
def test_one_shape_per_link_rows(talos, keep):
    """One capsule per link (link pairs = shape pairs, the direct path), with all default pairs or
    a random tenth / fiftieth of them, so that the round-pair rows are dense, split by gaps, or
    single pairs: every distance equals coal's, and in_collision agrees with it."""
    body = make_body(talos, ("capsule", "sphere"), scale=0.6)
    rng = np.random.default_rng(5)
    pairs = [p for p in body.pairs if rng.random() < keep]
    body = dataclasses.replace(body, pairs=pairs)
    checker = Checker(talos, body)
    assert checker.plan.direct
    q = talos.random_configurations(70, seed=14)  # above the serial threshold: parallel path
    d = checker.distances(q)
    for k in (0, 69):
        np.testing.assert_allclose(d[k], reference_distances(talos, body, q[k]), rtol=0, atol=1e-9)
    np.testing.assert_array_equal(checker.in_collision(q), (d < 0).any(axis=1))


@pytest.mark.parametrize(("name", "kinds"), CASES)
def test_batch_equals_single(request, name, kinds):
    robot = _robot(request, name)
    checker = Checker(robot, make_body(robot, kinds, scale=0.6, extra_shape=True))
    q = robot.random_configurations(150, seed=12)  # above the serial threshold: parallel path
    d = checker.distances(q)
    c = checker.in_collision(q)
    m = checker.min_distance(q)
    for k in (0, 77, 149):
        assert np.array_equal(d[k], checker.distances(q[k]))
        assert c[k] == checker.in_collision(q[k])
        assert isinstance(checker.in_collision(q[k]), bool)
        assert m[k] == checker.min_distance(q[k])
    np.testing.assert_array_equal(m, d.min(axis=1))


@pytest.mark.parametrize(("name", "kinds"), CASES)
def test_in_collision_agrees_with_distances(request, name, kinds):
    robot = _robot(request, name)
    scale = 0.8 if name == "fixture" else 0.5  # a sample with both outcomes
    checker = Checker(robot, make_body(robot, kinds, scale=scale, extra_shape=True))
    q = robot.random_configurations(400, seed=13)
    hit = checker.in_collision(q)
    np.testing.assert_array_equal(hit, (checker.distances(q) < 0).any(axis=1))
    assert 0 < hit.sum() < len(q), "the sample should hold both free and colliding configurations"


def test_in_collision_on_the_shipped_model(talos):
    """The shipped refined Talos model (several elliptical capsules per link, no round pairs): the
    early tests on the most often colliding pairs, with only their joints posed, and the full scan
    give ``(distances < 0).any(axis=1)``; so does a pair set where nothing collides."""
    from elcaps.robot.files import shipped_model_path
    body = BodyModel.load(shipped_model_path("talos"))
    checker = Checker(talos, body)
    q = talos.random_configurations(300, seed=21)
    q = np.vstack([q, talos.reference_configuration("half_sitting")])  # random ones all collide; this is free
    d = checker.distances(q)
    hit = checker.in_collision(q)
    np.testing.assert_array_equal(hit, (d < 0).any(axis=1))
    assert 0 < hit.sum() < len(q)
    free = [p for p, m in zip(checker.pairs, d.min(axis=0), strict=True) if m > 0]
    free_checker = Checker(talos, dataclasses.replace(body, pairs=free))
    assert not free_checker.in_collision(q).any()


def test_thread_count_does_not_change_results(talos):
    checker = Checker(talos, make_body(talos, KINDS, scale=0.5, extra_shape=True))
    q = talos.random_configurations(400, seed=14)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        d1, c1 = checker.distances(q), checker.in_collision(q)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        d2, c2 = checker.distances(q), checker.in_collision(q)
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(d1, d2)
    assert np.array_equal(c1, c2)


@pytest.mark.parametrize("kinds", [("capsule",), KINDS])
def test_cutoff(talos, kinds):
    checker = Checker(talos, make_body(talos, kinds, scale=0.6, extra_shape=True))
    q = talos.random_configurations(100, seed=15)
    d = checker.distances(q)
    for cutoff in (0.0, 0.05, 0.3):
        assert np.array_equal(checker.distances(q, cutoff=cutoff), np.minimum(d, cutoff))
    assert np.array_equal(checker.distances(q, cutoff=np.inf), d)


def test_no_pairs(panda):
    body = make_body(panda).with_pairs([])
    checker = Checker(panda, body)
    q = panda.random_configurations(3, seed=0)
    assert checker.distances(q).shape == (3, 0)
    assert not checker.in_collision(q).any()
    assert np.all(checker.min_distance(q) == np.inf)


@pytest.mark.parametrize("kinds", [("capsule",), ("capsule", "elliptical_capsule", "sphere")])
def test_paper_method_agrees_away_from_contact(talos, kinds):
    """Where no pair is within 5 mm of contact: on circular capsules the paper's decision equals the
    exact one; with elliptical capsules and spheres it never calls a free configuration colliding, but
    it can miss collisions (its critical points come from the projected axis: docs/narrowphase.md,
    up to 25 mm deep; seed 19 has one 9.3 mm deep against an elliptical capsule)."""
    body = make_body(talos, kinds, scale=0.5)
    exact, paper = Checker(talos, body), Checker(talos, body, method="paper")
    q = talos.random_configurations(1500, seed=19)  # (default pairs may include always-near ones)
    clear = (np.abs(exact.distances(q)) > 0.005).all(axis=1)
    assert clear.sum() > 50
    by_paper, by_exact = paper.in_collision(q)[clear], exact.in_collision(q)[clear]
    if kinds == ("capsule",):
        np.testing.assert_array_equal(by_paper, by_exact)
    else:
        assert not (by_paper & ~by_exact).any()  # no false collision
        assert (by_paper == by_exact).mean() > 0.99
    np.testing.assert_array_equal(paper.distances(q), exact.distances(q))  # distances stay exact


# -- Jacobians -------------------------------------------------------------------------------------
def _fd_jacobian(checker, model, q, eps):
    cols = []
    for i in range(model.nv):
        dq = np.zeros(model.nv)
        dq[i] = eps
        plus = checker.distances(pin.integrate(model, q, dq))
        minus = checker.distances(pin.integrate(model, q, -dq))
        cols.append((plus - minus) / (2 * eps))
    return np.array(cols).T


@pytest.mark.parametrize(("name", "kinds"), [("talos", ("capsule", "sphere")), ("panda", ("capsule",)),
                                             ("fixture", ("capsule", "sphere"))])
def test_jacobian_matches_finite_differences(request, name, kinds):
    robot = _robot(request, name)
    model = robot.model
    checker = Checker(robot, make_body(robot, kinds, scale=0.7, extra_shape=True))
    tested = 0
    for q in robot.random_configurations(4, seed=16):
        jac = checker.distance_jacobian(q)
        assert jac.shape == (checker.n_pairs, model.nv)
        fd1 = _fd_jacobian(checker, model, q, 1e-6)
        fd2 = _fd_jacobian(checker, model, q, 2e-6)
        # smooth where the two step sizes agree (no switch of closest shape pair or of segment regime)
        scale = np.maximum(np.linalg.norm(fd1, axis=1), 1e-3)
        smooth = np.linalg.norm(fd1 - fd2, axis=1) <= 1e-7 * scale
        assert smooth.mean() > 0.9
        err = np.linalg.norm(jac - fd1, axis=1) / scale
        assert err[smooth].max() <= 1e-5, (err[smooth].max(), np.array(checker.pairs)[smooth][err[smooth].argmax()])
        tested += smooth.sum()
    assert tested > 0


def test_jacobian_general_shapes(talos):
    """Ellipsoids and elliptical capsules: the iterative narrow phase limits the finite
    difference's precision, so a larger step and tolerance."""
    model = talos.model
    checker = Checker(talos, make_body(talos, KINDS, scale=0.7))
    q = talos.random_configurations(1, seed=17)[0]
    jac = checker.distance_jacobian(q)
    fd1 = _fd_jacobian(checker, model, q, 1e-5)
    fd2 = _fd_jacobian(checker, model, q, 2e-5)
    scale = np.maximum(np.linalg.norm(fd1, axis=1), 1e-3)
    smooth = np.linalg.norm(fd1 - fd2, axis=1) <= 1e-5 * scale
    assert smooth.mean() > 0.8
    err = np.linalg.norm(jac - fd1, axis=1) / scale
    assert err[smooth].max() <= 1e-4


def test_witnesses_lie_on_the_normal(talos):
    checker = Checker(talos, make_body(talos, KINDS, scale=0.6))
    q = talos.random_configurations(1, seed=18)[0]
    d, wa, wb, n = checker.witnesses(q)
    np.testing.assert_allclose(d, checker.distances(q), atol=1e-12, rtol=0)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-9)
    np.testing.assert_allclose(wb - wa, d[:, None] * n, atol=1e-6)


# -- bad input -------------------------------------------------------------------------------------
def test_bad_inputs(panda):
    body = make_body(panda)
    checker = Checker(panda, body)
    with pytest.raises(InvalidValueError):
        checker.distances(np.zeros(panda.nq + 1))
    with pytest.raises(InvalidValueError):
        checker.in_collision(np.full((2, panda.nq), np.nan))
    with pytest.raises(InvalidValueError):
        checker.distances(np.zeros(panda.nq), cutoff="far")
    with pytest.raises(InvalidValueError):
        checker.distances(np.zeros(panda.nq), cutoff=float("nan"))
    with pytest.raises(InvalidValueError):
        checker.distance_jacobian(np.zeros((2, panda.nq)))
    with pytest.raises(InvalidValueError):
        Checker(panda, body, method="fast")
    with pytest.raises(UnknownLinkError):
        Checker(panda, body.with_pairs([("panda_link0", "no_such_link")]))
    bad = BodyModel(body.robot, body.urdf, [*body.shapes, LinkShape("ghost", Sphere([0, 0, 0], 0.1))], body.pairs)
    with pytest.raises(UnknownLinkError):
        Checker(panda, bad)
    with pytest.raises(InvalidValueError, match="different"):
        Checker(panda, body.with_pairs([("panda_link1", "panda_link1")]))
    partial = BodyModel(body.robot, body.urdf, body.shapes[1:], body.pairs)
    with pytest.raises(InvalidValueError, match="no"):
        Checker(panda, partial)


def test_unsupported_joint_at_construction(fixture_robot):
    """A root joint the compiled kinematics does not handle is refused when the Checker is built."""
    model = pin.buildModelFromUrdf(str(fixture_robot.urdf_path), pin.JointModelSphericalZYX())
    frame_ids = {link: model.getFrameId(link) for link in fixture_robot.links}
    robot = dataclasses.replace(fixture_robot, model=model, frame_ids=frame_ids)
    with pytest.raises(UnsupportedJointError):
        Checker(robot, make_body(fixture_robot))


# -- command line ------------------------------------------------------------------------------------
def _run_cli(argv, capsys):
    from elcaps.cli.main import main

    try:
        status = main(argv)
    except SystemExit as exc:  # argparse's errors (one line, status 2)
        status = exc.code
    out = capsys.readouterr()
    return status, out.out, out.err


def test_cli_check_json(panda, tmp_path, capsys):
    import json

    body = make_body(panda, KINDS, scale=0.6)
    path = tmp_path / "panda.json"
    body.save(path)
    status, out, _ = _run_cli(["check", "panda", "--model", str(path), "--random", "4", "--seed", "3", "--json"],
                              capsys)
    assert status == 0
    doc = json.loads(out)
    checker = Checker(panda, BodyModel.load(path))
    q = panda.random_configurations(4, seed=3)
    assert doc["pairs"] == [list(p) for p in checker.pairs]
    np.testing.assert_allclose(doc["distances"], checker.distances(q), rtol=0, atol=0)
    assert doc["in_collision"] == checker.in_collision(q).tolist()
    q1 = ",".join(repr(float(v)) for v in q[1])
    status, out, _ = _run_cli(["check", "panda", "--model", str(path), f"--q={q1}", "--json"], capsys)
    assert status == 0
    np.testing.assert_allclose(json.loads(out)["distances"], checker.distances(q[1:2]), rtol=0, atol=0)
    status, out, _ = _run_cli(["check", "panda", "--model", str(path), f"--q={q1}"], capsys)
    assert status == 0 and "closest_pair" in out
    status, out, _ = _run_cli(["check", "panda", "--model", str(path), "--random", "4", "--seed", "3",
                               "--cutoff", "0.02", "--json"], capsys)
    assert status == 0
    np.testing.assert_array_equal(json.loads(out)["distances"], np.minimum(checker.distances(q), 0.02))


@pytest.mark.parametrize("argv", [["--q", "1,2"], ["--q", "1,x"], ["--random", "0"], ["--model", "/no/such.json"],
                                  ["--cutoff", "nan"], ["--cutoff", "x"]])
def test_cli_check_bad_input(panda, tmp_path, capsys, argv):
    path = tmp_path / "panda.json"
    make_body(panda).save(path)
    args = ["check", "panda", *argv] if "--model" in argv else ["check", "panda", "--model", str(path), *argv]
    status, out, err = _run_cli(args, capsys)
    assert status == 2
    errors = [line for line in err.strip().splitlines() if ": warning: " not in line]  # warnings: one line each
    assert out == "" and len(errors) == 1 and errors[0].startswith("elcaps check: error:"), err


@pytest.mark.slow
def test_cli_bench_json(panda, tmp_path, capsys):
    """The benchmark's JSON contract and its agreement checks (not its timings)."""
    import json

    path = tmp_path / "caps.json"
    make_body(panda, ("capsule", "sphere")).save(path)
    status, out, _ = _run_cli(["bench", "panda", "--capsules", str(path), "--no-shapes", "--samples", "200",
                               "--slow-samples", "5", "--mesh-distance-samples", "1", "--json"], capsys)
    assert status == 0
    doc = json.loads(out)
    assert doc["robot"] == "panda" and doc["pairs"] == len(default_pairs(panda))
    names = [r["name"] for r in doc["rows"]]
    assert any(n.startswith("MuJoCo") for n in names) and any(n.startswith("coal meshes") for n in names)
    for row in doc["rows"]:
        assert set(row) >= {"name", "us_per_config", "ratio_to_elcaps"} and row["us_per_config"] > 0
    assert doc["checks"]["mujoco_agreement"] == 1.0
    assert doc["checks"]["coal_capsules_max_abs_diff_m"] < 1e-9


@pytest.mark.slow
def test_cli_bench_default_models_prints_their_targets(panda, tmp_path, capsys):
    """``bench --default-models``: rows and coal-speed-up targets for the three models users get by default."""
    path = tmp_path / "caps.json"
    make_body(panda, ("capsule", "sphere")).save(path)
    status, out, _ = _run_cli(["bench", "panda", "--capsules", str(path), "--no-shapes", "--default-models",
                               "--samples", "200", "--slow-samples", "5", "--mesh-distance-samples", "1"], capsys)
    assert status == 0
    assert "speed-ups over coal on the same shapes, with their targets:" in out
    for label in ("[capsule fit]", "[auto, one shape per link]", "[shipped]"):
        assert label in out, label
    table = out.split("with their targets:")[1]
    assert all(model in table for model in ("capsule fit", "auto, one shape per link", "shipped"))
