"""A self-collision barrier for pink (``pip install pin-pink``) on elcaps' distances and Jacobians.

``SelfCollisionBarrier(checker, n_collision_pairs)`` has the interface of
``pink.barriers.SelfCollisionBarrier``, so it drops into ``pink.solve_ik(..., barriers=[...])``; it
needs no collision model in pink's ``Configuration``.
"""

from __future__ import annotations

import numpy as np
from pink.barriers import Barrier
from pink.configuration import Configuration

from ..check.checker import Checker
from ..errors import InvalidValueError


class SelfCollisionBarrier(Barrier):
    r"""Barrier ``h(q) = d(q) - d_min`` on the ``n_collision_pairs`` closest link pairs of ``checker``.

    Parameters
    ----------
    checker : elcaps.Checker on the same Pinocchio model as pink's ``Configuration``.
    n_collision_pairs : number of rows (the closest link pairs at the current configuration);
        default: every active pair.
    gain, safe_displacement_gain : as in pink's ``Barrier``.
    d_min : non-negative float, metres kept between the shapes.

    Notes
    -----
    ``compute_barrier`` returns ``(dim,)`` distances minus ``d_min`` from ``checker.distances(q)``;
    ``compute_jacobian`` returns ``(dim, nv)`` rows of the analytic ``checker.distance_jacobian(q)``
    for the same pairs (selected by the same rule, so rows match).
    """

    def __init__(self, checker: Checker, n_collision_pairs: int | None = None, gain: float | np.ndarray = 1.0,
                 safe_displacement_gain: float = 1.0, d_min: float = 0.02) -> None:
        if not isinstance(checker, Checker):
            raise InvalidValueError("checker", checker, "an elcaps Checker", shown=type(checker).__name__)
        n = checker.n_pairs if n_collision_pairs is None else n_collision_pairs
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 0 < n <= checker.n_pairs:
            raise InvalidValueError("n_collision_pairs", n_collision_pairs,
                                    f"an integer from 1 to the checker's {checker.n_pairs} pairs")
        if not (isinstance(d_min, (int, float)) and d_min >= 0):
            raise InvalidValueError("d_min", d_min, "a non-negative number of metres")
        super().__init__(dim=int(n), gain=gain, safe_displacement_gain=safe_displacement_gain)
        self.checker = checker
        self.d_min = float(d_min)
        self._key: bytes | None = None
        self._rows = np.arange(int(n))
        self._distances = np.zeros(int(n))

    def _update(self, q: np.ndarray) -> None:
        key = np.asarray(q, dtype=np.float64).tobytes()
        if key == self._key:
            return
        d = self.checker.distances(q)
        rows = np.arange(len(d)) if self.dim == len(d) else np.argpartition(d, self.dim - 1)[:self.dim]
        self._key, self._rows, self._distances = key, rows, d[rows]

    def compute_barrier(self, configuration: Configuration) -> np.ndarray:
        """(dim,) ``d - d_min`` of the closest link pairs, metres."""
        self._update(configuration.q)
        return self._distances - self.d_min

    def compute_jacobian(self, configuration: Configuration) -> np.ndarray:
        """(dim, nv) derivative of :meth:`compute_barrier` with respect to the tangent coordinates."""
        self._update(configuration.q)
        return self.checker.distance_jacobian(configuration.q)[self._rows]
