"""``Query``: one configuration at a time at low overhead (planners, control loops).

A :class:`Query` is bound to one :class:`~elcaps.check.checker.Checker`. It packs the checker's
plan once into one flat array (:mod:`elcaps.check.packed`) and preallocates the output, so that a
call costs numba's dispatch on two or three flat arrays plus the per-configuration kernel. The
single-call kernels are compiled for float64 C-contiguous arrays only, so numba's dispatch does
the type check; ``q`` is validated inside the kernel (nq values, finite, unit-norm groups of norm
1 within 2e-12). Anything else (lists, other dtypes, values that need normalising, bad input) goes
through the checker's full validation, which normalises or raises the usual
:class:`~elcaps.errors.InvalidValueError`. Results are bit-identical to the checker's batched
calls (the same per-configuration kernel on the same inputs).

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

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InvalidValueError
from . import packed, single

if TYPE_CHECKING:
    from .checker import Checker


class Query:
    """Low-overhead single-configuration queries of a checker (see the module notes).

    Parameters
    ----------
    checker : Checker
        The checker whose pairs, shapes and method the query answers for.
    blob : optional, the checker's packed plan (:func:`elcaps.check.packed.pack`) to share; by
        default the query packs its own.
    """

    def __init__(self, checker: Checker, blob: np.ndarray | None = None) -> None:
        self.checker = checker
        self.blob = packed.pack(checker) if blob is None else blob
        """The packed plan and scratch (float64, :mod:`elcaps.check.packed`)."""
        self._dist = np.empty(checker.n_pairs)
        self._nq = checker.robot.nq
        self._paper = paper = checker.method == "paper"
        self._many = packed.packed_in_collision_paper if paper else packed.packed_in_collision
        self.collide: Callable[[np.ndarray, np.ndarray], int] = self._first_collide
        """The compiled single-call kernel ``collide(q, blob)`` -> 0 free, 1 hit, > 1 ``q`` needs the
        full validation (compiled on its first call: :func:`elcaps.check.single.single_kernel`)."""
        self.distances_into: Callable[[np.ndarray, np.ndarray, np.ndarray], int] = self._first_distances
        """The compiled single-call kernel ``distances_into(q, blob, out (P,))`` -> 0, or > 0 likewise."""

    def _first_collide(self, q: np.ndarray, blob: np.ndarray) -> int:
        self.collide = single.single_kernel(self._paper, "in_collision", single.is_large(self.blob))
        return self.collide(q, blob)

    def _first_distances(self, q: np.ndarray, blob: np.ndarray, out: np.ndarray) -> int:
        self.distances_into = single.single_kernel(self._paper, "distances", single.is_large(self.blob))
        return self.distances_into(q, blob, out)

    def distances(self, q: np.ndarray) -> np.ndarray:
        """Signed distances ``(P,)`` of one configuration ``q (nq,)``: the query's buffer, overwritten
        by the next call. Equal bit for bit to ``checker.distances(q)``."""
        try:
            if not self.distances_into(q, self.blob, self._dist):
                return self._dist
        except TypeError:  # not a float64 C-contiguous 1-D array
            pass
        return self._slow_distances(q)

    def _slow_distances(self, q: Any) -> np.ndarray:
        packed.packed_distances(self._single(q), self.blob, 0.0, False, False, self._dist.reshape(1, -1))
        return self._dist

    def in_collision(self, q: np.ndarray) -> bool:
        """Whether one configuration ``q (nq,)`` collides; equal to ``checker.in_collision(q)``."""
        try:
            code = self.collide(q, self.blob)
        except TypeError:  # not a float64 C-contiguous 1-D array
            code = packed.BAD_SHAPE
        if code > packed.HIT:
            return self._slow_in_collision(q)
        return code == packed.HIT

    def _slow_in_collision(self, q: Any) -> bool:
        hit = np.empty(1, dtype=np.bool_)
        self._many(self._single(q), self.blob, False, hit)
        return bool(hit[0])

    def min_distance(self, q: np.ndarray) -> float:
        """Smallest signed distance over the active pairs at ``q (nq,)`` (``inf`` without pairs)."""
        d = self.distances(q)
        return float(d.min()) if len(d) else float("inf")

    def _single(self, q: Any) -> np.ndarray:
        """``q`` through the checker's full validation, as (1, nq) float64 C-contiguous."""
        Q, _ = self.checker.robot.check_configurations(q)
        if Q.shape[0] != 1 or np.ndim(q) != 1:
            raise InvalidValueError("q shape", tuple(np.shape(q)), f"one configuration ({self._nq},)")
        return np.ascontiguousarray(Q)

