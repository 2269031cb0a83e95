"""The single-shape fitters on seeded random point clouds: enclosure, optimality, degenerate input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize, nnls
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from elcaps.errors import InvalidValueError
from elcaps.fitting import enclose, fit_kinds, fit_shape, overshoot
from elcaps.fitting.multi import clip, fit_link_shapes
from elcaps.fitting.verify import plane_violation, support_many
from elcaps.geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Sphere, shape_from_dict

KINDS = ("sphere", "capsule", "ellipsoid", "elliptical_capsule")


def cloud(kind: str, n: int, rng: np.random.Generator) -> np.ndarray:
    """A point cloud of a given family in its own frame (scale about 1)."""
    if kind == "blob":
        return rng.normal(size=(n, 3)) * rng.uniform(0.1, 1.0, size=3)
    if kind == "box":
        return rng.uniform(-1, 1, size=(n, 3)) * rng.uniform(0.1, 1.0, size=3)
    if kind == "rod":
        return np.column_stack([rng.normal(size=(n, 2)) * 0.05, rng.uniform(-1, 1, n)])
    if kind == "shell":
        d = rng.normal(size=(n, 3))
        return d / np.linalg.norm(d, axis=1, keepdims=True) * rng.uniform(0.2, 1.0, size=3)
    if kind == "one":
        return rng.normal(size=(1, 3))
    if kind == "two":
        return rng.normal(size=(2, 3))
    if kind == "collinear":
        return np.outer(rng.uniform(-1, 1, n), rng.normal(size=3)) + rng.normal(size=3)
    if kind == "coplanar":
        uv = rng.normal(size=(n, 2))
        basis = rng.normal(size=(2, 3))
        return uv @ basis + rng.normal(size=3)
    if kind == "duplicates":
        base = rng.normal(size=(4, 3))
        return base[rng.integers(0, 4, size=n)]
    raise ValueError(kind)


FAMILIES = ("blob", "box", "rod", "shell", "one", "two", "collinear", "coplanar", "duplicates")


def placed(points: np.ndarray, scale: float, seed: int) -> np.ndarray:
    rot = Rotation.random(random_state=seed).as_matrix()
    shift = np.random.default_rng(seed).normal(size=3) * 3 * scale
    return points * scale @ rot.T + shift


def finite_dict(d: dict) -> bool:
    vals = [v for k, v in d.items() if k != "shape"]
    return all(np.all(np.isfinite(np.asarray(v, dtype=float))) for v in vals)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(family=st.sampled_from(FAMILIES), n=st.integers(3, 80), scale=st.sampled_from([1e-3, 0.05, 1.0, 20.0]),
       seed=st.integers(0, 10_000))
def test_every_kind_encloses_every_point(family, n, scale, seed):
    pts = placed(cloud(family, n, np.random.default_rng(seed)), scale, seed)
    shapes = fit_kinds(pts, KINDS)
    assert set(shapes) == set(KINDS)
    for kind, shape in shapes.items():
        assert shape.kind == kind
        assert bool(np.all(shape.contains(pts))), (kind, family)
        assert finite_dict(shape.to_dict())
        assert np.isfinite(shape.volume) and shape.volume > 0


@pytest.mark.parametrize("family", ["one", "two", "collinear", "coplanar", "duplicates"])
@pytest.mark.parametrize("kind", KINDS)
def test_degenerate_input_gives_tiny_finite_shapes(family, kind):
    pts = cloud(family, 12, np.random.default_rng(1))
    shape = fit_shape(pts, kind)
    assert bool(np.all(shape.contains(pts)))
    assert finite_dict(shape.to_dict())
    extent = float(np.ptp(pts, axis=0).max())
    # no thicker than the point set needs: at most the bounding ball's volume
    assert shape.volume <= 4 / 3 * np.pi * (max(extent, 1e-9) * 0.87 + 1e-8) ** 3 * 1.01


def test_bad_points_are_rejected():
    with pytest.raises(InvalidValueError):
        fit_shape(np.zeros((0, 3)))
    with pytest.raises(InvalidValueError):
        fit_shape(np.array([[0.0, np.nan, 0.0]]))
    with pytest.raises(InvalidValueError):
        fit_shape(np.zeros((4, 2)))
    with pytest.raises(InvalidValueError):
        fit_shape(np.zeros((4, 3)), "cube")


# -- optimality against independent references ---------------------------------------------------
@pytest.mark.parametrize("seed", range(6))
def test_sphere_is_the_minimum_enclosing_ball(seed):
    rng = np.random.default_rng(seed)
    pts = cloud(["blob", "box", "shell"][seed % 3], 60, rng)
    s = fit_shape(pts, "sphere")

    # optimality certificate: the centre is a convex combination of the points on the sphere
    dist = np.linalg.norm(pts - s.center, axis=1)
    support = pts[dist >= s.radius * (1 - 1e-7)]
    assert 2 <= len(support) <= 8
    a = np.vstack([support.T, np.ones(len(support))])
    _, resid = nnls(a, np.append(s.center, 1.0))
    assert resid < 1e-6
    # and no local search finds a smaller ball
    ref = minimize(lambda c: np.linalg.norm(pts - c, axis=1).max(), pts.mean(axis=0), method="Nelder-Mead",
                   options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 20000})
    assert s.radius <= ref.fun * (1 + 1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_ellipsoid_recovers_a_sampled_ellipsoid(seed):
    rng = np.random.default_rng(seed)
    radii = rng.uniform(0.2, 1.0, size=3)
    rot = Rotation.random(random_state=seed).as_matrix()
    d = rng.normal(size=(3000, 3))
    surface = d / np.linalg.norm(d, axis=1, keepdims=True) * radii @ rot.T + 1.0
    e = fit_shape(surface, "ellipsoid")
    truth = 4 / 3 * np.pi * np.prod(radii)
    assert truth <= e.volume * (1 + 1e-3)
    assert e.volume <= truth * 1.01


@pytest.mark.parametrize("seed", range(4))
def test_capsule_recovers_a_sampled_capsule(seed):
    rng = np.random.default_rng(seed)
    r, half = rng.uniform(0.05, 0.3), rng.uniform(0.1, 0.8)
    rot = Rotation.random(random_state=seed).as_matrix()
    d = rng.normal(size=(4000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    pts = d * r
    pts[:, 2] += np.where(rng.random(4000) < 0.5, -half, half)
    side = rng.uniform(-half, half, 2000)
    ang = rng.uniform(0, 2 * np.pi, 2000)
    pts = np.vstack([pts, np.column_stack([r * np.cos(ang), r * np.sin(ang), side])]) @ rot.T
    truth = Capsule(rot @ [0, 0, -half], rot @ [0, 0, half], r)
    c = fit_shape(pts, "capsule")
    assert c.volume <= truth.volume * 1.01
    e = fit_shape(pts, "elliptical_capsule")
    assert e.volume <= truth.volume * 1.01


def pca_capsule_volume(pts: np.ndarray) -> float:
    """The PCA capsule baseline: principal axis, radius = largest distance to it, tight caps."""
    c = pts.mean(axis=0)
    axis = np.linalg.eigh(np.cov((pts - c).T))[1][:, -1]
    z = (pts - c) @ axis
    rho2 = np.maximum(((pts - c) ** 2).sum(axis=1) - z * z, 0)
    r = np.sqrt(rho2.max())
    s = np.sqrt(np.maximum(r * r - rho2, 0))
    length = max((z - s).max() - (z + s).min(), 0.0)
    return np.pi * r * r * length + 4 / 3 * np.pi * r**3


@pytest.mark.parametrize("family", ["blob", "box", "rod", "shell"])
@pytest.mark.parametrize("seed", range(3))
def test_fits_beat_simple_baselines(family, seed):
    rng = np.random.default_rng(seed)
    pts = placed(cloud(family, 150, rng), 0.3, seed)
    shapes = fit_kinds(pts, KINDS)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mid = 0.5 * (lo + hi)
    box_sphere = 4 / 3 * np.pi * np.linalg.norm(pts - mid, axis=1).max() ** 3
    box_ellipsoid = 4 / 3 * np.pi * np.prod((hi - lo) / 2 * np.sqrt(3))  # contains the bounding box
    assert shapes["sphere"].volume <= box_sphere * (1 + 1e-9)
    assert shapes["capsule"].volume <= pca_capsule_volume(pts) * (1 + 1e-6)
    assert shapes["ellipsoid"].volume <= box_ellipsoid
    best_simple = min(shapes["capsule"].volume, shapes["ellipsoid"].volume)
    assert shapes["elliptical_capsule"].volume <= best_simple * 1.02
    assert min(s.volume for s in shapes.values()) >= ConvexHull(pts).volume * (1 - 1e-9)


# -- volumes, dictionaries, certification --------------------------------------------------------
@pytest.mark.parametrize("kind", KINDS)
def test_volume_matches_monte_carlo(kind):
    rng = np.random.default_rng(3)
    shape = fit_shape(placed(cloud("box", 200, rng), 0.5, 3), kind)
    dirs = np.vstack([np.eye(3), -np.eye(3)])
    ext = np.array([shape.support(d) @ d for d in dirs])
    lo, hi = -ext[3:], ext[:3]
    n = 400_000
    samples = rng.uniform(lo, hi, size=(n, 3))
    frac = shape.contains(samples).mean()
    estimate = np.prod(hi - lo) * frac
    stderr = np.prod(hi - lo) * np.sqrt(frac * (1 - frac) / n)
    assert abs(estimate - shape.volume) < 4 * stderr


@pytest.mark.parametrize("kind", KINDS)
def test_dict_round_trip(kind):
    shape = fit_shape(placed(cloud("blob", 100, np.random.default_rng(5)), 0.2, 5), kind)
    back = shape_from_dict(shape.to_dict())
    assert type(back) is type(shape)
    np.testing.assert_allclose(back.packed()[1], shape.packed()[1], atol=1e-12)
    assert back.volume == pytest.approx(shape.volume, rel=1e-12)


@pytest.mark.parametrize("shape", [
    Sphere([0, 0, 0], 0.1),
    Capsule([0, 0, 0], [0, 0, 0.2], 0.1),
    Ellipsoid([0, 0, 0], np.eye(3), [0.1, 0.2, 0.3]),
    EllipticalCapsule([0, 0, 0], np.eye(3), 0.1, 0.2, 0.05, 0.3),
])
def test_enclose_grows_minimally(shape):
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(50, 3)) * 0.3
    grown = enclose(shape, pts)
    assert bool(np.all(grown.contains(pts)))
    assert grown.kind == shape.kind
    # a point now lies on the boundary: shrinking by 1e-6 (relative) leaves it out
    k = 1 - 1e-6
    if isinstance(grown, Sphere):
        smaller = Sphere(grown.center, grown.radius * k)
    elif isinstance(grown, Capsule):
        smaller = Capsule(grown.p0, grown.p1, grown.radius * k)
    elif isinstance(grown, Ellipsoid):
        smaller = Ellipsoid(grown.center, grown.rotation, grown.radii * k)
    else:
        smaller = EllipticalCapsule(grown.center, grown.rotation, grown.a * k, grown.b * k, grown.c * k, grown.length)
    assert not bool(np.all(smaller.contains(pts)))


def test_overshoot_against_brute_force():
    rng = np.random.default_rng(2)
    pts = rng.uniform(-1, 1, size=(200, 3)) * [0.3, 0.2, 0.1]
    hull = ConvexHull(pts)
    for kind in KINDS:
        shape = fit_shape(pts, kind)
        d = rng.normal(size=(20000, 3))
        surface = support_many(shape, d / np.linalg.norm(d, axis=1, keepdims=True))
        # distance outside the hull, a lower bound from the facet planes (exact on facet regions)
        outside = (surface @ hull.equations[:, :3].T + hull.equations[:, 3]).max(axis=1)
        ov = overshoot(shape, pts)
        assert ov >= outside.max() * 0.99  # a sampled estimate: within 1 %
        assert ov <= np.linalg.norm(np.ptp(pts, axis=0)) + 1e-9


def test_clip_covers_the_hull():
    rng = np.random.default_rng(4)
    pts = rng.normal(size=(300, 3))
    below, above = clip(pts, np.array([0.0, 0.0, 1.0]), 0.1)
    w = rng.dirichlet(np.ones(len(pts)) * 0.05, size=2000)
    inner = w @ pts
    hb, ha = ConvexHull(below), ConvexHull(above)

    def inside(h, x):
        return (x @ h.equations[:, :3].T + h.equations[:, 3]).max(axis=1) <= 1e-9

    assert bool(np.all(inside(hb, inner) | inside(ha, inner)))
    assert ConvexHull(pts).volume == pytest.approx(hb.volume + ha.volume, rel=1e-9)


def test_several_shapes_cover_the_whole_hull():
    rng = np.random.default_rng(6)
    # an L-shaped point set: one convex shape overshoots a lot
    a = rng.uniform(0, 1, size=(200, 3)) * [0.6, 0.1, 0.1]
    b = rng.uniform(0, 1, size=(200, 3)) * [0.1, 0.6, 0.1]
    pts = np.vstack([a, b])
    shapes = fit_link_shapes(pts, KINDS, max_overshoot=0.02, max_shapes=4)
    single = fit_link_shapes(pts, KINDS, max_overshoot=None)
    assert 1 < len(shapes) <= 4 and len(single) == 1
    hull_pts = rng.dirichlet(np.ones(len(pts)) * 0.05, size=5000) @ pts
    for x in (pts, hull_pts):
        covered = np.zeros(len(x), dtype=bool)
        for s in shapes:
            covered |= s.contains(x)
        assert bool(np.all(covered))
    assert max(overshoot(s, pts) for s in shapes) < overshoot(single[0], pts)


def test_half_spaces_are_kept_where_possible():
    rng = np.random.default_rng(7)
    pts = rng.uniform(-1, 1, size=(300, 3)) * [0.15, 0.1, 0.3]
    plane = np.array([[1.0, 0.0, 0.0, 0.155]])  # 5 mm beyond the box's +x face
    free = fit_shape(pts, "elliptical_capsule")
    assert plane_violation(free, plane) > 0.01
    kept = fit_link_shapes(pts, KINDS, max_overshoot=None, planes=plane)
    assert all(plane_violation(s, plane) < 1e-4 for s in kept)
    covered = np.zeros(len(pts), dtype=bool)
    for s in kept:
        covered |= s.contains(pts)
    assert bool(np.all(covered))


# -- the scalar kernels against numpy references ---------------------------------------------------
@pytest.mark.parametrize("seed", range(3))
def test_scalar_kernels_match_numpy(seed):
    from elcaps.fitting._kernels import rotated, rotvec_matrix
    from elcaps.fitting.ellipsoid import _inv_small
    from elcaps.fitting.sphere import _ball3, _ball4, min_circle

    rng = np.random.default_rng(seed)
    for n in (3, 4):  # Khachiyan's lifted moment matrices are 3 x 3 (ellipses) or 4 x 4
        a = rng.normal(size=(n, n)) + n * np.eye(n)
        np.testing.assert_allclose(_inv_small(a), np.linalg.inv(a), rtol=1e-12, atol=1e-12)
    p = rng.normal(size=(4, 3))
    c = np.empty(3)
    r2 = _ball4(p, 0, 1, 2, 3, c)  # circumsphere: every point at the same distance
    np.testing.assert_allclose(np.sum((p - c) ** 2, axis=1), r2, rtol=1e-10)
    r2 = _ball3(p, 0, 1, 2, c)  # circumcircle: centre in the points' plane, equidistant
    np.testing.assert_allclose(np.sum((p[:3] - c) ** 2, axis=1), r2, rtol=1e-10)
    assert abs(np.cross(p[1] - p[0], p[2] - p[0]) @ (c - p[0])) < 1e-10
    rot0 = Rotation.random(random_state=seed).as_matrix()
    rv = rng.normal(size=3)
    np.testing.assert_allclose(rotvec_matrix(*rv), Rotation.from_rotvec(rv).as_matrix(), atol=1e-14)
    np.testing.assert_allclose(rotated(rot0, *rv), rot0 @ Rotation.from_rotvec(rv).as_matrix(), atol=1e-14)
    w = rng.normal(size=(50, 2))
    center, radius = min_circle(w)
    ref = minimize(lambda x: np.linalg.norm(w - x, axis=1).max(), w.mean(axis=0), method="Nelder-Mead",
                   options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 20000})
    assert np.linalg.norm(w - center, axis=1).max() <= radius * (1 + 1e-12)
    assert radius <= ref.fun * (1 + 1e-9)


def test_frame_from_axis_batches_like_single_axes():
    from elcaps.geometry.shapes import frame_from_axis

    axes = np.vstack([np.random.default_rng(0).normal(size=(20, 3)), np.eye(3), [[0.0, 0.0, 0.0]]])
    frames = frame_from_axis(axes)
    assert frames.shape == (24, 3, 3) and frames.flags.c_contiguous
    for axis, frame in zip(axes, frames, strict=True):
        np.testing.assert_allclose(frame, frame_from_axis(axis), atol=1e-15)
        np.testing.assert_allclose(frame.T @ frame, np.eye(3), atol=1e-14)
        assert np.linalg.det(frame) > 0
        if np.linalg.norm(axis) > 0:
            np.testing.assert_allclose(frame[:, 2], axis / np.linalg.norm(axis), atol=1e-15)


@pytest.mark.parametrize("link", ["panda_link5", "panda_link6"])
def test_a_tighter_tolerance_never_fits_looser(load_cached, link):
    # panda's forearm and wrist: at 5 mm the cells' shapes could not keep the tolerance's support
    # half-spaces, the first split that did not help stopped the link, and it kept 2 shapes that
    # overshot 27 mm where 10 mm gave 5 shapes and 16 mm
    pts = np.asarray(load_cached("panda").vertices(link))
    worst = {}
    for tol in (0.01, 0.005):
        shapes = fit_link_shapes(pts, KINDS, max_overshoot=tol, max_shapes=8)
        covered = np.zeros(len(pts), dtype=bool)
        for s in shapes:
            covered |= s.contains(pts)
        assert bool(np.all(covered))
        worst[tol] = max(overshoot(s, pts) for s in shapes)
    assert worst[0.005] <= worst[0.01] + 1e-3
