"""Consistency of every path that reports a distance (issue 12): the batched checker, its single
calls, ``in_collision``, the cutoff and ``elcaps.distance`` on shapes posed by Pinocchio, and the
sign of the distance against an inside test on sampled surface points.

Fuzzed shape pairs (hypothesis, derandomized, bounded examples) cover the four kinds, nearly flat
caps (c -> 0), a = b, zero length, and scales from 0.1 mm to 1 m; real robots: Panda, UR5 (shipped
models) and solo12 loaded by URDF path (a fit of its own).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import elcaps
from elcaps.body import BodyModel, LinkShape
from elcaps.check.checker import Checker
from elcaps.errors import InvalidValueError
from elcaps.geometry.narrowphase.kernels import general_value
from elcaps.geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Sphere
from elcaps.robot.model import load_robot

ROBOTS = Path(__file__).resolve().parents[1] / "robots" / "models"
SOLO12 = next((Path(p) / "cmeel.prefix/share/example-robot-data/robots/solo_description/robots/solo12.urdf"
               for p in sys.path
               if (Path(p) / "cmeel.prefix/share/example-robot-data/robots/solo_description").is_dir()),
              Path("solo12.urdf"))
SETTINGS = settings(max_examples=100, derandomize=True, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
LINK_A, LINK_B = "panda_link5", "panda_link7"  # the host links of the fuzzed pair (not adjacent)
BAND = 1e-9  # |distance| below this: touching, either answer of a sign test is accepted
TOL = 1e-10  # m: the checker against elcaps.distance (10x the kernels' 1e-11 m certificates)

# -- the regression case of issue 12 (world frame) -----------------------------------------------
A12 = EllipticalCapsule([0.45519043, 0.2195047, 0.75898606],
                        [[-0.3812947, -0.41153298, 0.82780128], [0.83091532, -0.54505945, 0.1117583],
                         [0.40520869, 0.73044562, 0.54977734]],
                        0.01910759267778542, 0.01132357949668433, 3.499341693148017e-08, 0.014000124567858757)
B12 = EllipticalCapsule([0.46727341, 0.20218859, 0.74381524],
                        [[-0.52332829, -0.20206526, 0.82782676], [0.50687126, -0.85474179, 0.11179447],
                         [0.68498834, 0.4781068, 0.54973163]],
                        0.01227648332276911, 0.009957202642893619, 2.297099523621015e-08, 0.014000001176840141)


@functools.cache
def _panda():
    return load_robot("panda")


def _rotvec(w: np.ndarray) -> np.ndarray:
    return pin.exp3(np.asarray(w, dtype=np.float64))


def surface_points(shape, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) points on the surface of ``shape``, from its parametrisation: the cylinder
    ``(a cos u, b sin u, z)`` with ``|z| <= length/2`` and the caps ``(a sinθ cos u, b sinθ sin u,
    ±(length/2 + c cosθ))`` in the shape's frame (spheres, capsules, ellipsoids alike)."""
    center, rot, (a, b, c), half = shape._frame()
    u = rng.uniform(0, 2 * np.pi, n)
    on_cyl = rng.uniform(size=n) < 0.5
    z = rng.uniform(-half, half, n)
    th = np.arccos(rng.uniform(0, 1, n))
    sign = np.where(rng.uniform(size=n) < 0.5, -1.0, 1.0)
    loc = np.where(on_cyl[:, None], np.stack([a * np.cos(u), b * np.sin(u), z], 1),
                   np.stack([a * np.sin(th) * np.cos(u), b * np.sin(th) * np.sin(u),
                             sign * (half + c * np.cos(th))], 1))
    return center + loc @ rot.T


def deep_inside(shape, points: np.ndarray, depth: float) -> bool:
    """Whether some point lies inside ``shape`` by more than ``depth`` (``signed_distance_bound``
    is the exact distance for round shapes and a lower bound scaled by min(a, b, c) otherwise)."""
    return bool((shape.signed_distance_bound(points) < -depth).any())


def posed_shapes(robot, body: BodyModel, q: np.ndarray) -> dict[str, list]:
    """Each link's shapes in the world frame at ``q``, posed by Pinocchio (not the checker)."""
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    out: dict[str, list] = {}
    for ls in body.shapes:
        m = data.oMf[model.getFrameId(ls.link)]
        out.setdefault(ls.link, []).append(ls.shape.transformed(m.rotation, m.translation))
    return out


