"""The exact tier's cheap pre-tests (``elcaps.check.certificates``): a separating plane or a point inside both
shapes decides a shape pair before GJK. Checked on seeded random pairs of every kind near contact
against the narrow phase's certified signed distance (itself checked against coal and sampling in
test_narrowphase_*): ``APART`` only where the distance is positive, ``OVERLAP`` only where it is negative."""

from __future__ import annotations

import numpy as np
import pytest

from elcaps.check.certificates import APART, OVERLAP, UNDECIDED, ball_buffer, cheap_verdict, pose_balls
from elcaps.check.layout import SEG_D, SEG_INV_LEN2, SEG_LEN2, SEG_P0, SEG_R_INNER, SEG_R_OUTER, SEG_SIZE
from elcaps.geometry.narrowphase.api import distance
from elcaps.geometry.narrowphase.segment import axis_segment
from helpers import KINDS, random_shape


def _columns(*packed: np.ndarray) -> np.ndarray:
    """The world segment columns ``(SEG_SIZE, S)`` of packed shapes, as the checker's kernels pose them."""
    seg = np.zeros((SEG_SIZE, len(packed)))
    for s, p in enumerate(packed):
        seg[SEG_P0:SEG_D + 3, s] = axis_segment.py_func(p)
        seg[SEG_R_OUTER, s], seg[SEG_R_INNER, s] = p[12:15].max(), p[12:15].min()
        seg[SEG_LEN2, s] = seg[SEG_D:SEG_D + 3, s] @ seg[SEG_D:SEG_D + 3, s]
        seg[SEG_INV_LEN2, s] = 1.0 / seg[SEG_LEN2, s] if seg[SEG_LEN2, s] > 0 else 0.0
    return seg


@pytest.mark.parametrize("kind_b", KINDS)
@pytest.mark.parametrize("kind_a", KINDS)
def test_cheap_verdicts_agree_with_the_signed_distance(kind_a, kind_b):
    rng = np.random.default_rng([17, KINDS.index(kind_a), KINDS.index(kind_b)])
    counts = {APART: 0, OVERLAP: 0, UNDECIDED: 0}
    for _ in range(300):
        a = random_shape(kind_a, rng, 0.1)
        b = random_shape(kind_b, rng, 0.1, center=a.packed()[1][:3] + rng.normal(size=3) * 0.12)
        pa, pb = a.packed()[1], b.packed()[1]
        verdict = cheap_verdict(_columns(pa, pb), 0, 1, pa, pb)
        counts[verdict] += 1
        d = distance(a, b).distance
        if verdict == APART:
            assert d > 0.0, (a, b, d)
        elif verdict == OVERLAP:
            assert d < 0.0, (a, b, d)
    assert counts[APART] and counts[OVERLAP]  # both certificates are exercised


def test_bounding_balls_contain_the_shapes():
    rng = np.random.default_rng(5)
    for kind in KINDS:
        shapes = [random_shape(kind, rng, 0.1) for _ in range(20)]
        seg = _columns(*(s.packed()[1] for s in shapes))
        ball = ball_buffer(seg)
        pose_balls(seg, len(shapes), ball)
        for s, shape in enumerate(shapes):
            for d in rng.normal(size=(200, 3)):
                far = shape.support(d / np.linalg.norm(d))  # the shape's farthest point along d
                assert np.linalg.norm(far - ball[:3, s]) <= ball[3, s] + 1e-12


@pytest.mark.parametrize("flat", [False, True])
@pytest.mark.parametrize("kind_b", ["ellipsoid", "elliptical_capsule"])
@pytest.mark.parametrize("kind_a", ["ellipsoid", "elliptical_capsule"])
def test_support_and_reach_certificates_only_claim_real_overlaps(kind_a, kind_b, flat):
    """Each point certificate alone (a support point inside the other shape, the two ellipsoids reaching
    each other) is checked where it fires: the signed distance is negative. Flat shapes (the fitter's
    caps: one semi-axis 1e-7 m) and near-contact placements included; each certificate fires often."""
    from elcaps.check.certificates import _reach_across, _support_inside
    from elcaps.geometry.shapes import EllipticalCapsule

    rng = np.random.default_rng([29, KINDS.index(kind_a), KINDS.index(kind_b), int(flat)])
    fired = {"support": 0, "reach": 0}
    for _ in range(400):
        a = random_shape(kind_a, rng, 0.1)
        b = random_shape(kind_b, rng, 0.1, center=a.packed()[1][:3] + rng.normal(size=3) * 0.1)
        if flat:
            p = b.packed()[1]
            b = EllipticalCapsule(p[:3], p[3:12].reshape(3, 3), p[12], p[13], 1e-7, 2 * p[15])
        pa, pb = a.packed()[1], b.packed()[1]
        n = pb[:3] - pa[:3]
        d = distance(a, b).distance
        if _support_inside(pa, pb, *n) or _support_inside(pb, pa, *(-n)):
            fired["support"] += 1
            assert d < 0.0, (a, b, d)
        if _reach_across(pa, pb, *n):
            fired["reach"] += 1
            assert d < 0.0, (a, b, d)
    assert fired["support"] >= 20 and fired["reach"] >= 10, fired
