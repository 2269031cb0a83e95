"""The certified Newton solver and the fast collision decision against GJK / EPA and sampling.

The reference for separated pairs is the narrow phase's own GJK (``kernels._gjk_epa``, the path
taken when Newton does not certify), itself tested against coal and polytope brackets; the
lower bound ``separation_bound(n) <= distance`` is checked on its own.
"""

from __future__ import annotations

import numpy as np
import pytest

from elcaps.geometry.narrowphase.kernels import _gjk_epa, overlap_fast, signed_distance
from elcaps.geometry.narrowphase.newton import (
    NEWTON_TOL,
    axis_start,
    newton_distance,
    newton_flat_caps,
    separation_bound,
)
from elcaps.geometry.narrowphase.penetration import depth_lower_bound
from elcaps.geometry.shapes import EllipticalCapsule
from helpers import random_rotation, random_shape, sampled_signed_distance

KINDS = ("sphere", "capsule", "ellipsoid", "elliptical_capsule")
CODE = {"sphere": 0, "capsule": 1, "ellipsoid": 2, "elliptical_capsule": 3}


def _gjk_value(ka, pa, kb, pb):
    wa, wb, n = np.empty(3), np.empty(3), np.empty(3)
    if ka > kb:
        return _gjk_epa(kb, pb, ka, pa, wb, wa, n)
    return _gjk_epa(ka, pa, kb, pb, wa, wb, n)


def _random_pair(kind_b, rng, scale, spread):
    """An elliptical capsule about the origin and a ``kind_b`` shape about ``spread * scale`` away:
    ``(a, b, ka, pa, kb, pb, axis_start(pa, pb))``."""
    a = random_shape("elliptical_capsule", rng, scale)
    b = random_shape(kind_b, rng, scale, center=rng.normal(size=3) * scale * spread)
    ka, pa = a.packed()
    kb, pb = b.packed()
    return a, b, ka, pa, kb, pb, axis_start(pa, pb)


@pytest.mark.parametrize("scale", [0.001, 0.1, 1.0])
@pytest.mark.parametrize("kind_b", ["capsule", "ellipsoid", "elliptical_capsule"])
def test_newton_equals_gjk_and_is_certified(kind_b, scale):
    rng = np.random.default_rng(int(scale * 1000) + CODE[kind_b])
    certified = 0
    for _ in range(150):
        a, b, ka, pa, kb, pb, (ok, nx, ny, nz, sa, act_a, sb, act_b) = _random_pair(kind_b, rng, scale, 1.5)
        if not ok:
            continue
        r = newton_distance(pa, pb, nx, ny, nz, sa, act_a, sb, act_b, False, False)
        if not r[0]:
            continue
        certified += 1
        ref = _gjk_value(ka, pa, kb, pb)
        assert abs(r[1] - ref) <= 1e-9 * max(scale, 1e-2)
        wa, wb = np.array(r[2:5]), np.array(r[5:8])
        assert abs(np.linalg.norm(wb - wa) - r[1]) <= 1e-12 * max(1.0, r[1])
        n = (wb - wa) / r[1]
        assert separation_bound(pa, pb, *n) <= r[1] * (1 + 1e-14) + 1e-15  # a lower bound, any direction
        assert a.contains(wa[None], 1e-7 * scale)[0] and b.contains(wb[None], 1e-7 * scale)[0]
        # the kernel orders the arguments by kind (here B first): another Newton path, both certified
        d = signed_distance(ka, pa, kb, pb, np.empty(3), np.empty(3), np.empty(3))
        assert abs(d - r[1]) <= 2 * NEWTON_TOL
    assert certified >= 50  # the random pairs are mostly separated: Newton must certify most of them


@pytest.mark.parametrize("scale", [0.001, 0.1, 1.0])
@pytest.mark.parametrize("kind_b", ["capsule", "ellipsoid", "elliptical_capsule"])
def test_newton_apart_only_stops_at_a_certified_separation(kind_b, scale):
    """``apart_only`` (the collision test's Newton): whenever it says apart, GJK says so too and its
    value is a positive lower bound of GJK's distance, in at most the full solve's iterations; it says
    apart wherever the full solve certifies a distance, and never where the shapes overlap."""
    rng = np.random.default_rng(int(scale * 1000) + 3 * CODE[kind_b])
    apart = 0
    for spread in (1.5, 0.7):
        for _ in range(150):
            _a, _b, ka, pa, kb, pb, (ok, nx, ny, nz, sa, act_a, sb, act_b) = _random_pair(kind_b, rng, scale, spread)
            if not ok:
                continue
            ref = _gjk_value(ka, pa, kb, pb)
            quick = newton_distance(pa, pb, nx, ny, nz, sa, act_a, sb, act_b, False, True)
            full = newton_distance(pa, pb, nx, ny, nz, sa, act_a, sb, act_b, False, False)
            if quick[0]:
                apart += 1
                assert ref > 0.0 and 0.0 < quick[1] <= ref + 1e-12 * max(scale, 1.0)
                assert quick[8] <= full[8]
            if full[0]:
                assert quick[0]
    assert apart >= 50