def reference_distances(robot, body: BodyModel, q: np.ndarray) -> np.ndarray:
    posed = posed_shapes(robot, body, q)
    return np.array([min(elcaps.distance(sa, sb).distance for sa in posed[la] for sb in posed[lb])
                     for la, lb in body.pairs])


def assert_consistent(checker: Checker, Q: np.ndarray, tol: float) -> np.ndarray:
    """The properties of issue 12 on the configurations ``Q`` (N, nq); returns the distances."""
    batched = checker.distances(Q)  # N > 64: the parallel path
    single = np.array([checker.distances(q) for q in Q[:8]])
    np.testing.assert_array_equal(single, batched[:8])
    for q, d in zip(Q[:8], batched[:8], strict=True):
        np.testing.assert_allclose(d, reference_distances(checker.robot, checker.body, q), rtol=0, atol=tol)
    clear = np.abs(batched).min(axis=1) > tol  # no pair within tol of contact
    hit = checker.in_collision(Q)
    np.testing.assert_array_equal(hit[clear], (batched < 0).any(axis=1)[clear])
    for cutoff in (0.0, 0.01, 0.1):
        np.testing.assert_array_equal(checker.distances(Q, cutoff=cutoff), np.minimum(batched, cutoff))
    return batched


# -- the case of the issue -----------------------------------------------------------------------
def test_issue12_flat_caps_certified_under_perturbation():
    """Nearly flat caps (c ~ 3e-8 m): EPA used to return uncertified values (+2.7 mm, +13.7 mm,
    -33.9 mm) for about 1.5 % of 1e-12..1e-6 perturbations of the issue's pair, which overlaps by
    4.65 mm. The distance is 1-Lipschitz in the pose: a perturbation of size eps moves it by at
    most ~eps (1 + the shapes' size)."""
    d0 = elcaps.distance(A12, B12).distance
    rng = np.random.default_rng(12)
    ka, _ = A12.packed()
    for _ in range(600):
        eps = 10 ** rng.uniform(-12, -6)
        rot = _rotvec(rng.normal(size=3) * eps)
        a = A12.transformed(rot, rng.normal(size=3) * eps)
        b = B12.transformed(_rotvec(rng.normal(size=3) * eps), rng.normal(size=3) * eps)
        d = general_value(ka, a.packed()[1], ka, b.packed()[1])
        assert abs(d - d0) <= 10 * eps + 1e-9, (eps, d, d0)
    assert d0 < -4e-3
    pts = surface_points(B12, 4000, rng)
    assert deep_inside(A12, pts, 0.0)  # an independent witness of the overlap


def _checker_for(sa, sb, q) -> Checker:
    """A Checker over Panda with ``sa`` on LINK_A and ``sb`` on LINK_B, world shapes at ``q``."""
    robot = _panda()
    placements = robot.link_placements(q)
    local = []
    for link, s in ((LINK_A, sa), (LINK_B, sb)):
        m = placements[link].inverse()
        local.append(LinkShape(link, s.transformed(m.rotation, m.translation)))
    return Checker(robot, BodyModel(robot.name, str(robot.urdf_path), local, [(LINK_A, LINK_B)]))


def test_issue12_checker_agrees_with_distance():
    robot = _panda()
    q = np.clip(robot.neutral(), robot.lower, robot.upper)
    checker = _checker_for(A12, B12, q)
    d = checker.distances(np.repeat(q[None], 80, axis=0))
    np.testing.assert_allclose(d, elcaps.distance(A12, B12).distance, rtol=0, atol=1e-9)
    assert checker.in_collision(q)


# -- fuzzed shapes -------------------------------------------------------------------------------
@st.composite
def shapes(draw):
    scale = draw(st.sampled_from([1e-4, 1e-2, 0.1, 1.0]))
    kind = draw(st.sampled_from(["sphere", "capsule", "ellipsoid", "elliptical_capsule"]))
    seed = draw(st.integers(0, 2 ** 31))
    rng = np.random.default_rng(seed)
    center = rng.normal(size=3) * scale
    rot = _rotvec(rng.normal(size=3) * 3)
    a = scale * rng.uniform(0.2, 1.0)
    b = a if draw(st.booleans()) else scale * rng.uniform(0.2, 1.0)
    c = draw(st.sampled_from([1e-9, 3e-8, 1e-4, 0.05, 0.5, 1.0])) * min(a, b)
    length = 0.0 if draw(st.booleans()) else scale * rng.uniform(0.1, 2.0)
    if kind == "sphere":
        return Sphere(center, a)
    if kind == "capsule":
        return Capsule(center - length / 2 * rot[:, 2], center + length / 2 * rot[:, 2], a)
    if kind == "ellipsoid":
        return Ellipsoid(center, rot, np.array([a, b, max(c, 1e-9 * scale)]))
    return EllipticalCapsule(center, rot, a, b, c, length)


