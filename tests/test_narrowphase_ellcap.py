"""Elliptical capsules against coal on dense polytopes that bracket them from inside and outside.

The inner polytope is the hull of points on the surface (so it lies inside the elliptical capsule);
the outer one is the inner one scaled about the centre until every facet plane reaches the shape's
support plane (so it contains the shape). Signed distance decreases under inclusion, hence
``coal(outer) <= exact <= coal(inner)``; the bracket is ~1e-6 m wide at these scales.
"""

from __future__ import annotations

import coal
import numpy as np
import pytest

from elcaps.geometry.narrowphase import distance
from elcaps.geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Sphere
from helpers import coal_convex, coal_distance, coal_object, ellcap_bracket, random_rotation

_IDENTITY = coal.Transform3s()


def _bracketed(shape: EllipticalCapsule):
    inner, outer, _ = ellcap_bracket(shape, n_ring=360, n_lat=90)
    return (coal_convex(inner), _IDENTITY), (coal_convex(outer), _IDENTITY)


def _cases():
    rng = np.random.default_rng(23)
    cases = []
    for scale in (0.01, 0.03):
        e = EllipticalCapsule(rng.normal(size=3) * scale, random_rotation(rng), 1.0 * scale, 0.6 * scale,
                              0.4 * scale, 1.5 * scale)
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        far = e.support(d) + d * 0.3 * scale  # a point beyond the support plane along d
        cases.append((f"sphere s={scale}", e, Sphere(far + d * 0.2 * scale, 0.2 * scale)))
        axis = np.cross(d, rng.normal(size=3))
        axis *= scale / np.linalg.norm(axis)
        cases.append((f"capsule s={scale}", e, Capsule(far + d * 0.25 * scale - axis, far + d * 0.25 * scale + axis,
                                                       0.2 * scale)))
        cases.append((f"ellipsoid s={scale}", e, Ellipsoid(far + d * 0.5 * scale, random_rotation(rng),
                                                           scale * np.array([0.5, 0.3, 0.2]))))
        cases.append((f"capsule penetrating s={scale}", e, Capsule(far - d * 0.4 * scale - axis,
                                                                   far - d * 0.4 * scale + axis, 0.2 * scale)))
    e2 = EllipticalCapsule([0, 0, 0], random_rotation(rng), 0.012, 0.006, 0.004, 0.01)
    d = np.array([1.0, 0.0, 0.0])
    cases.append(("ellcap s=0.01", e2, EllipticalCapsule(e2.support(d) + [0.016, 0.001, 0.0], random_rotation(rng),
                                                          0.01, 0.007, 0.005, 0.01)))
    return cases


@pytest.mark.parametrize(("name", "ellcap", "other"), _cases(), ids=[c[0] for c in _cases()])
def test_ellcap_within_coal_polytope_bracket(name, ellcap, other):
    exact = distance(ellcap, other).distance
    inner, outer = _bracketed(ellcap)
    if isinstance(other, EllipticalCapsule):
        o_inner, o_outer = _bracketed(other)
    else:
        o_inner = o_outer = coal_object(other)
    upper = coal_distance(inner, o_inner)
    lower = coal_distance(outer, o_outer)
    width = upper - lower
    assert 0.0 <= width <= 2e-6, width
    assert lower - 1e-9 <= exact <= upper + 1e-9, (lower, exact, upper)
