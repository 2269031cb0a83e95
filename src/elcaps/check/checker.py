"""``Checker``: batched self-collision distances, collision tests and distance Jacobians."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numba
import numpy as np
import pinocchio as pin

from ..body import BodyModel
from ..errors import InvalidValueError
from ..robot.kinematics import Kinematics
from ..robot.model import Robot
from . import kernels as batch
from . import overlap, packed, reductions, single
from .exact.tier import MODES as EXACT_MODES
from .exact.tier import ExactTier
from .plan import CheckPlan, plan_checker
from .query import Query

SERIAL_MAX = batch.CHUNK  # batches up to this size run on the calling thread
_F64 = np.dtype(np.float64)
_NDARRAY, _EMPTY = np.ndarray, np.empty
_HIT, _BAD = packed.HIT, packed.BAD_SHAPE


class Checker:
    """Self-collision checker of a robot with a fitted body model.

    Parameters
    ----------
    robot : Robot
        The robot (its Pinocchio model gives the kinematics).
    body : BodyModel
        Shapes per link and the active link pairs ``body.pairs``.
    method : "exact" (default) or "paper"
        ``"paper"`` decides :meth:`in_collision` with the paper's critical-point test
        (``paper_collide``) on every shape pair; distances and Jacobians are exact either way.
    exact : None (default), "hulls" or "meshes"
        The exact tier (:class:`elcaps.check.exact.ExactTier`). The shapes contain the links'
        collision geometry, so they are a certified filter: where they are apart the answer is
        final; *flagged* pairs (shapes overlapping, or within a query's cutoff) are decided on the
        convex hull of each collision geometry (``"hulls"``, compiled GJK/EPA) or on the meshes by
        coal (``"meshes"``). Applies to :meth:`in_collision`, :meth:`colliding_pairs`,
        :meth:`distances` (and so :meth:`min_distance`) and :meth:`distance_jacobian`. ``None`` is
        the shapes alone.

    Raises
    ------
    UnknownLinkError
        If the body names a link the robot does not have (or that has no collision geometry).
    InvalidValueError
        For a ``robot`` that is not a Robot, a ``body`` that is not a BodyModel, an unknown
        ``method``, a pair of a link with itself, or a pair whose link carries no shape.
    UnsupportedJointError
        If a joint the shapes depend on has a type the compiled kinematics does not handle.

    Notes
    -----
    A link pair's distance is the minimum over the shape pairs of its two links. Every method
    takes one configuration ``(nq,)`` or a batch ``(N, nq)``; batches run on all cores (numba
    ``prange`` over chunks of configurations) and give exactly the results of single calls.
    Construction is :func:`elcaps.check.plan.plan_checker` (exposed as :attr:`plan`): it computes
    the distances at the neutral configuration and on ``plan.ORDER_SAMPLES`` random ones, and
    :meth:`in_collision` tests the pairs that collide most often first (the result does not depend
    on the order).
    """

    def __init__(self, robot: Robot, body: BodyModel, method: str = "exact", exact: str | None = None) -> None:
        self.plan: CheckPlan = plan_checker(robot, body, method)
        """The compiled plan (:class:`elcaps.check.plan.CheckPlan`, read-only): shapes, shape pairs, rows."""
        if exact is not None and (not isinstance(exact, str) or exact not in EXACT_MODES):
            raise InvalidValueError("exact", exact, "None or one of " + ", ".join(EXACT_MODES))
        if exact == "hulls" and body.cover != "hull":  # the hull filter needs shapes that contain the hulls
            raise InvalidValueError("exact", exact, f"'meshes' or None for a model fitted with cover={body.cover!r} "
                                    "(its shapes need not contain the convex hulls)")
        self.robot = robot
        self.body = body
        self.method = method
        self.exact = exact
        self.pairs: list[tuple[str, str]] = list(self.plan.pairs)
        self.kinematics: Kinematics = self.plan.kinematics
        self._data = robot.model.createData()
        self._own_query: Query | None = None
        self._packed_blob: np.ndarray | None = None
        # the single-call hot path: the Query's compiled kernels and blob, bound on first use
        self._collide: Callable[..., int] = self._bind_single
        self._distances_into: Callable[..., int] = self._bind_single
        self._blob = _EMPTY(0)
        self._n_pairs = len(self.pairs)
        self._many = packed.packed_in_collision_paper if method == "paper" else packed.packed_in_collision
        self.exact_tier: ExactTier | None = ExactTier(robot, self.pairs, mode=exact) if exact else None
        if self.exact_tier is not None:  # single calls take the general path, without raising on the way
            self._collide = self._distances_into = single.general_path
            if exact == "hulls":  # except in_collision(q) on the hulls: the fused pass on this thread
                self._collide = partial(single.hulls_collide, self)

    # -- properties ------------------------------------------------------------------------------
    @property
    def n_pairs(self) -> int:
        """Number of active link pairs P."""
        return len(self.pairs)

    @property
    def n_shape_pairs(self) -> int:
        """Number of shape pairs tested (≥ P when links carry several shapes)."""
        return self.plan.n_shape_pairs

    def __repr__(self) -> str:
        return (f"Checker({self.robot.name!r}, {len(self.body.shapes)} shapes, {self.n_pairs} pairs, "
                f"method={self.method!r}" + (f", exact={self.exact!r})" if self.exact else ")"))

    # -- queries ---------------------------------------------------------------------------------
    def distances(self, q: np.ndarray, cutoff: float | None = None) -> np.ndarray:
        """Signed distance of every active link pair.

        Parameters
        ----------
        q : (nq,) or (N, nq) configurations.
        cutoff : optional, a non-negative number of metres. If given, the result is exactly
            ``min(distance, cutoff)``: pairs farther apart than ``cutoff`` return ``cutoff``, and
            pairs whose bounding (outer) capsules are farther apart than it are not computed.
            ``cutoff=0`` keeps only the penetrations: every separated (or touching) pair returns 0,
            an overlapping one its negative depth, so ``(d < 0)`` is still the collision test.
            A negative cutoff is rejected (it would turn every pair into a false overlap).

        Returns
        -------
        (P,) or (N, P) float64, in the order of :attr:`pairs`; positive = separation, negative =
        penetration depth, in metres.

        With the exact tier (``exact=``), the pairs whose shapes are closer than the cutoff (without
        a cutoff: that overlap) get the exact geometry's distance (``"hulls"``: signed, EPA depth
        when the hulls overlap; ``"meshes"``: coal's, ≥ 0 between meshes, where 0 means touching or
        intersecting, signed between URDF primitives); the others keep the shapes' value, a lower bound.
        """
        if cutoff is None and type(q) is _NDARRAY and q.ndim == 1:  # one configuration: the hot path
            out = _EMPTY(self._n_pairs)
            try:  # (the kernel takes float64 C-contiguous arrays only and validates q itself)
                if not self._distances_into(q, self._blob, out):
                    return out
            except TypeError:
                pass
        return self._distances(q, cutoff)

    def _distances(self, q: np.ndarray, cutoff: float | None) -> np.ndarray:
        use_cutoff = cutoff is not None
        c = _check_cutoff(cutoff) if use_cutoff else 0.0
        if self.exact_tier is None and type(q) is np.ndarray and q.dtype is _F64 and q.flags.carray:
            # one configuration or a small batch, validated in the packed kernel; carray: C, aligned, writable
            Q1 = q.reshape(1, -1) if q.ndim == 1 else q
            if Q1.ndim == 2 and Q1.shape[0] <= SERIAL_MAX:
                fast = np.empty((Q1.shape[0], self._n_pairs))
                if not packed.packed_distances(Q1, self._packed(), c, use_cutoff, True, fast):
                    return fast[0] if q.ndim == 1 else fast
        Q, single = self.robot.check_configurations(q)
        Q = np.ascontiguousarray(Q)
        out = np.empty((Q.shape[0], self.n_pairs))
        plan = self.plan
        args = (Q, plan.kin, plan.shapes, plan.shape_pairs, plan.rows, plan.direct, c, use_cutoff, out)
        if Q.shape[0] <= SERIAL_MAX:
            batch.distances_serial(*args)
        else:
            with numba.parallel_chunksize(1):  # chunks of configurations handed out one at a time
                batch.distances_batch(*args, batch.chunk_size(Q.shape[0], numba.get_num_threads()))
        if self.exact_tier is not None:  # flagged pairs: the exact geometry's distance
            flagged = out < (c if use_cutoff else 0.0)
            if flagged.any():
                exact = self.exact_tier.distances(Q, flagged)[flagged]
                out[flagged] = np.minimum(exact, c) if use_cutoff else exact
        return out[0] if single else out

    def in_collision(self, q: np.ndarray) -> bool | np.ndarray:
        """Whether some active pair overlaps (distance < 0), stopping at the first overlap found.

        Parameters
        ----------
        q : (nq,) or (N, nq) configurations.

        Returns
        -------
        bool, or (N,) bool array.

        With the exact tier (``exact=``), a configuration the shapes call free is free; the others
        are decided on the exact geometry for their overlapping pairs only (stopping at the first).
        """
        if type(q) is _NDARRAY and q.ndim == 1:  # one configuration: the hot path
            try:  # (the kernel takes float64 C-contiguous arrays only and validates q itself)
                code = self._collide(q, self._blob)
            except TypeError:
                code = _BAD
            if code <= _HIT:
                return code == _HIT
        return self._in_collision(q)

    def _in_collision(self, q: np.ndarray) -> bool | np.ndarray:
        if self.exact_tier is None and type(q) is np.ndarray and q.dtype is _F64 and q.flags.carray:
            Q1 = q.reshape(1, -1) if q.ndim == 1 else q
            if Q1.ndim == 2 and Q1.shape[0] <= SERIAL_MAX:
                hit = np.empty(Q1.shape[0], dtype=np.bool_)
                if not self._many(Q1, self._packed(), True, hit):  # validated inside the packed kernel
                    return bool(hit[0]) if q.ndim == 1 else hit
        Q, single = self.robot.check_configurations(q)
        Q = np.ascontiguousarray(Q)
        if self.exact_tier is None:
            out = self._shapes_in_collision(Q)
        elif self.exact_tier.mode == "hulls":  # the shapes' filter and the hulls in one compiled pass
            out = overlap.in_collision_hulls(self, Q)
        else:  # one compiled pass picks the geometry pairs coal must decide
            out = overlap.in_collision_meshes(self, Q)
        return bool(out[0]) if single else out

    def colliding_pairs(self, q: np.ndarray) -> np.ndarray:
        """Which active link pairs collide: ``(P,)`` or ``(N, P)`` bool, in the order of :attr:`pairs`.

        Shapes alone: the pairs whose shapes overlap (``distances(q) < 0``). With the exact tier,
        those pairs decided on the exact geometry (``"meshes"``: exactly coal's
        ``computeCollisions`` verdict per pair).
        """
        Q, single = self.robot.check_configurations(q)
        Q = np.ascontiguousarray(Q)
        out = self._flags(Q, 0.0)
        if self.exact_tier is not None and out.any():
            out = self.exact_tier.collide(Q, out)
        return out[0] if single else out

    def overlapping_pairs(self, q: np.ndarray, cutoff: float = 0.0) -> np.ndarray:
        """The shapes' filter: ``(P,)`` or ``(N, P)`` bool, True where some shape pair of the link
        pair is closer than ``cutoff`` metres (0: overlaps). Never False where the exact geometry
        collides (the shapes contain it). No distances are computed (:mod:`elcaps.check.overlap`)."""
        Q, single = self.robot.check_configurations(q)
        out = self._flags(np.ascontiguousarray(Q), _check_cutoff(cutoff))
        return out[0] if single else out

    def motion_free(self, q0: np.ndarray, q1: np.ndarray, resolution: float | None = None,
                    max_step: float | None = None, earliest: bool = False):
        """:func:`elcaps.check.motion.motion_free` with this checker (and its exact tier, if any)."""
        from . import motion
        return motion.motion_free(self, q0, q1, motion.DEFAULT_RESOLUTION if resolution is None else resolution,
                                  max_step, self.exact_tier, earliest)

    def path_free(self, path: np.ndarray, resolution: float | None = None, max_step: float | None = None) -> bool:
        """:func:`elcaps.check.motion.path_free` with this checker (and its exact tier, if any)."""
        from . import motion
        return motion.path_free(self, path, motion.DEFAULT_RESOLUTION if resolution is None else resolution,
                                max_step, self.exact_tier)

    def _flags(self, Q: np.ndarray, cutoff: float) -> np.ndarray:
        out = np.empty((Q.shape[0], self.n_pairs), dtype=np.bool_)
        plan = self.plan
        args = (Q, plan.kin, plan.shapes, plan.shape_pairs, plan.n_round, cutoff, out)
        if Q.shape[0] <= SERIAL_MAX:
            overlap.flags_serial(*args)
        else:
            with numba.parallel_chunksize(1):
                overlap.flags_batch(*args, batch.chunk_size(Q.shape[0], numba.get_num_threads()))
        return out

    def _shapes_in_collision(self, Q: np.ndarray) -> np.ndarray:
        """``(N,)`` bools of the shapes for validated ``Q (N, nq)``: small batches through the packed kernel."""
        out, plan, paper = np.empty(Q.shape[0], dtype=np.bool_), self.plan, self.method == "paper"
        if Q.shape[0] <= SERIAL_MAX:
            self._many(Q, self._packed(), False, out)
        else:
            args = (Q, plan.kin, plan.shapes, plan.collision_pairs, plan.n_round, paper, plan.first, out)
            with numba.parallel_chunksize(1):
                batch.in_collision_batch(*args, batch.chunk_size(Q.shape[0], numba.get_num_threads(), batch.IC_CHUNK))
        return out

    def query(self) -> Query:
        """A bound :class:`~elcaps.check.query.Query` for one configuration at a time at low overhead
        (preallocated buffers; ``q`` validated inside the kernel). Results equal this checker's."""
        return Query(self)

    def _query(self) -> Query:
        """The checker's own Query (single calls; it shares :meth:`_packed`), built on first use."""
        found = self._own_query
        if found is None:
            found = self._own_query = Query(self, self._packed())
        return found

    def _packed(self) -> np.ndarray:
        """The checker's packed plan and scratch (:func:`elcaps.check.packed.pack`), built on first use:
        small batches and the streamed reductions run on it, on the calling thread."""
        found = self._packed_blob
        if found is None:
            found = self._packed_blob = packed.pack(self)
        return found

    def _bind_single(self, q: np.ndarray, blob: np.ndarray, out: np.ndarray | None = None) -> int:
        """A single-call kernel before its first use: binds the checker's own Query's kernel for this
        call (``_collide`` or ``_distances_into``) and its blob (``_blob``), then runs the call. With an exact
        tier they are :func:`elcaps.check.single.general_path` instead."""
        query = self._query()
        self._blob = query.blob
        if out is None:  # bind only the kernel asked for: the other one compiles on its own first use
            self._collide = single.single_kernel(self.method == "paper", "in_collision", single.is_large(self._blob))
            return self._collide(q, self._blob)
        self._distances_into = single.single_kernel(self.method == "paper", "distances", single.is_large(self._blob))
        return self._distances_into(q, self._blob, out)

    def min_distance(self, q: np.ndarray) -> float | np.ndarray:
        """Smallest signed distance over the active pairs: float, or (N,) for q (N, nq).

        ``inf`` when there are no pairs. Batches stream in chunks (:mod:`elcaps.check.reductions`):
        memory beyond ``q`` is 20 bytes per configuration, not the ``(N, P)`` distance matrix; the
        values are those of ``distances(q).min(axis=-1)``, bit for bit.
        """
        if self.exact_tier is not None or np.ndim(q) == 1:
            d = self.distances(q)
            m = d.min(axis=-1, initial=np.inf)
            return float(m) if np.ndim(m) == 0 else m
        Q, _ = self.robot.check_configurations(q)
        return reductions.reduce(self, np.ascontiguousarray(Q))[0]

    def witnesses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """For one configuration ``q (nq,)``: distances (P,), witness points on A and on B (P, 3)
        and the unit normal from A to B (P, 3), all in the world frame, per link pair (from its
        closest shape pair)."""
        q = self._single(q)
        return self._witnesses(q)[:4]

    def _witnesses(self, q):
        n = self.n_pairs
        dist = np.empty(n)
        best_a = np.zeros(n, dtype=np.int64)
        best_b = np.zeros(n, dtype=np.int64)
        wa, wb, normal = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
        plan = self.plan
        batch.witnesses(q, plan.kin, plan.shapes, plan.shape_pairs, n, dist, best_a, best_b, wa, wb, normal)
        return dist, wa, wb, normal, best_a, best_b

    def distance_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Derivative of every pair's distance with respect to the configuration, ``(P, nv)``.

        ``d(distance)/dq = n · (J_b(w_b) − J_a(w_a))`` with ``w_a, w_b`` the witness points,
        ``n`` the unit normal from A to B and ``J(w)`` the world-frame Jacobian of the point ``w``
        attached to its link (Pinocchio's LOCAL_WORLD_ALIGNED joint Jacobian moved to ``w``). Columns
        are tangent (velocity) coordinates: ``nv`` of them, which differs from ``nq`` with a
        free-flyer; a finite step is ``pin.integrate(model, q, eps * e_i)``.

        Parameters
        ----------
        q : (nq,) one configuration.
        """
        q = self._single(q)
        model, data = self.robot.model, self._data
        dist, wa, wb, normal, best_a, best_b = self._witnesses(q)
        pin.computeJointJacobians(model, data, q)
        kin = self.kinematics
        jac = np.zeros((kin.njoints + 1, 6, model.nv))  # row 0: the universe
        origin = np.zeros((kin.njoints + 1, 3))
        for i, jid in enumerate(kin.joint_ids):
            jac[i + 1] = pin.getJointJacobian(model, data, int(jid), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            origin[i + 1] = data.oMi[int(jid)].translation
        shape_joint = self.plan.shapes.joint
        ja, jb = shape_joint[best_a] + 1, shape_joint[best_b] + 1

        def side(j, w):
            r = w - origin[j]
            return (np.einsum("pi,pij->pj", normal, jac[j, :3])
                    + np.einsum("pi,pij->pj", np.cross(r, normal), jac[j, 3:]))

        out = side(jb, wb) - side(ja, wa)
        if self.exact_tier is not None:  # the exact pairs: from their witness points
            flagged = np.flatnonzero(dist < 0.0)
            if len(flagged):
                d, pa, pb = self.exact_tier.witnesses(q, flagged)
                gap = pb - pa
                size = np.linalg.norm(gap, axis=1)
                ok = size > 0.0  # (coincident witnesses: no direction, the shapes' row is kept)
                normal = np.where(d[:, None] < 0.0, -gap, gap)[ok] / size[ok, None]  # (read by side())
                rows = flagged[ok]
                link_joint = [[kin.index_of(int(model.frames[self.robot.frame_ids[link]].parentJoint)) + 1
                               for link in self.pairs[p]] for p in rows]
                ja, jb = (np.array([j[k] for j in link_joint], dtype=np.int64) for k in (0, 1))
                out[rows] = side(jb, pb[ok]) - side(ja, pa[ok])
        return out

    def _single(self, q: np.ndarray) -> np.ndarray:
        Q, single = self.robot.check_configurations(q)
        if not single:
            raise InvalidValueError("q shape", tuple(np.shape(q)), f"one configuration ({self.robot.nq},)")
        return np.ascontiguousarray(Q[0])


def _check_cutoff(cutoff: object) -> float:
    """The cutoff as a float: a non-negative number of metres (``inf`` allowed: no cutoff)."""
    expected = "a non-negative number of metres (or None)"
    if isinstance(cutoff, bool):
        raise InvalidValueError("cutoff", cutoff, expected)
    try:
        c = float(cutoff)  # type: ignore[arg-type]  # (any object: a TypeError is caught)
    except (TypeError, ValueError):
        raise InvalidValueError("cutoff", cutoff, expected) from None
    if not c >= 0.0:  # negative or NaN
        raise InvalidValueError("cutoff", cutoff, expected)
    return c
