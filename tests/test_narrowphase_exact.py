"""Exact narrow phase against independent references (coal, exact rationals, support sampling)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from elcaps.errors import InvalidValueError
from elcaps.geometry.narrowphase import Contact, distance
from elcaps.geometry.narrowphase.ellipse import closest_point_ellipse, closest_point_ellipsoid
from elcaps.geometry.narrowphase.kernels import overlap, signed_distance, signed_distance_value
from elcaps.geometry.narrowphase.reference import exact_segment_distance
from elcaps.geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Sphere
from helpers import (
    KINDS,
    capsule_ends,
    coal_distance,
    coal_object,
    random_rotation,
    random_shape,
    sampled_signed_distance,
    surface_residual,
)

SCALES = (1e-3, 1e-2, 1e-1, 1.0)
ROUND = ("sphere", "capsule")


def _near_pairs(ka, kb, scale, n, seed, spread=(0.3, 2.0)):
    """Random pairs around contact: B placed at a random offset of the order of the sizes."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        a = random_shape(ka, rng, scale, center=np.zeros(3))
        b = random_shape(kb, rng, scale, center=rng.normal(size=3) * scale * rng.uniform(*spread))
        out.append((a, b))
    return out


def _check_contact(a, b, c: Contact, tol_surface=1e-7):
    assert surface_residual(a, c.point_a) <= tol_surface
    assert surface_residual(b, c.point_b) <= tol_surface
    assert abs(np.linalg.norm(c.normal) - 1) <= 1e-12
    gap = np.linalg.norm(c.point_b - c.point_a)
    assert abs(gap - abs(c.distance)) <= 1e-9 * max(1.0, abs(c.distance))
    np.testing.assert_allclose(c.point_b - c.point_a, c.distance * c.normal, atol=1e-9)


# ---------------------------------------------------------------- closed forms against coal
@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize(("ka", "kb"), list(itertools.combinations_with_replacement(ROUND, 2)))
def test_round_pairs_match_coal(ka, kb, scale):
    """Within 1e-9 m of coal; where coal's own closed form is off the exact (rational) value by more
    than 1e-9 m (coal 3.0.3 capsule–capsule at millimetre scale), the exact value decides."""
    coal_wrong = 0
    for a, b in _near_pairs(ka, kb, scale, 150, seed=hash((ka, kb, scale)) % 2**32):
        c = distance(a, b)
        ref = coal_distance(coal_object(a), coal_object(b))
        if ka == kb == "capsule":
            exact = exact_segment_distance(*capsule_ends(a), *capsule_ends(b)) - a.radius - b.radius
            assert abs(c.distance - exact) <= 1e-12 * max(1.0, scale)
            if abs(ref - exact) > 1e-9:
                coal_wrong += 1
                continue
        assert abs(c.distance - ref) <= 1e-9, (a, b)
        _check_contact(a, b, c)
    assert coal_wrong <= 15


def _planted_capsules():
    """(name, A, B): hard capsule–capsule cases."""
    cases = []
    a = Capsule([0, 0, 0], [1, 0, 0], 0.01)
    for zoff in (0.025, 0.0, 0.015):
        for ang in (1e-2, 1e-5, 1e-8, 1e-11, 0.0):
            u = np.array([np.cos(ang), np.sin(ang), 0.0])
            mid = np.array([0.5, 0.0, zoff])
            cases.append((f"near-parallel z={zoff} ang={ang}", a, Capsule(mid - 0.4 * u, mid + 0.4 * u, 0.01)))
    cases.append(("coincident axes overlapping", a, Capsule([0.3, 0, 0], [1.5, 0, 0], 0.02)))
    cases.append(("coincident axes separated", a, Capsule([1.05, 0, 0], [2, 0, 0], 0.01)))
    cases.append(("coincident axes, reversed", a, Capsule([2, 0, 0], [1.01, 0, 0], 0.003)))
    cases.append(("touching sides", a, Capsule([0.5, 0.02, -1], [0.5, 0.02, 1], 0.01)))
    cases.append(("touching ends", a, Capsule([1.02, 0, 0], [1.5, 0.3, 0], 0.01)))
    cases.append(("deep crossing", a, Capsule([0.5, 0, -1], [0.5, 0, 1], 0.05)))
    cases.append(("inside", Capsule([0, 0, 0], [1, 0, 0], 0.3), Capsule([0.4, 0.01, 0], [0.6, 0.01, 0.02], 0.01)))
    cases.append(("zero length vs capsule", Capsule([0.5, 0.2, 0], [0.5, 0.2, 0], 0.05), a))
    cases.append(("both zero length", Capsule([0, 0, 0], [0, 0, 0], 0.05), Capsule([0, 0.1, 0], [0, 0.1, 0], 0.02)))
    cases.append(("millimetre near-parallel", Capsule([0, 0, 0], [1e-3, 0, 0], 1e-4),
                  Capsule([2e-4, 2.5e-4, 0], [1.2e-3, 2.5e-4 + 1e-12, 0], 1e-4)))
    return cases


