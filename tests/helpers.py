"""Helpers shared by the test modules (test modules never import each other): random shapes and
coal references for the narrow-phase tests. No tests here."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from elcaps.check.exact import ExactTier, coal_hulls
from elcaps.geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Shape, Sphere

KINDS = ("sphere", "capsule", "ellipsoid", "elliptical_capsule")


def quiet_robot(name: str):
    """``load_robot(name)`` without the SRDF audit's warnings (tests that do not check them)."""
    import warnings

    from elcaps.robot.model import load_robot

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_robot(name)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    return Rotation.random(random_state=rng.integers(2**31)).as_matrix()


def random_shape(kind: str, rng: np.random.Generator, scale: float, center=None) -> Shape:
    """A random shape of size ~``scale`` m centred near ``center`` (3,)."""
    c = rng.normal(size=3) * scale if center is None else np.asarray(center, dtype=float)
    if kind == "sphere":
        return Sphere(c, scale * rng.uniform(0.2, 1.0))
    if kind == "capsule":
        axis = rng.normal(size=3)
        axis *= scale * rng.uniform(0.2, 1.5) / np.linalg.norm(axis)
        return Capsule(c - axis / 2, c + axis / 2, scale * rng.uniform(0.1, 0.6))
    if kind == "ellipsoid":
        return Ellipsoid(c, random_rotation(rng), scale * rng.uniform(0.1, 1.0, size=3))
    return EllipticalCapsule(c, random_rotation(rng), *(scale * rng.uniform(0.1, 1.0, size=3)),
                             scale * rng.uniform(0.0, 1.5))


def coal_object(shape: Shape):
    """(coal geometry, Transform3s) for a sphere, capsule or ellipsoid."""
    if isinstance(shape, Sphere):
        return coal.Sphere(shape.radius), coal.Transform3s(np.eye(3), shape.center)
    if isinstance(shape, Capsule):
        _, p = shape.packed()
        return coal.Capsule(shape.radius, 2 * p[15]), coal.Transform3s(p[3:12].reshape(3, 3), p[0:3])
    if isinstance(shape, Ellipsoid):
        return coal.Ellipsoid(*shape.radii), coal.Transform3s(shape.rotation, shape.center)
    raise TypeError(type(shape))


def coal_request() -> coal.DistanceRequest:
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    req.gjk_tolerance = 1e-12
    req.gjk_max_iterations = 2000
    req.epa_tolerance = 1e-12
    req.epa_max_iterations = 2000
    return req


def coal_distance(a, b, req=None) -> float:
    """coal's signed distance between two (geometry, transform) pairs."""
    req = coal_request() if req is None else req
    res = coal.DistanceResult()
    return coal.distance(a[0], a[1], b[0], b[1], req, res)


def ellcap_points(shape: EllipticalCapsule, n_ring: int, n_lat: int) -> np.ndarray:
    """(K, 3) points on the surface of an elliptical capsule (world frame).

    ``n_ring`` points around each ellipse, ``n_lat`` latitude rings per end cap.
    """
    theta = np.linspace(0, np.pi / 2, n_lat + 1)  # 0 = equator, pi/2 = pole
    h = shape.length / 2
    pts = []
    for sgn in (-1.0, 1.0):
        for i, th in enumerate(theta):
            if i == n_lat:
                pts.append([[0.0, 0.0, sgn * (h + shape.c)]])
                continue
            # fewer points towards the poles (coal's hull allows a bounded number of neighbours)
            n = max(8, round(n_ring * np.cos(th)))
            phi = 2 * np.pi * (np.arange(n) + 0.5 * (i % 2)) / n
            pts.append(np.column_stack([shape.a * np.cos(th) * np.cos(phi), shape.b * np.cos(th) * np.sin(phi),
                                        np.full(n, sgn * (h + shape.c * np.sin(th)))]))
    local = np.vstack(pts)
    return local @ shape.rotation.T + shape.center


def ellcap_bracket(shape: EllipticalCapsule, n_ring: int = 720, n_lat: int = 180):
    """Two coal Convex hulls: inscribed (surface points) and circumscribed (scaled-out) polytopes.

    The circumscribed hull is the inscribed one scaled about the centre (in the local frame, per
    cylinder/cap) by the inverse of its inradius ratio, computed as the smallest value of
    max_{facet} 1/(the shape's support / facet offset).
    """
    from scipy.spatial import ConvexHull

    inner = ellcap_points(shape, n_ring, n_lat)
    hull = ConvexHull(inner)
    # each facet n.x <= o; circumscribe by pushing every facet out to the shape's support value
    normals = hull.equations[:, :3]
    offsets = -hull.equations[:, 3]
    h = support_values(shape, normals)
    factor = np.max((h - (normals @ shape.center)) / (offsets - normals @ shape.center))
    outer = (inner - shape.center) * factor + shape.center
    return inner, outer, factor


def fibonacci_directions(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = np.pi * (1 + 5**0.5) * k
    rho = np.sqrt(1 - z * z)
    return np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])


def support_values(shape: Shape, dirs: np.ndarray) -> np.ndarray:
    """Support function of ``shape`` for each direction (K, 3) -> (K,), vectorised from the packed form."""
    _, p = shape.packed()
    c, rot, radii, h = p[0:3], p[3:12].reshape(3, 3), p[12:15], p[15]
    local = dirs @ rot
    return dirs @ c + np.linalg.norm(local * radii, axis=1) + h * np.abs(local[:, 2])