@pytest.mark.parametrize("scale", [0.001, 0.1, 1.0])
@pytest.mark.parametrize("kind_b", ["sphere", "capsule", "ellipsoid", "elliptical_capsule"])
def test_newton_penetration_equals_epa_and_is_certified(kind_b, scale):
    """Overlapping pairs: where signed Newton certifies, it equals EPA (within the separated pairs'
    tolerance), its witnesses lie on the shapes and ``|w_B - w_A|`` is the depth."""
    rng = np.random.default_rng(int(scale * 1000) + 7 * CODE[kind_b])
    penetrating = certified = 0
    for _ in range(120):
        a, b, ka, pa, kb, pb, (ok, nx, ny, nz, sa, act_a, sb, act_b) = _random_pair(kind_b, rng, scale, 0.7)
        ref = _gjk_value(ka, pa, kb, pb)
        if not ok or ref >= 0.0:
            continue
        penetrating += 1
        r = newton_distance(pa, pb, nx, ny, nz, sa, act_a, sb, act_b, True, False)
        if not r[0]:
            continue
        certified += 1
        assert r[1] < 0.0 and abs(r[1] - ref) <= 1e-9 * max(scale, 1e-2)  # (as the separated pairs)
        wa, wb = np.array(r[2:5]), np.array(r[5:8])
        assert abs(np.linalg.norm(wb - wa) + r[1]) <= NEWTON_TOL  # (the gap of the certificate)
        n = (wa - wb) / np.linalg.norm(wa - wb)  # A towards B: B's deepest point lies behind A's
        assert separation_bound(pa, pb, *n) <= r[1] + NEWTON_TOL  # (any direction's L is below the distance)
        assert a.contains(wa[None], 1e-9 * scale)[0] and b.contains(wb[None], 1e-9 * scale)[0]
        d = signed_distance(ka, pa, kb, pb, np.empty(3), np.empty(3), np.empty(3))
        assert abs(d - r[1]) <= 3 * NEWTON_TOL
    assert penetrating >= 20 and certified >= 0.6 * penetrating


@pytest.mark.parametrize("kind_b", ["capsule", "ellipsoid", "elliptical_capsule"])
def test_depth_lower_bound_never_exceeds_the_depth(kind_b):
    """The tangent-ellipsoid bound holds for any direction and segment parameters, not only at an
    optimum: against the independent support-sampling reference (whose depth is an upper bound)."""
    rng = np.random.default_rng(11 + CODE[kind_b])
    applied = 0
    for _ in range(60):
        a = random_shape("elliptical_capsule", rng, 0.1)
        b = random_shape(kind_b, rng, 0.1, center=rng.normal(size=3) * 0.05)
        ka, pa = a.packed()
        kb, pb = b.packed()
        depth = -sampled_signed_distance(a, b, n=4000, refine=2)
        wa, wb, normal = np.empty(3), np.empty(3), np.empty(3)
        _gjk_epa(ka, pa, kb, pb, wa, wb, normal) if ka <= kb else _gjk_epa(kb, pb, ka, pa, wb, wa, normal)
        normal *= 1.0 if ka <= kb else -1.0  # (A towards B)
        for k in range(10):  # random directions, and directions near EPA's (where the bound applies)
            n = rng.normal(size=3) * (1.0 if k < 5 else 0.05) + (0.0 if k < 5 else normal)
            n /= np.linalg.norm(n)
            lower = depth_lower_bound(pa, pb, *n, rng.uniform(-1, 1), rng.uniform(-1, 1))
            if lower >= 0.0:
                applied += 1
                assert depth > 0.0 and lower <= depth + 1e-12
    assert applied >= 15