@pytest.mark.parametrize(("name", "a", "b"), _planted_capsules(), ids=[c[0] for c in _planted_capsules()])
def test_planted_capsules(name, a, b):
    c = distance(a, b)
    exact = exact_segment_distance(*capsule_ends(a), *capsule_ends(b)) - a.radius - b.radius
    assert abs(c.distance - exact) <= 1e-12
    ref = coal_distance(coal_object(a), coal_object(b))
    # coal's own closed form loses up to ~4e-9 m for near-parallel intersecting axes: allow its error
    assert abs(c.distance - ref) <= max(1e-9, abs(ref - exact) + 1e-12)
    _check_contact(a, b, c)


@pytest.mark.parametrize("scale", SCALES)
def test_capsule_capsule_matches_exact_rationals(scale):
    for a, b in _near_pairs("capsule", "capsule", scale, 100, seed=7):
        exact = exact_segment_distance(*capsule_ends(a), *capsule_ends(b)) - a.radius - b.radius
        assert abs(distance(a, b).distance - exact) <= 1e-15 + 1e-13 * scale


# ---------------------------------------------------------------- pairs with an ellipsoid
ELL_PAIRS = [("sphere", "ellipsoid"), ("capsule", "ellipsoid"), ("ellipsoid", "ellipsoid")]


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize(("ka", "kb"), ELL_PAIRS)
def test_ellipsoid_pairs_separated_match_coal_gjk(ka, kb, scale):
    n_sep = 0
    for a, b in _near_pairs(ka, kb, scale, 60, seed=11):
        c = distance(a, b)
        _check_contact(a, b, c)
        if c.distance > 0:
            n_sep += 1
            assert abs(c.distance - coal_distance(coal_object(a), coal_object(b))) <= 1e-6 * max(scale, 1e-2)
    assert n_sep >= 10


ELLCAP_PAIRS = [("sphere", "elliptical_capsule"), ("capsule", "elliptical_capsule"),
                ("ellipsoid", "elliptical_capsule"), ("elliptical_capsule", "elliptical_capsule")]


@pytest.mark.parametrize("scale", (1e-3, 0.1, 1.0))
@pytest.mark.parametrize(("ka", "kb"), [*ELL_PAIRS, *ELLCAP_PAIRS])
def test_all_pairs_match_support_sampling(ka, kb, scale):
    """Separated and penetrating pairs against sd = max_m -h_A(m) - h_B(-m) (dense sampling +
    Nelder–Mead), the reference for penetration where coal's EPA is not accurate enough."""
    n_pen = 0
    for a, b in _near_pairs(ka, kb, scale, 8, seed=5, spread=(0.1, 1.5)):
        c = distance(a, b)
        n_pen += c.distance < 0
        assert abs(c.distance - sampled_signed_distance(a, b, n=20000, refine=4)) <= 1e-6 * scale
        # EPA's witnesses are barycentric on its last face: within the face's sag of the surface
        # (2.0e-9 m on one 1 mm pair since the flood-fill visibility, issue 12; was <= 1e-9)
        _check_contact(a, b, c, tol_surface=max(1e-7 * min(1.0, 10 * scale), 3e-6 * scale))
    assert n_pen >= 2


