"""coal on a robot's original collision geometry, through Pinocchio: the oracle ``validate`` trusts.

A link may carry several collision geometries, so every active *link* pair becomes the
geometry pairs between its links' geometries, added to a copy of the robot's
``GeometryModel``. A link pair collides if any of its geometry pairs does; its distance is the
smallest of its geometry pairs' distances.

Three queries, each a loop over configurations calling Pinocchio's C++ loop over the pairs:

- :meth:`MeshOracle.collisions` — ``pin.computeCollisions`` on the meshes (about 1 ms per Talos
  configuration for its 887 pairs);
- :meth:`MeshOracle.hull_distances` — signed distances (GJK/EPA) between the meshes' convex
  hulls (``coal.Convex.convexHull`` of each mesh's vertices, qhull), a few ms per Talos
  configuration. A hull contains its mesh, so ``hull distance ≤ mesh distance``;
- :meth:`MeshOracle.mesh_distances` — distances between the meshes themselves (0 when they
  intersect, never negative), about 0.2 s per Talos configuration.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import coal
import numpy as np
import pinocchio as pin

from .primitives import coal_convex

if TYPE_CHECKING:
    from .model import Robot

Progress = Callable[[int], None]


def convex_hull(geometry: coal.CollisionGeometry) -> coal.ConvexBase | None:
    """The convex hull (``coal.Convex``, own frame) of a mesh geometry; None for primitives.

    A flat or degenerate mesh that qhull cannot wrap also gives None (the caller keeps the mesh).
    """
    if not isinstance(geometry, coal.BVHModelBase):
        return None
    try:
        return coal_convex(np.asarray(geometry.vertices(), dtype=np.float64))
    except Exception:  # qhull error on a degenerate point set
        return None


def _start_afresh(data: pin.GeometryData) -> pin.GeometryData:
    """``data`` with coal's GJK started afresh on every call of every pair (collision and distance).

    Pinocchio's requests start coal's GJK from the last call's result (enable_cached_gjk_guess), so
    a micrometre contact's verdict, and a distance's last bits, would depend on which configurations
    the same process saw before: a shard run on another worker could differ. coal 3 deprecates that
    flag for gjk_initial_guess (already DefaultGuess here), but only the flag turns the cache off,
    so its DeprecationWarning (one per pair) is silenced here.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for request in [*data.collisionRequests, *data.distanceRequests]:
            request.enable_cached_gjk_guess = False
    return data


def _noop(_: int) -> None:
    return None


