"""``Query``: one configuration at a time at low overhead (planners, control loops).

A :class:`Query` is bound to one :class:`~elcaps.check.checker.Checker`. It packs the checker's
compiled data once into three flat arrays (:mod:`elcaps.check.kernels`, "packed form") and
preallocates the scratch arrays and the output, so that a call costs numba's dispatch on a few
flat arrays plus the per-configuration kernel. ``q`` is validated inside the kernel (nq values,
finite, unit-norm groups of norm 1 within 2e-12); anything else (lists, other dtypes, values that
need normalising, bad input) goes through the checker's full validation, which normalises or raises
the usual :class:`~elcaps.errors.InvalidValueError`. Results are bit-identical to the checker's
batched calls (the same per-configuration kernel on the same inputs).

Usage::

    query = checker.query()
    for q in candidates:            # each (nq,) float64
        if not query.in_collision(q):
            ...

:meth:`Query.distances` returns the query's own output buffer ``(P,)``, overwritten by the next
call (copy it to keep it). A Query is not for concurrent use from several threads (numba holds
the GIL during the call, so concurrent calls are serialised, not corrupted).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InvalidValueError
from . import kernels as K

if TYPE_CHECKING:
    from .checker import Checker

_F64 = np.dtype(np.float64)


def pack(checker: Checker) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The checker's compiled data as ``(fdata float64, idata int64, bdata uint8, work_length)``
    (the layout of :mod:`elcaps.check.kernels`' packed form)."""
    plan = checker.plan
    parent, code, idx_q, placement, axis = plan.kin
    sp, csp, rows, first = plan.shape_pairs, plan.collision_pairs, plan.rows, plan.first
    robot = checker.robot
    unit = [x for sl in robot._unit_slices for x in (sl.start, sl.stop - sl.start)]
    n_round = plan.n_round
    n_rows = int(rows.offset[-1] + rows.length[-1]) if len(rows.length) else 0
    n_buffer = max(n_rows, len(sp.a), n_round)
    meta = [0] * 7
    meta[K.META_NQ] = robot.nq
    meta[K.META_N_ROUND] = n_round
    meta[K.META_DIRECT] = int(plan.direct)
    meta[K.META_PAPER] = int(checker.method == "paper")
    meta[K.META_N_PAIRS] = checker.n_pairs
    meta[K.META_N_BUFFER] = n_buffer
    meta[K.META_N_GATHER] = n_round
    shapes = plan.shapes
    ints = {K.I_PARENT: parent, K.I_CODE: code, K.I_IDX_Q: idx_q, K.I_SHAPE_JOINT: shapes.joint,
            K.I_SHAPE_KIND: shapes.kind, K.I_SP_A: sp.a, K.I_SP_B: sp.b, K.I_SP_PAIR: sp.pair,
            K.I_CSP_A: csp.a, K.I_CSP_B: csp.b, K.I_CSP_PAIR: csp.pair, K.I_ROW_A: rows.a, K.I_ROW_B0: rows.b0,
            K.I_ROW_LEN: rows.length, K.I_ROW_OFF: rows.offset, K.I_ROW_INDEX: rows.pair_slot, K.I_UNIT: unit,
            K.I_META: meta}
    floats = {K.F_PLACEMENT: placement, K.F_AXIS: axis, K.F_SHAPE_LOCAL: shapes.local,
              K.F_SEG_LOCAL: shapes.segment, K.F_STATIC: sp.static, K.F_CSTATIC: csp.static}
    bools = {K.B_NEED_WORLD: shapes.need_world, K.B_FIRST_JOINT: first.joint, K.B_FIRST_SHAPE: first.shape}
    header = np.zeros(2 * K.N_SEGMENTS, dtype=np.int64)
    parts: dict[str, list[np.ndarray]] = {"i": [header], "f": [], "b": []}
    sizes = {"i": len(header), "f": 0, "b": 0}
    for kind, table, dtype in (("i", ints, np.int64), ("f", floats, np.float64), ("b", bools, np.uint8)):
        for k, value in table.items():
            flat = np.ascontiguousarray(np.asarray(value).astype(dtype).reshape(-1))
            header[2 * k], header[2 * k + 1] = sizes[kind], len(flat)
            parts[kind].append(flat)
            sizes[kind] += len(flat)
    idata = np.concatenate(parts["i"])
    fdata = np.concatenate(parts["f"])
    bdata = np.concatenate(parts["b"]) if parts["b"] else np.zeros(0, dtype=np.uint8)
    work = K.work_size(len(parent), len(shapes.joint), n_round, n_buffer)
    return fdata, idata, bdata, work