def _planted_ellipsoidal():
    rng = np.random.default_rng(3)
    rot = random_rotation(rng)
    cases = []
    flat = Ellipsoid([0, 0, 0], rot, [0.2, 0.01, 0.1])  # b/a = 0.05
    cases.append(("flat vs sphere outside", flat, Sphere(rot @ [0, 0.05, 0.02], 0.02)))
    cases.append(("flat vs sphere inside", flat, Sphere(rot @ [0.05, 0.001, 0.01], 0.003)))
    cases.append(("flat vs capsule deep", flat, Capsule(rot @ [0, -0.2, 0], rot @ [0.01, 0.2, 0.01], 0.01)))
    cases.append(("flat vs flat crossing", flat, Ellipsoid([0.0, 0.0, 0.0], random_rotation(rng), [0.2, 0.01, 0.1])))
    round_ = Ellipsoid([0, 0, 0], rot, [0.1, 0.1 * (1 + 1e-9), 0.1])  # a ≈ b
    cases.append(("a≈b vs capsule touching", round_, Capsule([0.1 + 0.01, -0.1, 0], [0.1 + 0.01, 0.1, 0], 0.01)))
    cases.append(("a≈b vs ellipsoid", round_, Ellipsoid([0.15, 0.1, 0], rot, [0.05, 0.05 * (1 - 1e-9), 0.02])))
    cases.append(("sphere inside ellipsoid at centre", round_, Sphere([0, 0, 0], 0.01)))
    ec = EllipticalCapsule([0, 0, 0], rot, 0.1, 0.005, 0.05, 0.3)  # b/a = 0.05
    cases.append(("flat ellcap vs capsule parallel", ec, Capsule(rot @ [0.12, 0, -0.1], rot @ [0.12, 0, 0.1], 0.01)))
    cases.append(("flat ellcap vs capsule coincident axis", ec, Capsule(rot @ [0, 0, 0.1], rot @ [0, 0, 0.5], 0.01)))
    cases.append(("capsule inside ellcap", EllipticalCapsule([0, 0, 0], rot, 0.1, 0.08, 0.05, 0.3),
                  Capsule(rot @ [0, 0, -0.1], rot @ [0, 0, 0.1], 0.01)))
    cases.append(("ellcap vs ellcap deep", ec,
                  EllipticalCapsule([0.01, 0.0, 0.02], random_rotation(rng), 0.1, 0.03, 0.05, 0.2)))
    return cases


@pytest.mark.parametrize(("name", "a", "b"), _planted_ellipsoidal(), ids=[c[0] for c in _planted_ellipsoidal()])
def test_planted_ellipsoidal(name, a, b):
    c = distance(a, b)
    _check_contact(a, b, c)
    assert abs(c.distance - sampled_signed_distance(a, b, n=200000)) <= 1e-6


# ---------------------------------------------------------------- point–ellipse / ellipsoid
def _ellipse_reference(a, b, y0, y1):
    from scipy.optimize import minimize_scalar

    th = np.linspace(0, 2 * np.pi, 200000, endpoint=False)
    step = th[1]
    d = np.hypot(a * np.cos(th) - y0, b * np.sin(th) - y1)
    i = int(np.argmin(d))
    r = minimize_scalar(lambda t: np.hypot(a * np.cos(t) - y0, b * np.sin(t) - y1),
                        bounds=(th[i] - step, th[i] + step), method="bounded", options={"xatol": 1e-15})
    return min(float(r.fun), float(d[i]))


@pytest.mark.parametrize(("a", "b"), [(1.0, 1.0), (1.0, 1.0 + 1e-10), (1.0, 0.05), (0.05, 1.0), (0.3, 0.2)])
def test_point_ellipse(a, b):
    rng = np.random.default_rng(1)
    pts = [*(rng.normal(size=(40, 2)) * [a, b]), (0, 0), (a, 0), (0, b), (0.5 * a, 0), (0, 0.5 * b), (2 * a, 0)]
    for y0, y1 in pts:
        x0, x1, sd = closest_point_ellipse(a, b, y0, y1)
        assert abs((x0 / a) ** 2 + (x1 / b) ** 2 - 1) <= 1e-12
        assert abs(abs(sd) - np.hypot(x0 - y0, x1 - y1)) <= 1e-12
        assert (sd < 0) == ((y0 / a) ** 2 + (y1 / b) ** 2 < 1) or abs(sd) < 1e-12
        assert abs(abs(sd) - _ellipse_reference(a, b, y0, y1)) <= 1e-9