@SETTINGS
@given(shapes(), shapes(), st.integers(0, 2 ** 31), st.sampled_from([0.0, 0.5, 1.0, 2.0]))
def test_fuzzed_pairs(sa, sb, seed, offset):
    """Checker (batched, single, in_collision, cutoff) == elcaps.distance; sign vs inside test."""
    robot = _panda()
    rng = np.random.default_rng(seed)
    move = rng.normal(size=3)
    sb = sb.transformed(np.eye(3), offset * (_size(sa) + _size(sb)) * move / np.linalg.norm(move))
    q = robot.random_configurations(1, seed=seed % 1000)[0]
    d = elcaps.distance(sa, sb).distance
    size = max(_size(sa), _size(sb))
    checker = _checker_for(sa, sb, q)
    Q = np.repeat(q[None], 70, axis=0)
    batched = checker.distances(Q)[:, 0]
    np.testing.assert_array_equal(batched, checker.distances(q)[0])
    # the narrow phase's tolerances are 1e-11 m (GJK / EPA / Newton gaps); posing rounds ~1e-16 m
    # (a point near an ellipsoid's centre, e.g. concentric sphere and ellipsoid, is resolved by
    # Eberly's bisection to ~2e-8 of the size only: there s + 1 -> 0 amplifies rounding)
    np.testing.assert_allclose(batched, d, rtol=0, atol=TOL + 3e-8 * size)
    if abs(d) > BAND:
        assert bool(checker.in_collision(q)) == (d < 0)
    for cutoff in (0.0, abs(d) / 2, 2 * abs(d) + 1e-6):
        np.testing.assert_array_equal(checker.distances(Q, cutoff=cutoff)[:, 0], np.minimum(batched, cutoff))
    # sign against an inside test on sampled surface points
    band = 1e-6 * size + 1e-12
    pts_a, pts_b = surface_points(sa, 3000, rng), surface_points(sb, 3000, rng)
    if deep_inside(sa, pts_b, band) or deep_inside(sb, pts_a, band):
        assert d < 0, d
    if d < -0.3 * min(_small(sa), _small(sb)):  # deep: some sampled point must be found inside
        assert deep_inside(sa, pts_b, 0.0) or deep_inside(sb, pts_a, 0.0), d


def _size(s) -> float:
    _, _, radii, half = s._frame()
    return float(max(radii) + half)


def _small(s) -> float:
    _, _, radii, _ = s._frame()
    return float(min(radii))


# -- real robots ---------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_shipped_models(name):
    robot = load_robot(name)
    body = BodyModel.load(ROBOTS / f"{name}.json", robot.links)
    checker = Checker(robot, body)
    Q = robot.random_configurations(100, seed=3)
    assert_consistent(checker, Q, 1e-9)


@pytest.mark.skipif(not SOLO12.exists(), reason="example-robot-data's solo12 is not installed")
def test_solo12_by_urdf_path():
    robot = load_robot(str(SOLO12))
    body = elcaps.fit(robot)
    checker = Checker(robot, body)
    Q = robot.random_configurations(100, seed=4)
    assert_consistent(checker, Q, 1e-9)


# -- bad input -----------------------------------------------------------------------------------
@pytest.mark.parametrize("cutoff", [-1.0, -1e-12, float("nan"), "x", True])
def test_bad_cutoff_rejected(cutoff):
    robot = load_robot("panda")
    checker = Checker(robot, BodyModel.load(ROBOTS / "panda.json", robot.links))
    with pytest.raises(InvalidValueError, match=r"cutoff.*non-negative number of metres"):
        checker.distances(robot.neutral(), cutoff=cutoff)


@pytest.mark.parametrize("body", [None, "panda.json", 3])
def test_checker_bad_body(body):
    with pytest.raises(InvalidValueError, match="body"):
        Checker(_panda(), body)