def sampled_signed_distance(a: Shape, b: Shape, n: int = 40000, refine: int = 6) -> float:
    """Independent reference: sd = max over unit m of -h_A(m) - h_B(-m) (support functions).

    Dense Fibonacci sampling, then Nelder–Mead refinement (scipy) from the best ``refine`` samples.
    """
    from scipy.optimize import minimize

    dirs = fibonacci_directions(n)
    g = -support_values(a, dirs) - support_values(b, -dirs)
    best = float(g.max())
    for i in np.argsort(-g)[:refine]:
        m0 = dirs[i]
        e1 = np.cross(m0, [1.0, 0, 0] if abs(m0[0]) < 0.9 else [0, 1.0, 0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(m0, e1)

        def f(x, m0=m0, e1=e1, e2=e2):
            m = m0 + x[0] * e1 + x[1] * e2
            m = (m / np.linalg.norm(m))[None]
            return float(support_values(a, m)[0] + support_values(b, -m)[0])

        r = minimize(f, np.zeros(2), method="Nelder-Mead",
                     options={"xatol": 1e-13, "fatol": 1e-15, "maxiter": 4000,
                              "initial_simplex": [[0, 0], [0.02, 0], [0, 0.02]]})
        best = max(best, -r.fun)
    return best


def capsule_ends(c: Capsule) -> tuple[np.ndarray, np.ndarray]:
    """End points exactly as the kernels see them (from the packed form)."""
    _, p = c.packed()
    z = p[3:12].reshape(3, 3)[:, 2]
    return p[0:3] - p[15] * z, p[0:3] + p[15] * z


def surface_residual(shape: Shape, x: np.ndarray) -> float:
    """An upper bound (to first order) of the distance from ``x`` (3,) to the surface of ``shape``.

    Spheres/capsules: |distance to the centre/segment - r| (exact); ellipsoidal shapes:
    |ρ - 1|·max(a, b, c) with ρ the normalised radius at the clamped axial position.
    """
    _, p = shape.packed()
    c, rot, (a, b, cc), h = p[0:3], p[3:12].reshape(3, 3), p[12:15], p[15]
    y = rot.T @ (np.asarray(x) - c)
    y[2] -= np.clip(y[2], -h, h)
    if isinstance(shape, (Sphere, Capsule)):
        return abs(float(np.linalg.norm(y)) - a)
    rho = np.sqrt((y[0] / a) ** 2 + (y[1] / b) ** 2 + (y[2] / cc) ** 2)
    return abs(float(rho) - 1.0) * max(a, b, cc)


def coal_convex(points: np.ndarray):
    """A coal convex hull (with neighbours, for fast support queries) of points (K, 3)."""
    v = coal.StdVec_Vec3s()
    v.extend([np.asarray(p, dtype=np.float64) for p in points])
    return coal.Convex.convexHull(v, False, "")


# -- the exact tier's hull reference ---------------------------------------------------------------
TIGHT_GJK = 1e-9  # coal's relative GJK tolerance in the reference (default 1e-6)
DEFAULT_GJK_SLACK = 1e-5  # m: largest gap allowed where coal's default tolerance says "collide"


def coal_hull_reference(tier: ExactTier, Q: np.ndarray, distances: bool = False):
    """coal on the tier's hulls built as coal.Convex: (N, P) verdicts with a tight GJK tolerance,
    (N, P) GJK distances, and (N, P) verdicts with coal's default collision request."""
    robot, hulls = tier.robot, tier.hulls
    convex = coal_hulls(hulls)
    data = robot.model.createData()
    # coal's default GJK (relative gap 1e-6) and a tight one (absolute gap 1e-12 m): both report upper
    # bounds when they find a separation, each is sometimes the looser one, the smaller is kept
    creq, dreq, tight = coal.CollisionRequest(), coal.DistanceRequest(), coal.DistanceRequest()
    ctight = coal.CollisionRequest()
    ctight.gjk_tolerance = TIGHT_GJK
    ctight.gjk_max_iterations = 1000
    tight.gjk_convergence_criterion = coal.GJKConvergenceCriterion.DualityGap
    tight.gjk_convergence_criterion_type = coal.GJKConvergenceCriterionType.Absolute
    tight.gjk_tolerance = 1e-12
    tight.gjk_max_iterations = 1000
    pos = {int(g): i for i, g in enumerate(hulls.geometry_ids)}
    hit = np.zeros((len(Q), tier.n_pairs), dtype=bool)
    hit_default = np.zeros_like(hit)
    dist = np.full((len(Q), tier.n_pairs), np.inf)
    for i, q in enumerate(Q):
        pin.forwardKinematics(robot.model, data, q)
        poses = [coal.Transform3s(data.oMi[int(j)].rotation, data.oMi[int(j)].translation) for j in hulls.joint]
        for p in range(tier.n_pairs):
            for ga, gb in tier.geometry_pairs[tier.pair_offsets[p]:tier.pair_offsets[p + 1]]:
                a, b = pos[int(ga)], pos[int(gb)]
                if coal.collide(convex[a], poses[a], convex[b], poses[b], ctight, coal.CollisionResult()):
                    hit[i, p] = True
                if coal.collide(convex[a], poses[a], convex[b], poses[b], creq, coal.CollisionResult()):
                    hit_default[i, p] = True
                if distances:
                    d = coal.distance(convex[a], poses[a], convex[b], poses[b], dreq, coal.DistanceResult())
                    e = coal.distance(convex[a], poses[a], convex[b], poses[b], tight, coal.DistanceResult())
                    dist[i, p] = min(dist[i, p], min(d, e) if d > 0 and e > 0 else d)
    return hit, dist, hit_default
