"""``ExactTier``: decide flagged link pairs on the real geometry (convex hulls or coal on the meshes).

The shapes of a :class:`elcaps.Checker` contain their links' meshes, so a link pair whose shapes are
apart is apart on the meshes (and on the hulls). Only the pairs the shapes cannot clear — the
*flagged* ones — need the exact geometry; this class answers for those only.

Modes
-----
``"hulls"``
    Each collision geometry object's convex hull (:mod:`elcaps.check.exact.hulls`), posed by the compiled
    batched kinematics and decided by the compiled GJK / EPA of :mod:`elcaps.check.exact.kernels`, in
    parallel over configurations. A link pair collides when any of its geometry pairs' hulls
    intersect; its distance is the smallest signed distance of its geometry pairs (GJK distance, or
    minus EPA's penetration depth).
``"meshes"``
    coal on the robot's own collision geometry through Pinocchio. Collisions: the geometry pairs of
    the flagged link pairs are first tested on their hulls (compiled, as ``"hulls"``; a hull contains
    its mesh, so hulls apart means meshes apart; hulls closer than :data:`MESH_MARGIN` still go to
    coal, whose verdict calls meshes ~1e-6 m apart colliding); per configuration with a hull hit,
    ``pin.updateGeometryPlacements`` once, then ``pin.computeCollision`` for the geometry pairs whose
    hulls intersect only, in Python. Distances: ``pin.computeDistance`` for the geometry pairs of the
    flagged link pairs.
    Verdicts are exactly those of ``pin.computeCollisions`` on the same pairs. For two BVH meshes
    that intersect, coal's ``computeDistance`` reports a distance of 0 (or, rarely, a small
    positive value from a pair of triangles near the contact), never a penetration depth: a
    ``"meshes"`` distance is ≥ 0, and 0 means "touching or intersecting".
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numba
import numpy as np
import pinocchio as pin

from ...errors import InvalidValueError
from ...robot.kinematics import compile_kinematics
from ...robot.model import Robot
from . import kernels as _kernels
from .hulls import Hulls, build_hulls

kernels: Any = _kernels  # numba dispatchers (their typed ``__call__`` does not know the kernels' arity)
MODES = ("hulls", "meshes")
MESH_MARGIN = 1e-5  # m: "meshes" sends a geometry pair to coal when its hulls are closer than this


class ExactTier:
    """Exact answers for flagged link pairs of ``robot``.

    Parameters
    ----------
    robot : Robot
    pairs : P link pairs ``(link_a, link_b)`` (names in ``robot.links``); the columns of every
        ``flagged`` / result array.
    mode : ``"hulls"`` (compiled GJK/EPA on each geometry's convex hull) or ``"meshes"`` (coal on
        the collision meshes through Pinocchio).

    Attributes
    ----------
    pairs : list[(str, str)]
    geometry_pairs : (GP, 2) int64
        Collision-model geometry indices of every geometry pair, grouped by link pair.
    pair_offsets : (P + 1,) int64
        Link pair ``p`` owns ``geometry_pairs[pair_offsets[p]:pair_offsets[p + 1]]``.
    hulls : Hulls | None
        The packed hulls (``"hulls"`` mode).
    """

    def __init__(self, robot: Robot, pairs: Sequence[tuple[str, str]], mode: str = "hulls") -> None:
        if mode not in MODES:
            raise InvalidValueError("exact mode", mode, "one of: " + ", ".join(MODES))
        self.robot = robot
        self.mode = mode
        self.pairs = [(str(a), str(b)) for a, b in pairs]
        geometry_pairs: list[tuple[int, int]] = []
        offsets = [0]
        for a, b in self.pairs:
            ga, gb = robot.geometry_ids(a), robot.geometry_ids(b)  # UnknownLinkError on a bad name
            geometry_pairs.extend((i, j) for i in ga for j in gb)
            offsets.append(len(geometry_pairs))
        self.geometry_pairs = np.array(geometry_pairs, dtype=np.int64).reshape(-1, 2)
        self.pair_offsets = np.array(offsets, dtype=np.int64)
        self.hulls: Hulls | None = None
        self._setup_hulls()  # "meshes" too: the hulls contain the meshes, a filter before coal
        if mode == "meshes":
            self._setup_meshes()

    # -- set-up ----------------------------------------------------------------------------------
    def _setup_hulls(self) -> None:
        robot = self.robot
        hulls = build_hulls(robot)
        self.hulls = hulls
        joints = sorted({int(j) for j in hulls.joint if j > 0})
        kin = compile_kinematics(robot.model, joints or None) if joints else compile_kinematics(robot.model)
        self._kin = kin
        universe = kin.njoints  # the identity row of the kernels' placement buffer
        self._gjoint = np.array([universe if j == 0 else kin.index_of(int(j)) for j in hulls.joint],
                                dtype=np.int64)
        position = {int(g): i for i, g in enumerate(hulls.geometry_ids)}
        self._gpairs = np.array([[position[int(a)], position[int(b)]] for a, b in self.geometry_pairs],
                                dtype=np.int64).reshape(-1, 2)
        # the warm start of the hull tests, per numba thread and geometry pair (kernels.hull_pair_near)
        threads = int(vars(numba.config)["NUMBA_NUM_THREADS"])  # the pool's size: numba.get_thread_id() < it
        gp = len(self._gpairs)
        self._warm = (np.zeros((threads, gp, 3)), np.full((threads, gp, 2), -1, dtype=np.int64))

    def _setup_meshes(self) -> None:
        model = self.robot.collision_model.copy()
        model.removeAllCollisionPairs()
        for a, b in self.geometry_pairs:
            model.addCollisionPair(pin.CollisionPair(int(a), int(b)))
        if len(model.collisionPairs) != len(self.geometry_pairs):  # pragma: no cover - Pinocchio dedups
            raise RuntimeError("Pinocchio merged geometry pairs; the pair bookkeeping would be wrong")
        self._geom_model = model
        self._geometry_owner = np.repeat(np.arange(self.n_pairs), np.diff(self.pair_offsets))  # (GP,) link pair
        self._geom_data = pin.GeometryData(model)
        with warnings.catch_warnings():  # coal 3 deprecates the flag, but only it turns the cache off
            warnings.simplefilter("ignore", DeprecationWarning)
            for request in self._geom_data.collisionRequests:  # the verdict must not depend on call history
                request.enable_cached_gjk_guess = False
        self._data = self.robot.model.createData()

    @property
    def n_pairs(self) -> int:
        return len(self.pairs)

    def __repr__(self) -> str:
        return f"ExactTier({self.robot.name!r}, {self.n_pairs} pairs, mode={self.mode!r})"

    # -- input checks ----------------------------------------------------------------------------
    def _check(self, Q: np.ndarray, flagged: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q, _ = self.robot.check_configurations(Q)
        f = np.asarray(flagged)
        if f.dtype != np.bool_:
            raise InvalidValueError("flagged dtype", str(f.dtype), "bool")
        if f.shape != (len(q), self.n_pairs):
            raise InvalidValueError("flagged shape", tuple(f.shape), f"({len(q)}, {self.n_pairs}) (N, P)")
        return np.ascontiguousarray(q), np.ascontiguousarray(f)

    def _kernel_args(self) -> tuple:
        k, h = self._kin, self.hulls
        assert h is not None
        return (k.parent, k.code, k.idx_q, k.placement, k.axis, self._gjoint,
                h.vertices, h.neighbors, h.neighbor_offsets, h.offsets, h.center, h.radius,
                self._gpairs, self.pair_offsets)

    def _warm_args(self) -> tuple[np.ndarray, np.ndarray]:
        """The hull tests' warm start (:func:`kernels.hull_pair_near`): ``cdir`` (T, GP, 3), ``chint``
        (T, GP, 2), one row per numba thread. It changes where the searches start, never an answer."""
        return self._warm

    # -- queries ---------------------------------------------------------------------------------
    def collide(self, Q: np.ndarray, flagged: np.ndarray, stop_at_first: bool = False) -> np.ndarray:
        """Whether each flagged link pair collides.

        Parameters
        ----------
        Q : (N, nq) configurations.
        flagged : (N, P) bool: the entries to decide (the others are answered False).
        stop_at_first : stop each configuration at its first colliding flagged pair (the later
            flagged pairs of that configuration are then answered False).

        Returns
        -------
        (N, P) bool.
        """
        q, f = self._check(Q, flagged)
        out = np.zeros(f.shape, dtype=bool)
        if self.mode == "hulls":
            if f.any():
                kernels.collide_batch(q, *self._kernel_args(), *self._warm_args(), f, bool(stop_at_first), out)
            return out
        # coal only on the geometry pairs whose hulls intersect (hulls apart => meshes apart)
        hull_hit = np.zeros((len(q), len(self.geometry_pairs)), dtype=bool)
        if f.any():
            kernels.geometry_hits_batch(q, *self._kernel_args(), *self._warm_args(), f, MESH_MARGIN, hull_hit)
        model, data, gm, gd = self.robot.model, self._data, self._geom_model, self._geom_data
        owner = self._geometry_owner
        for i in np.flatnonzero(hull_hit.any(axis=1)):
            pin.updateGeometryPlacements(model, data, gm, gd, q[i])
            for k in np.flatnonzero(hull_hit[i]):
                p = owner[k]
                if not out[i, p] and pin.computeCollision(gm, gd, int(k)):
                    out[i, p] = True
                    if stop_at_first:
                        break
        return out

    def in_collision(self, Q: np.ndarray, flagged: np.ndarray) -> np.ndarray:
        """(N,) bool: whether any flagged pair collides (each configuration stops at its first)."""
        return np.asarray(self.collide(Q, flagged, stop_at_first=True).any(axis=1))

    def distances(self, Q: np.ndarray, flagged: np.ndarray) -> np.ndarray:
        """(N, P) signed distances (metres) of the flagged pairs, NaN elsewhere.

        ``"hulls"``: the hulls' signed distance (GJK; minus EPA's depth when they overlap).
        ``"meshes"``: coal's ``computeDistance`` on the meshes, the smallest over the geometry pairs
        (0 for intersecting meshes: coal gives no penetration depth between BVH meshes; between URDF
        primitives, e.g. z1's cylinders, coal's signed value, negative when they overlap).
        """
        q, f = self._check(Q, flagged)
        out = np.full(f.shape, np.nan)
        if self.mode == "hulls":
            if f.any():
                kernels.distance_batch(q, *self._kernel_args(), f, out)
            return out
        model, data, gm, gd = self.robot.model, self._data, self._geom_model, self._geom_data
        off = self.pair_offsets
        for i in np.flatnonzero(f.any(axis=1)):
            pin.updateGeometryPlacements(model, data, gm, gd, q[i])
            for p in np.flatnonzero(f[i]):
                out[i, p] = min(pin.computeDistance(gm, gd, int(k)).min_distance
                                for k in range(off[p], off[p + 1]))
        return out

    def witnesses(self, q: np.ndarray, flagged_pairs: Sequence[int] | np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Signed distance and closest points (world) of link pairs at one configuration.

        Parameters
        ----------
        q : (nq,) one configuration.
        flagged_pairs : K pair indices (into ``pairs``), or a (P,) bool mask.

        Returns
        -------
        distance (K,), point_a (K, 3) on the first link, point_b (K, 3) on the second, of each pair's
        closest geometry pair. ``"hulls"``: GJK witnesses, or EPA's when the hulls overlap (then
        ``point_b - point_a`` is the smallest translation of B that separates, up to sign).
        ``"meshes"``: coal's nearest points.
        """
        arr = np.asarray(q, dtype=np.float64)
        if arr.ndim != 1:
            raise InvalidValueError("q shape", tuple(arr.shape), f"({self.robot.nq},) (one configuration)")
        qq, _ = self.robot.check_configurations(arr)
        idx = self._pair_indices(flagged_pairs)
        k = len(idx)
        dist, pa, pb = np.empty(k), np.empty((k, 3)), np.empty((k, 3))
        if self.mode == "hulls":
            kernels.witnesses_one(np.ascontiguousarray(qq), 0, *self._kernel_args(), idx, dist, pa, pb)
            return dist, pa, pb
        model, data, gm, gd = self.robot.model, self._data, self._geom_model, self._geom_data
        pin.updateGeometryPlacements(model, data, gm, gd, qq[0])
        off = self.pair_offsets
        for i, p in enumerate(idx):
            best = np.inf
            for g in range(off[p], off[p + 1]):
                res = pin.computeDistance(gm, gd, int(g))
                if res.min_distance < best:
                    best = res.min_distance
                    pa[i] = np.asarray(res.getNearestPoint1())
                    pb[i] = np.asarray(res.getNearestPoint2())
            dist[i] = best
        return dist, pa, pb

    def _pair_indices(self, flagged_pairs: Sequence[int] | np.ndarray) -> np.ndarray:
        arr = np.asarray(flagged_pairs)
        if arr.dtype == np.bool_:
            if arr.shape != (self.n_pairs,):
                raise InvalidValueError("flagged_pairs shape", tuple(arr.shape), f"({self.n_pairs},) bool mask")
            return np.flatnonzero(arr).astype(np.int64)
        arr = arr.reshape(-1)
        if arr.size and (not np.issubdtype(arr.dtype, np.integer) or arr.min() < 0 or arr.max() >= self.n_pairs):
            raise InvalidValueError("flagged_pairs", arr.tolist(), f"pair indices in [0, {self.n_pairs})")
        return arr.astype(np.int64)


__all__ = ["MODES", "ExactTier"]
