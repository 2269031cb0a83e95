"""``Checker``: batched self-collision distances, collision tests and distance Jacobians."""

from __future__ import annotations

import numba
import numpy as np
import pinocchio as pin

from ..body import BodyModel
from ..errors import InvalidValueError
from ..geometry.narrowphase.segment import inverse_len2
from ..geometry.shapes import CAPSULE
from ..robot.kinematics import Kinematics, compile_kinematics
from ..robot.model import Robot
from . import kernels as batch
from . import overlap, reductions
from .exact.tier import MODES as EXACT_MODES
from .exact.tier import ExactTier
from .query import Query

METHODS = ("exact", "paper")
SERIAL_MAX = batch.CHUNK  # batches up to this size run on the calling thread
_F64 = np.dtype(np.float64)
ORDER_SAMPLES = 64  # random configurations that order the pairs of in_collision (most colliding first)
ORDER_SEED = 20261212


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
    Construction computes the distances at the neutral configuration and on
    :data:`ORDER_SAMPLES` random ones (seed :data:`ORDER_SEED`): :meth:`in_collision` tests the
    pairs that collide most often first (the result does not depend on the order).
    """

    def __init__(self, robot: Robot, body: BodyModel, method: str = "exact", exact: str | None = None) -> None:
        if not isinstance(robot, Robot):
            raise InvalidValueError("robot", robot, "an elcaps Robot (elcaps.load_robot)",
                                    shown=type(robot).__name__)
        if not isinstance(body, BodyModel):
            raise InvalidValueError("body", body, "a BodyModel (elcaps.fit or BodyModel.load)",
                                    shown=type(body).__name__)
        if not isinstance(method, str) or method not in METHODS:
            raise InvalidValueError("method", method, "one of " + ", ".join(METHODS))
        if exact is not None and (not isinstance(exact, str) or exact not in EXACT_MODES):
            raise InvalidValueError("exact", exact, "None or one of " + ", ".join(EXACT_MODES))
        if exact == "hulls" and body.cover != "hull":  # the hull filter needs shapes that contain the hulls
            raise InvalidValueError("exact", exact, f"'meshes' or None for a model fitted with cover={body.cover!r} "
                                    "(its shapes need not contain the convex hulls)")
        body.check_links(robot.links)
        self.robot = robot
        self.body = body
        self.method = method
        self.exact = exact
        self.exact_tier: ExactTier | None = None  # built last (construction orders pairs by distances)
        self.pairs: list[tuple[str, str]] = [(a, b) for a, b in body.pairs]
        model = robot.model

        links = body.links
        for pair in self.pairs:
            if pair[0] == pair[1]:
                raise InvalidValueError("pair", list(pair), "two different links")
            for link in pair:
                if link not in links:
                    raise InvalidValueError("pair", list(pair), f"links that carry shapes ({link!r} has none)")

        # Shapes in their parent joint's frame.
        kinds, local, joints, shape_links = [], [], [], []
        for ls in body.shapes:
            frame = model.frames[robot.frame_ids[ls.link]]
            m = frame.placement
            code, params = ls.shape.transformed(m.rotation, m.translation).packed()
            kinds.append(code)
            local.append(params)
            joints.append(int(frame.parentJoint))
            shape_links.append(ls.link)
        self.kinematics: Kinematics = compile_kinematics(model, [j for j in joints if j > 0])
        kin = self.kinematics
        shape_joint = np.array([kin.index_of(j) for j in joints], dtype=np.int64)
        shape_kind = np.array(kinds, dtype=np.int64)
        shape_local = np.array(local, dtype=np.float64).reshape(-1, 16)
        seg_local = np.zeros((len(kinds), 10))  # see elcaps.check.kernels
        for s, p in enumerate(shape_local):
            z = p[[5, 8, 11]]
            seg_local[s, 0:3] = p[0:3] - p[15] * z
            seg_local[s, 3:6] = 2 * p[15] * z
            seg_local[s, 6] = p[12:15].max()
            seg_local[s, 7] = p[12:15].min()
        # what does not move: squared segment lengths and their inverses (0: a point)
        len2 = (seg_local[:, 3:6] ** 2).sum(axis=1)
        seg_local[:, 8] = len2
        seg_local[:, 9] = [inverse_len2(x) for x in len2]  # the narrow phase's rule (0: a point)

        # Shape pairs: round (sphere/capsule x sphere/capsule) first, then general.
        by_link: dict[str, list[int]] = {}
        for s, link in enumerate(shape_links):
            by_link.setdefault(link, []).append(s)
        round_pairs: list[tuple[int, int, int]] = []
        general_pairs: list[tuple[int, int, int]] = []
        for k, (la, lb) in enumerate(self.pairs):
            for ia in by_link[la]:
                for ib in by_link[lb]:
                    is_round = shape_kind[ia] <= CAPSULE and shape_kind[ib] <= CAPSULE
                    (round_pairs if is_round else general_pairs).append((ia, ib, k))
        sp = np.array(round_pairs + general_pairs, dtype=np.int64).reshape(-1, 3)
        need_world = np.zeros(len(kinds), dtype=np.bool_)
        if method == "paper":
            need_world[:] = True
        for ia, ib, _ in general_pairs:
            need_world[ia] = need_world[ib] = True

        self._n_round = len(round_pairs)
        # one round shape pair per link pair, in order: distances go straight to the output
        self._direct = len(general_pairs) == 0 and [p for _, _, p in round_pairs] == list(range(len(self.pairs)))
        self._kin = (kin.parent, kin.code, kin.idx_q, kin.placement, kin.axis)
        self._shapes = (shape_joint, shape_kind, shape_local, seg_local, need_world)
        sa, sb = sp[:, 0], sp[:, 1]
        static = np.ascontiguousarray(np.array([seg_local[sa, 6] + seg_local[sb, 6], seg_local[sa, 8],
                                                seg_local[sb, 8], seg_local[sa, 9], seg_local[sb, 9]]).reshape(5, -1))
        self._sp = (np.ascontiguousarray(sa), np.ascontiguousarray(sb), np.ascontiguousarray(sp[:, 2]), static)
        self._rows = batch.plan_rows(sa, sb, self._n_round)
        self._data = model.createData()
        # in_collision tests first the pairs that collide most often on random configurations, then
        # those closest at the neutral configuration (early stop; and only the first pairs' poses
        # are computed before the first tests)
        self._sp_collision = self._sp
        if self.n_pairs:
            near = self.distances(np.clip(robot.neutral(), robot.lower, robot.upper))[sp[:, 2]]
            sample = robot.random_configurations(ORDER_SAMPLES, seed=ORDER_SEED)
            often = (self.distances(sample) < 0).mean(axis=0)[sp[:, 2]]
            nr = self._n_round
            order = np.concatenate([np.lexsort((near[:nr], -often[:nr])),
                                    nr + np.lexsort((near[nr:], -often[nr:]))])
            sa, sb, spp, static = self._sp
            self._sp_collision = (sa[order], sb[order], spp[order], np.ascontiguousarray(static[:, order]))
        self._first = batch.first_poses(kin.parent, shape_joint, self._sp_collision[0], self._sp_collision[1],
                                        self._n_round)
        if exact:
            self.exact_tier = ExactTier(robot, self.pairs, mode=exact)

    # -- properties ------------------------------------------------------------------------------
    @property
    def n_pairs(self) -> int:
        """Number of active link pairs P."""
        return len(self.pairs)

    @property
    def n_shape_pairs(self) -> int:
        """Number of shape pairs tested (≥ P when links carry several shapes)."""
        return len(self._sp[0])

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
        when the hulls overlap; ``"meshes"``: coal's, ≥ 0, where 0 means touching or intersecting);
        the others keep the shapes' value, a lower bound of the exact one.
        """
        if self.exact_tier is None and type(q) is np.ndarray and q.dtype is _F64 and q.flags.c_contiguous:
            # one configuration or a small batch: validated inside the packed kernel (check/query.py)
            fast_query = self._query()
            if fast_query is not None:
                fast = fast_query.checker_distances(q, *((0.0, False) if cutoff is None
                                                         else (_check_cutoff(cutoff), True)))
                if fast is not None:
                    return fast
        Q, single = self.robot.check_configurations(q)
        use_cutoff = cutoff is not None
        c = _check_cutoff(cutoff) if use_cutoff else 0.0
        Q = np.ascontiguousarray(Q)
        out = np.empty((Q.shape[0], self.n_pairs))
        args = (Q, self._kin, self._shapes, self._sp, self._rows, self._direct, c, use_cutoff, out)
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
        if self.exact_tier is None and type(q) is np.ndarray and q.dtype is _F64 and q.flags.c_contiguous:
            fast_query = self._query()
            if fast_query is not None:
                hit = fast_query.checker_in_collision(q)  # validated inside the packed kernel
                if hit is not None:
                    return hit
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
        args = (Q, self._kin, self._shapes, self._sp, self._n_round, cutoff, out)
        if Q.shape[0] <= SERIAL_MAX:
            overlap.flags_serial(*args)
        else:
            with numba.parallel_chunksize(1):
                overlap.flags_batch(*args, batch.chunk_size(Q.shape[0], numba.get_num_threads()))
        return out

    def _shapes_in_collision(self, Q: np.ndarray) -> np.ndarray:
        out = np.empty(Q.shape[0], dtype=np.bool_)
        args = (Q, self._kin, self._shapes, self._sp_collision, self._n_round, self.method == "paper", self._first,
                out)
        if Q.shape[0] <= SERIAL_MAX:
            batch.in_collision_serial(*args)
        else:
            with numba.parallel_chunksize(1):
                batch.in_collision_batch(*args, batch.chunk_size(Q.shape[0], numba.get_num_threads()))
        return out

    def query(self) -> Query:
        """A bound :class:`~elcaps.check.query.Query` for one configuration at a time at low overhead
        (preallocated buffers; ``q`` validated inside the kernel). Results equal this checker's."""
        return Query(self)

    def _query(self) -> Query | None:
        """The checker's own Query (packed data and scratch), built on first use; None while
        ``__init__`` has not finished (its own calls take the general path)."""
        found = self.__dict__.get("_own_query")
        if found is None:
            if "_first" not in self.__dict__:
                return None
            found = self.__dict__["_own_query"] = Query(self)
        return found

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
        batch.witnesses(q, self._kin, self._shapes, self._sp, n, dist, best_a, best_b, wa, wb, normal)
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
        shape_joint = self._shapes[0]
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
