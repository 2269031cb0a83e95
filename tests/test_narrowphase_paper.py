"""The paper's Section III test (method="paper"): the nine contact cases of Fig. 3 and more."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from elcaps.geometry.narrowphase import PaperContact, distance
from elcaps.geometry.narrowphase.kernels import paper_collide
from elcaps.geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Sphere
from helpers import KINDS, random_shape

EX, EY, EZ = np.eye(3)
P = Capsule([0, 0, 0], [1, 0, 0], 0.1)  # end p0 at x = 0, end p1 at x = 1
OVERLAP = 0.02
_MIRROR = (np.diag([-1.0, -1.0, 1.0]), np.array([1.0, 0.0, 0.0]))  # x -> 1 - x: contact at p1


def _circular(p_section: str, q_section: str, overlap: float):
    """Capsule Q (radius 0.1) touching P's ``p_section`` with its ``q_section``, overlapping."""
    gap = 0.2 - overlap
    if p_section == "cylinder":
        if q_section == "cylinder":
            return Capsule([0.5, -0.5, gap], [0.5, 0.5, gap], 0.1)
        top, far = np.array([0.5, 0, -gap]), np.array([0.5, 0, -0.6])
    else:
        if q_section == "cylinder":
            q = Capsule([-gap, -0.5, 0], [-gap, 0.5, 0], 0.1)
            return q if p_section == "end p0" else q.transformed(*_MIRROR)
        top = np.array([-0.12, -0.1, 0.0]) * gap / np.hypot(0.12, 0.1)
        far = np.array([-0.5, -0.3, 0.0])
    # Capsule(p0, p1): Q's top q0 is p1 (centre + h z), its bottom q1 is p0
    q = Capsule(far, top, 0.1) if q_section == "top q0" else Capsule(top, far, 0.1)
    return q.transformed(*_MIRROR) if p_section == "end p1" else q


def _elliptical(p_section: str, q_section: str, overlap: float):
    """Elliptical capsule Q (a=0.15, b=0.08, c=0.05, l=0.6) touching P's section with its section."""
    a, b, c, half = 0.15, 0.08, 0.05, 0.3
    if p_section == "cylinder":
        if q_section == "cylinder":  # axis along y, a vertical
            return EllipticalCapsule([0.5, 0, 0.1 + a - overlap], np.column_stack([EZ, EX, EY]), a, b, c, 2 * half)
        rot = np.eye(3) if q_section == "top q0" else np.diag([1.0, -1.0, -1.0])
        return EllipticalCapsule([0.5, 0, -(0.1 + c + half - overlap)], rot, a, b, c, 2 * half)
    if q_section == "cylinder":
        q = EllipticalCapsule([-(0.1 + b - overlap), 0, 0], np.column_stack([EZ, EX, EY]), a, b, c, 2 * half)
    else:
        rot = np.column_stack([EY, EZ, EX]) if q_section == "top q0" else np.column_stack([EY, -EZ, -EX])
        q = EllipticalCapsule([-(0.1 + c + half - overlap), 0, 0], rot, a, b, c, 2 * half)
    return q.transformed(*_MIRROR) if p_section == "end p1" else q


FIG3 = list(itertools.product(("cylinder", "end p0", "end p1"), ("cylinder", "top q0", "bottom q1")))


@pytest.mark.parametrize("make", [_circular, _elliptical], ids=["circular Q", "elliptical Q"])
@pytest.mark.parametrize(("p_section", "q_section"), FIG3, ids=[f"P {p} - Q {q}" for p, q in FIG3])
def test_fig3_nine_cases(make, p_section, q_section):
    q = make(p_section, q_section, OVERLAP)
    exact = distance(P, q).distance
    assert abs(exact + OVERLAP) <= 1e-9  # the configuration overlaps by OVERLAP
    r = distance(P, q, method="paper")
    assert isinstance(r, PaperContact)
    assert r.collision
    assert r.case == f"P {p_section} / Q {q_section}"
    assert abs(r.distance - exact) <= 1e-9
    assert paper_collide(*P.packed(), *q.packed()) == (r.collision, r.distance)
    # the same configuration pulled apart: no collision
    apart = make(p_section, q_section, -OVERLAP)
    assert distance(P, apart).distance > 0
    assert not distance(P, apart, method="paper").collision


def test_paper_exact_for_circular_capsules():
    """For two circular capsules the scheme is complete: its decision equals the exact sign."""
    rng = np.random.default_rng(4)
    disagree = 0
    for _ in range(3000):
        a = random_shape("capsule", rng, 0.1, center=np.zeros(3))
        b = random_shape("capsule", rng, 0.1, center=rng.normal(size=3) * 0.15)
        exact = distance(a, b).distance
        if abs(exact) < 1e-9:
            continue
        disagree += distance(a, b, method="paper").collision != (exact < 0)
    assert disagree == 0


def test_parallel_axes_and_sphere_details():
    q = Capsule([0.2, 0.15, 0], [0.8, 0.15, 0], 0.1)  # parallel to P
    r = distance(P, q, method="paper")
    assert r.critical_points["p_c"] is None and r.collision
    assert r.d_m == pytest.approx(0.2)
    s = distance(Sphere([0.5, 0.0, 0.35], 0.1), EllipticalCapsule([0.5, 0, 0], np.eye(3), 0.1, 0.05, 0.04, 0.3),
                 method="paper")
    assert s.d_m == pytest.approx(0.1) and s.case == "none" and not s.collision
    assert s.distances["s_top"] == pytest.approx(0.35 - 0.15 - 0.04)


@pytest.mark.parametrize(("ka", "kb"), list(itertools.product(KINDS, KINDS)))
def test_kernel_equals_api_and_fallback(ka, kb):
    rng = np.random.default_rng(9)
    for _ in range(20):
        a = random_shape(ka, rng, 0.1, center=np.zeros(3))
        b = random_shape(kb, rng, 0.1, center=rng.normal(size=3) * 0.15)
        r = distance(a, b, method="paper")
        col, d = paper_collide(*a.packed(), *b.packed())
        assert (r.collision, r.distance) == (bool(col), d)
        if r.case == "exact fallback":
            assert {ka, kb} <= {"ellipsoid", "elliptical_capsule"} or ka == kb == "sphere"
            assert d == distance(a, b).distance


def test_ellipsoid_q_is_zero_length_elliptical_capsule():
    """The shoulder-girdle case: an ellipsoid Q is tested as an elliptical capsule of length 0."""
    ell = Ellipsoid([0.5, 0, -0.25], np.eye(3), [0.3, 0.2, 0.16])
    r = distance(P, ell, method="paper")
    assert r.collision and r.d_m == pytest.approx(0.1)
    far = Ellipsoid([0.5, 0, -0.3], np.eye(3), [0.3, 0.2, 0.16])
    assert not distance(P, far, method="paper").collision