class MeshOracle:
    """coal queries on ``robot``'s collision geometry for the link pairs ``pairs``.

    Parameters
    ----------
    robot : the robot whose ``collision_model`` is the reference geometry.
    pairs : P link pairs ``(link_a, link_b)``; each link must have collision geometry.

    Attributes
    ----------
    pairs : list[tuple[str, str]]
    geometry_pairs : (G, 2) int array
        Geometry indices of every geometry pair, grouped by link pair in ``pairs`` order.
    pair_of : (G,) int array
        The link pair each geometry pair belongs to.
    """

    def __init__(self, robot: Robot, pairs: Sequence[tuple[str, str]]) -> None:
        self.robot = robot
        self.pairs = [(str(a), str(b)) for a, b in pairs]
        geometry_pairs: list[tuple[int, int]] = []
        pair_of: list[int] = []
        for k, (a, b) in enumerate(self.pairs):
            for ga in robot.geometry_ids(a):
                for gb in robot.geometry_ids(b):
                    geometry_pairs.append((ga, gb))
                    pair_of.append(k)
        self.geometry_pairs = np.array(geometry_pairs, dtype=np.int64).reshape(-1, 2)
        self.pair_of = np.array(pair_of, dtype=np.int64)
        # Geometry pairs are contiguous per link pair and every link has ≥ 1 geometry: reduceat works.
        self._starts = np.searchsorted(self.pair_of, np.arange(len(self.pairs)))
        self._data = robot.model.createData()
        self._mesh_model = self._with_pairs(robot.collision_model.copy())
        self._mesh_data = pin.GeometryData(self._mesh_model)
        _start_afresh(self._mesh_data)
        self._hull_model: pin.GeometryModel | None = None
        self._hull_data: pin.GeometryData | None = None
        self._hull_data_tight: pin.GeometryData | None = None

    # -- set-up ----------------------------------------------------------------------------------
    def _with_pairs(self, geom_model: pin.GeometryModel) -> pin.GeometryModel:
        geom_model.removeAllCollisionPairs()
        for ga, gb in self.geometry_pairs:
            geom_model.addCollisionPair(pin.CollisionPair(int(ga), int(gb)))
        if len(geom_model.collisionPairs) != len(self.geometry_pairs):  # pragma: no cover - Pinocchio dedups
            raise RuntimeError("Pinocchio merged geometry pairs; the pair bookkeeping would be wrong")
        for k, (ga, gb) in enumerate(self.geometry_pairs):
            cp = geom_model.collisionPairs[k]
            if {cp.first, cp.second} != {int(ga), int(gb)}:  # pragma: no cover
                raise RuntimeError("Pinocchio reordered geometry pairs")
        return geom_model

    def _hulls(self) -> tuple[pin.GeometryModel, pin.GeometryData, pin.GeometryData]:
        if self._hull_model is None:
            hull_model = self.robot.collision_model.copy()
            for obj in hull_model.geometryObjects:
                hull = convex_hull(obj.geometry)
                if hull is not None:
                    obj.geometry = hull
            self._hull_model = self._with_pairs(hull_model)
            # Two GJK settings. coal's default (relative duality gap 1e-6) is robust but overestimates
            # distances by up to ~1e-6 of their value; an absolute gap of 1e-12 m is tight but GJK
            # sometimes fails with it and reports 0 for hulls a metre apart. Both are upper bounds of
            # the true hull distance when they report a separation, so the smaller positive one is kept.
            self._hull_data = _start_afresh(pin.GeometryData(self._hull_model))
            self._hull_data_tight = _start_afresh(pin.GeometryData(self._hull_model))
            for req in self._hull_data_tight.distanceRequests:
                req.gjk_convergence_criterion = coal.GJKConvergenceCriterion.DualityGap
                req.gjk_convergence_criterion_type = coal.GJKConvergenceCriterionType.Absolute
                req.gjk_tolerance = 1e-12
                req.gjk_max_iterations = 1000
        return self._hull_model, self._hull_data, self._hull_data_tight

    # -- queries ---------------------------------------------------------------------------------
    def collisions(self, Q: np.ndarray, progress: Progress = _noop) -> np.ndarray:
        """Whether each link pair's meshes intersect, for configurations ``Q`` (N, nq) -> (N, P) bool."""
        model, data, gm, gd = self.robot.model, self._data, self._mesh_model, self._mesh_data
        out = np.zeros((len(Q), len(self.pairs)), dtype=bool)
        if len(self.pairs) == 0:
            progress(len(Q))
            return out
        for i, q in enumerate(Q):
            if pin.computeCollisions(model, data, gm, gd, q, False):
                hits = np.fromiter((r.isCollision() for r in gd.collisionResults), dtype=bool,
                                   count=len(self.geometry_pairs))
                out[i] = np.logical_or.reduceat(hits, self._starts)
            progress(1)
        return out

    def _raw_distances(self, gm: pin.GeometryModel, gd: pin.GeometryData, q: np.ndarray) -> np.ndarray:
        """(G,) distances of every geometry pair at one configuration."""
        pin.computeDistances(self.robot.model, self._data, gm, gd, q)
        return np.fromiter((r.min_distance for r in gd.distanceResults), dtype=np.float64,
                           count=len(self.geometry_pairs))

    def hull_distances(self, Q: np.ndarray, progress: Progress = _noop) -> np.ndarray:
        """Signed distances between the link pairs' convex hulls, (N, nq) -> (N, P) metres.

        Negative values are penetration depths (coal's EPA). Each hull contains its mesh, so each
        value is at most the mesh distance (up to GJK's tolerance, which only overestimates).
        """
        out = np.empty((len(Q), len(self.pairs)))
        if not len(self.pairs):
            progress(len(Q))
            return out
        gm, gd, gd_tight = self._hulls()
        for i, q in enumerate(Q):
            robust = self._raw_distances(gm, gd, q)
            tight = self._raw_distances(gm, gd_tight, q)
            d = np.where((robust > 0) & (tight > 0), np.minimum(robust, tight), robust)
            out[i] = np.minimum.reduceat(d, self._starts)
            progress(1)
        return out

    def mesh_distances(self, Q: np.ndarray, progress: Progress = _noop) -> np.ndarray:
        """Distances between the link pairs' meshes (0 when they intersect), (N, nq) -> (N, P) metres."""
        out = np.empty((len(Q), len(self.pairs)))
        for i, q in enumerate(Q):
            if len(self.pairs):
                d = self._raw_distances(self._mesh_model, self._mesh_data, q)
                out[i] = np.minimum.reduceat(d, self._starts)
            progress(1)
        return out


__all__ = ["MeshOracle"]