class Query:
    """Low-overhead single-configuration queries of a checker (see the module notes).

    Parameters
    ----------
    checker : Checker
        The checker whose pairs, shapes and method the query answers for.
    """

    def __init__(self, checker: Checker) -> None:
        self.checker = checker
        self._fdata, self._idata, self._bdata, n_work = pack(checker)
        self._work = np.empty(n_work)
        K.init_work(self._fdata, self._idata, self._bdata, self._work)
        self._dist = np.empty((1, checker.n_pairs))
        self._hit = np.empty(1, dtype=np.bool_)
        self._nq = checker.robot.nq
        # the paper's tests are a kernel of their own (compiled only for method="paper")
        self._collide = K.packed_in_collision_paper if checker.method == "paper" else K.packed_in_collision

    def _rows(self, q: Any) -> np.ndarray:
        """``q`` as (N, nq) float64 C-contiguous, through the checker's full validation."""
        Q, _ = self.checker.robot.check_configurations(q)
        return np.ascontiguousarray(Q)

    def distances(self, q: np.ndarray) -> np.ndarray:
        """Signed distances ``(P,)`` of one configuration ``q (nq,)``: the query's buffer, overwritten
        by the next call. Equal bit for bit to ``checker.distances(q)``."""
        if type(q) is not np.ndarray or q.dtype is not _F64 or q.ndim != 1 or not q.flags.c_contiguous:
            return self._slow_distances(q)
        if K.packed_distances(q.reshape(1, -1), self._fdata, self._idata, self._bdata, self._work, 0.0, False,
                              True, self._dist):
            return self._slow_distances(q)
        return self._dist[0]

    def _slow_distances(self, q: object) -> np.ndarray:
        Q = self._single(q)
        K.packed_distances(Q, self._fdata, self._idata, self._bdata, self._work, 0.0, False, False, self._dist)
        return self._dist[0]

    def in_collision(self, q: np.ndarray) -> bool:
        """Whether one configuration ``q (nq,)`` collides; equal to ``checker.in_collision(q)``."""
        if type(q) is not np.ndarray or q.dtype is not _F64 or q.ndim != 1 or not q.flags.c_contiguous:
            return self._slow_in_collision(q)
        if self._collide(q.reshape(1, -1), self._fdata, self._idata, self._bdata, self._work, True,
                                 self._hit):
            return self._slow_in_collision(q)
        return bool(self._hit[0])

    def _slow_in_collision(self, q: object) -> bool:
        Q = self._single(q)
        self._collide(Q, self._fdata, self._idata, self._bdata, self._work, False, self._hit)
        return bool(self._hit[0])

    def min_distance(self, q: np.ndarray) -> float:
        """Smallest signed distance over the active pairs at ``q (nq,)`` (``inf`` without pairs)."""
        d = self.distances(q)
        return float(d.min()) if len(d) else float("inf")

    def _single(self, q: Any) -> np.ndarray:
        Q = self._rows(q)
        if Q.shape[0] != 1 or np.ndim(q) != 1:
            raise InvalidValueError("q shape", tuple(np.shape(q)), f"one configuration ({self._nq},)")
        return Q

    # -- the checker's own fast path (fresh outputs) -----------------------------------------------
    def checker_distances(self, q: np.ndarray, cutoff: float, use_cutoff: bool) -> np.ndarray | None:
        """``checker.distances(q)`` for a float64 C-contiguous ``q`` of one configuration or at most
        ``SERIAL_MAX`` rows, as a fresh array; None when ``q`` needs the full validation."""
        single = q.ndim == 1
        Q = q.reshape(1, -1) if single else q
        if Q.ndim != 2 or Q.shape[0] > K.CHUNK:
            return None
        out = np.empty((Q.shape[0], self.checker.n_pairs))
        if K.packed_distances(Q, self._fdata, self._idata, self._bdata, self._work, cutoff, use_cutoff, True, out):
            return None
        return out[0] if single else out

    def checker_in_collision(self, q: np.ndarray) -> bool | np.ndarray | None:
        """``checker.in_collision(q)`` likewise (a bool for one configuration); None when ``q`` needs
        the full validation."""
        single = q.ndim == 1
        Q = q.reshape(1, -1) if single else q
        if Q.ndim != 2 or Q.shape[0] > K.CHUNK:
            return None
        if single:
            if self._collide(Q, self._fdata, self._idata, self._bdata, self._work, True, self._hit):
                return None
            return bool(self._hit[0])
        out = np.empty(Q.shape[0], dtype=np.bool_)
        if self._collide(Q, self._fdata, self._idata, self._bdata, self._work, True, out):
            return None
        return out
