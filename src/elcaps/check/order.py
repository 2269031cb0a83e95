"""An order of tests that stops early: the greedy rule for min-sum set cover.

``in_collision`` stops at the first overlapping pair, so the pairs that overlap in many sampled
configurations, and above all in those the pairs before them leave, go first
(:func:`greedy_cover`). The greedy order is within a factor 4 of the order with the least mean
number of tests (Feige, Lovász and Tetali, "Approximating min sum set cover", 2004). Used by the
checker's plan (:mod:`elcaps.check.plan`). (The exact tier's fused pass keeps its link pairs' frequency
order, :func:`elcaps.check.overlap.hulls_order`: the greedy cover measured no different there, 6.0 µs
against 6.3 µs a configuration and 1.09 against 1.08 coal calls per configuration on Talos.)
"""

from __future__ import annotations

import numpy as np


def greedy_cover(hit: np.ndarray, near: np.ndarray) -> np.ndarray:
    """``(K,)`` an order of the columns of ``hit (N, K)`` bool that makes the first ``True`` of each
    row come early (the greedy rule for min-sum set cover): repeatedly the column ``True`` in most of
    the rows no chosen column covers, ties by ``near (K,)`` (smaller first); then the columns left,
    most often ``True`` first, ties by ``near``."""
    n, k = hit.shape
    chosen: list[int] = []
    taken = np.zeros(k, dtype=bool)
    left = np.ones(n, dtype=bool)
    while left.any():
        count = hit[left].sum(axis=0)
        count[taken] = 0
        best = count.max(initial=0)
        if best == 0:
            break
        tied = np.flatnonzero(count == best)
        pick = int(tied[np.argmin(near[tied])])
        chosen.append(pick)
        taken[pick] = True
        left &= ~hit[:, pick]
    rest = np.flatnonzero(~taken)
    rest = rest[np.lexsort((near[rest], -hit[:, rest].sum(axis=0)))]
    return np.concatenate([np.asarray(chosen, dtype=np.int64), rest.astype(np.int64)])


__all__ = ["greedy_cover"]