@pytest.mark.parametrize("radii", [(0.3, 0.2, 0.1), (0.1, 0.1, 0.1), (0.1, 0.1 * (1 + 1e-10), 0.05), (0.2, 0.01, 0.1)])
def test_point_ellipsoid_against_sampling(radii):
    a, b, c = radii
    ell = Ellipsoid([0, 0, 0], np.eye(3), radii)
    rng = np.random.default_rng(2)
    pts = [*(rng.normal(size=(15, 3)) * radii * 0.8), (0, 0, 0), (a, 0, 0), (0, 0, 0.5 * c), (0.5 * a, 0.5 * b, 0)]
    for y in pts:
        x0, x1, x2, sd = closest_point_ellipsoid(a, b, c, *y)
        assert abs((x0 / a) ** 2 + (x1 / b) ** 2 + (x2 / c) ** 2 - 1) <= 1e-12
        assert abs(abs(sd) - np.linalg.norm(np.subtract((x0, x1, x2), y))) <= 1e-12
        ref = sampled_signed_distance(Sphere(y, 1e-30), ell)  # a point is a sphere of radius 0
        assert abs(sd - ref) <= 1e-7


# ---------------------------------------------------------------- API, symmetry, normal
@pytest.mark.parametrize(("ka", "kb"), list(itertools.product(KINDS, KINDS)))
def test_order_api_kernel_and_normal(ka, kb):
    rng = np.random.default_rng(17)
    for _ in range(6):
        a = random_shape(ka, rng, 0.1, center=np.zeros(3))
        b = random_shape(kb, rng, 0.1, center=rng.normal(size=3) * 0.15)
        c = distance(a, b)
        (k1, p1), (k2, p2) = a.packed(), b.packed()
        wa, wb, n = np.empty(3), np.empty(3), np.empty(3)
        assert signed_distance(k1, p1, k2, p2, wa, wb, n) == c.distance
        assert abs(signed_distance_value(k1, p1, k2, p2) - c.distance) <= 1e-14
        r = distance(b, a)
        assert abs(r.distance - c.distance) <= 1e-9
        if abs(c.distance) > 1e-6:
            np.testing.assert_allclose(r.normal, -c.normal, atol=2e-5)
        # d(distance)/d(translation of B) = normal (central differences)
        eps = 1e-6
        for k in range(3):
            e = np.zeros(3)
            e[k] = eps
            dp = distance(a, b.transformed(np.eye(3), e)).distance
            dm = distance(a, b.transformed(np.eye(3), -e)).distance
            assert abs((dp - dm) / (2 * eps) - c.normal[k]) <= 1e-4


@pytest.mark.parametrize(("ka", "kb"), list(itertools.product(KINDS, KINDS)))
def test_overlap_decision_equals_exact_sign(ka, kb):
    rng = np.random.default_rng(29)
    checked = 0
    for _ in range(60):
        a = random_shape(ka, rng, 0.1, center=np.zeros(3))
        b = random_shape(kb, rng, 0.1, center=rng.normal(size=3) * 0.15)
        (k1, p1), (k2, p2) = a.packed(), b.packed()
        d = signed_distance_value(k1, p1, k2, p2)
        if abs(d) > 1e-9:
            checked += 1
            assert overlap(k1, p1, k2, p2) == (d < 0)
    assert checked >= 50


def test_bad_inputs():
    s = Sphere([0, 0, 0], 1)
    with pytest.raises(InvalidValueError):
        distance(s, s, method="fast")
    with pytest.raises(InvalidValueError):
        distance(s, "sphere")
    c = distance(s, Sphere([3, 0, 0], 1))
    assert c.distance == 1.0 and isinstance(c, Contact)
    with pytest.raises(AttributeError):
        c.distance = 2.0  # frozen
