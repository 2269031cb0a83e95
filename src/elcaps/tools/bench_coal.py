"""coal through Pinocchio, the reference side of the benchmarks: geometry models, timed loops and
reference distances independent of elcaps' kernels.

The fitted shapes become coal geometry through :mod:`elcaps.export.geometry_model` (their single
home); only the dense inner hull of :func:`coal_pair_distances` is built here.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..body import BodyModel
from ..export.geometry_model import coal_shape
from ..geometry.shapes import EllipticalCapsule, Shape
from ..robot.primitives import coal_convex

if TYPE_CHECKING:
    from ..robot.model import Robot


def _support_hull(shape: EllipticalCapsule, directions: int):
    """``(coal.Convex, placement in the link frame)``: the hull of the shape's support points in
    ``directions`` seeded random directions (inside the shape, denser than any export)."""
    d = np.random.default_rng(0).normal(size=(directions, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    world = np.array([shape.support(v) for v in d])
    local = (world - shape.center) @ shape.rotation
    return coal_convex(local), pin.SE3(shape.rotation, shape.center)


def _reference_geometry(shape: Shape, support_directions: int | None):
    if isinstance(shape, EllipticalCapsule) and support_directions is not None:
        return _support_hull(shape, support_directions)
    geom, placement, _ = coal_shape(shape)
    return geom, placement


def coal_pair_distances(robot: Robot, body: BodyModel, q: np.ndarray,
                        support_directions: int | None = 4000) -> dict[tuple[str, str], float]:
    """coal's distance between the shapes of each active pair of ``body`` at one configuration (nq,).

    The smallest over the two links' shapes; a reference independent of elcaps' kernels. Spheres,
    capsules and ellipsoids are coal's exact primitives; an elliptical capsule is the hull of its
    support points in ``support_directions`` directions (inside it: distances at least elcaps'),
    or with None its enclosing export mesh (:func:`elcaps.export.coal_shape`: at most elcaps').
    """
    import coal

    poses = robot.link_placements(q)
    geoms = {link: [_reference_geometry(s, support_directions) for s in body.shapes_of(link)] for link in body.links}
    out = {}
    for a, b in body.pairs:
        best = np.inf
        for ga, pa in geoms.get(a, []):
            for gb, pb in geoms.get(b, []):
                ta, tb = poses[a] * pa, poses[b] * pb
                best = min(best, coal.distance(ga, coal.Transform3s(ta.rotation, ta.translation),
                                               gb, coal.Transform3s(tb.rotation, tb.translation),
                                               coal.DistanceRequest(), coal.DistanceResult()))
        out[(a, b)] = best
    return out


def mesh_geometry_model(robot: Robot, pairs: Sequence[tuple[str, str]]) -> pin.GeometryModel:
    """The robot's collision meshes with one collision pair per geometry pair of each link pair."""
    gm = robot.collision_model.copy()
    gm.removeAllCollisionPairs()
    for a, b in pairs:
        for i in robot.geometry_ids(a):
            for j in robot.geometry_ids(b):
                gm.addCollisionPair(pin.CollisionPair(i, j))
    return gm


def pin_loop(robot: Robot, gm: pin.GeometryModel, q: np.ndarray, distances: bool) -> Callable[[], None]:
    """A run of ``computeDistances`` (or ``computeCollisions``, stop at first) over ``q (N, nq)``,
    one configuration per call."""
    model = robot.model
    data = model.createData()
    gd = pin.GeometryData(gm)
    rows = list(q)

    def run() -> None:
        for qk in rows:
            if distances:
                pin.computeDistances(model, data, gm, gd, qk)
            else:
                pin.computeCollisions(model, data, gm, gd, qk, True)

    return run


def coal_link_distances(robot: Robot, gm: pin.GeometryModel, pairs: Sequence[tuple[str, str]],
                        q: np.ndarray) -> np.ndarray:
    """(N, len(pairs)) coal distances through Pinocchio: per link pair the smallest over its shape
    pairs (``gm`` from :func:`elcaps.export.to_geometry_model`, objects named ``<link>_<k>``)."""
    model, data, gd = robot.model, robot.model.createData(), pin.GeometryData(gm)
    link_of = [o.name.rsplit("_", 1)[0] for o in gm.geometryObjects]
    column = {frozenset(p): k for k, p in enumerate(pairs)}
    cols = np.array([column[frozenset((link_of[cp.first], link_of[cp.second]))] for cp in gm.collisionPairs])
    out = np.full((len(q), len(pairs)), np.inf)
    for k, qk in enumerate(q):
        pin.computeDistances(model, data, gm, gd, qk)
        np.minimum.at(out[k], cols, [r.min_distance for r in gd.distanceResults])
    return out


def coal_collisions(robot: Robot, gm: pin.GeometryModel, q: np.ndarray) -> tuple[float, np.ndarray]:
    """Wall seconds of ``computeCollisions(stop_at_first=True)`` over ``q (N, nq)`` and the (N,) verdicts."""
    model, data, gd = robot.model, robot.model.createData(), pin.GeometryData(gm)
    hit = np.zeros(len(q), dtype=bool)
    t = time.perf_counter()
    for k, qk in enumerate(q):
        hit[k] = pin.computeCollisions(model, data, gm, gd, qk, True)
    return time.perf_counter() - t, hit