@pytest.mark.parametrize("kind_b", KINDS)
def test_flat_caps_start(kind_b):
    """Near-cylinders (cap height c from 1e-8 a to 0.01 a, as the fitter makes for boxes) with the
    other shape in front of an end face: the start on the axis certifies, with GJK's value, and the
    kernel's distance agrees with it whichever start certified first."""
    rng = np.random.default_rng(40 + CODE[kind_b])
    rescued = 0
    for _ in range(120):
        rot = random_rotation(rng)
        a_, b_ = rng.uniform(0.03, 0.1, size=2)
        h = rng.uniform(0.02, 0.15)
        cap = EllipticalCapsule(np.zeros(3), rot, a_, b_, min(a_, b_) * 10 ** rng.uniform(-8, -2), 2 * h)
        ka, pa = cap.packed()
        lateral = rot[:, :2] @ (rng.uniform(-0.7, 0.7, size=2) * [a_, b_])
        centre = rot[:, 2] * (h + rng.uniform(0.05, 0.3)) * rng.choice([-1, 1]) + lateral
        other = random_shape(kind_b, rng, 0.03, center=centre)
        kb, pb = other.packed()
        ref = _gjk_value(ka, pa, kb, pb)
        if ref <= 1e-6:
            continue
        r = newton_flat_caps(pa, pb, False)
        if r[0]:
            rescued += 1
            assert abs(r[1] - ref) <= 1e-9
            wa, wb = np.array(r[2:5]), np.array(r[5:8])
            assert cap.contains(wa[None], 1e-9)[0] and other.contains(wb[None], 1e-9)[0]
        d = signed_distance(ka, pa, kb, pb, np.empty(3), np.empty(3), np.empty(3))
        assert abs(d - ref) <= 1e-9
    assert rescued >= 110  # the start from the axes' closest points alone certifies about 8 %


@pytest.mark.parametrize("kind_a", KINDS)
@pytest.mark.parametrize("kind_b", ["ellipsoid", "elliptical_capsule"])
def test_overlap_fast_equals_exact_sign(kind_a, kind_b):
    rng = np.random.default_rng(CODE[kind_a] * 7 + CODE[kind_b])
    checked = 0
    for _ in range(300):
        a = random_shape(kind_a, rng, 0.1)
        b = random_shape(kind_b, rng, 0.1, center=rng.normal(size=3) * 0.08)
        ka, pa = a.packed()
        kb, pb = b.packed()
        d = signed_distance(ka, pa, kb, pb, np.empty(3), np.empty(3), np.empty(3))
        if abs(d) <= 1e-9:
            continue
        checked += 1
        assert overlap_fast(ka, pa, kb, pb) == (d < 0.0)
    assert checked >= 250


def test_support_point_certificate_on_flat_capsules():
    """Flat wide elliptical capsules (a torso) against thin ones (an arm) crossing beside their axes:
    the pairs that each shape's support point towards the other decides (strictly inside the other
    shape) before Newton overlap by the independent sampled support-function reference, and
    ``overlap_fast`` agrees with that reference's sign on every pair farther than 1e-6 m from contact."""
    from elcaps.geometry.narrowphase.kernels import _inside, axis_segment, segment_segment_params
    from elcaps.geometry.narrowphase.support import support
    from helpers import sampled_signed_distance

    rng = np.random.default_rng(23)
    fired = checked = 0
    for _ in range(40):
        rot = random_rotation(rng)
        torso = EllipticalCapsule(np.zeros(3), rot, 0.16, 0.09, rng.uniform(0.02, 0.05), 0.2)
        side = rot[:, 0] * rng.uniform(0.15, 0.21) + rot[:, 1] * rng.normal() * 0.03  # axis just outside
        arm = EllipticalCapsule(side, random_rotation(rng), 0.04, 0.035, 0.03, rng.uniform(0.1, 0.3))
        (ka, pa), (kb, pb) = torso.packed(), arm.packed()
        s, t = segment_segment_params.py_func(*axis_segment.py_func(pa), *axis_segment.py_func(pb))
        sa, sb = axis_segment.py_func(pa), axis_segment.py_func(pb)
        x = np.array(sa[:3]) + s * np.array(sa[3:])
        y = np.array(sb[:3]) + t * np.array(sb[3:])
        n = (y - x) / np.linalg.norm(y - x)
        deep_b = _inside.py_func(pa, *support.py_func(pb, False, *-n))
        deep_a = _inside.py_func(pb, *support.py_func(pa, False, *n))
        if not (_inside.py_func(pb, *x) or _inside.py_func(pa, *y)) and (deep_a or deep_b):
            fired += 1
            assert sampled_signed_distance(torso, arm) < 0.0
        ref = sampled_signed_distance(torso, arm)
        if abs(ref) > 1e-6:
            checked += 1
            assert overlap_fast(ka, pa, kb, pb) == (ref < 0.0)
    assert fired >= 5 and checked >= 30
