"""Reductions over the pairs that stream in chunks: memory independent of N.

``min_distance``, the closest pair and the colliding-pair counts of ``N`` configurations need one
or two numbers per configuration, not the ``(N, P)`` distance matrix. :func:`reduce_batch` runs the
checker's per-configuration distance kernel (:func:`elcaps.check.kernels.config_distances`, on the
packed data of :mod:`elcaps.check.packed`) into a ``(1, P)`` row per chunk of configurations and
keeps, per configuration, the smallest distance, the first pair that attains it and the number of
pairs with a negative distance. Memory beyond the input is the three ``(N,)`` outputs (20 bytes a
configuration) plus a few kilobytes per chunk. Each configuration is computed by one thread with the
same operations as :meth:`Checker.distances`, so the values are bit-identical to
``distances(q).min(axis=1)`` whatever the thread count.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba as nb
import numpy as np

from . import kernels as K
from . import packed as P

if TYPE_CHECKING:
    from .checker import Checker


@nb.njit(cache=True)
def _reduce_chunk(q, k0, k1, blob, value, index, count):
    """:func:`reduce_batch` for configurations ``k0 <= k < k1``, with scratch of its own
    (:func:`elcaps.check.packed._fresh_scratch`)."""
    hdr, meta = P._header(blob)
    n_pairs = meta[P.META_N_PAIRS]
    direct = meta[P.META_DIRECT] != 0
    data = P._compiled(blob, hdr, meta)
    scratch = P._fresh_scratch(data, meta)
    qrow = np.empty((1, q.shape[1]))
    row = np.empty((1, n_pairs))
    for k in range(k0, k1):
        for j in range(q.shape[1]):
            qrow[0, j] = q[k, j]
        K.config_distances(qrow, 0, data.kin, data.shapes, data.shape_pairs, data.rows, direct, 0.0, False, scratch,
                           row)
        best = np.inf
        at = -1
        hits = 0
        for p in range(n_pairs):
            d = row[0, p]
            if d < best:
                best = d
                at = p
            if d < 0.0:
                hits += 1
        value[k] = best
        index[k] = at
        count[k] = hits


@nb.njit(cache=True, parallel=True)
def reduce_batch(q, blob, chunk, value, index, count):
    """Per configuration of ``q (N, nq)`` (validated): ``value (N,)`` the smallest link-pair distance
    (``inf`` without pairs), ``index (N,)`` the first pair attaining it (-1 without pairs) and
    ``count (N,)`` int32 the number of pairs with distance < 0. Parallel over chunks of ``chunk``
    (each chunk: :func:`_reduce_chunk`, its own scratch)."""
    n = q.shape[0]
    for c in nb.prange((n + chunk - 1) // chunk):
        _reduce_chunk(q, c * chunk, min(n, (c + 1) * chunk), blob, value, index, count)


def reduce(checker: Checker, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(min distance (N,) float64, closest pair (N,) int64, colliding pairs (N,) int32)`` of
    validated configurations ``Q (N, nq)`` (float64, C-contiguous), streamed in chunks.

    The closest pair is an index into ``checker.pairs`` (-1 without pairs).
    """
    blob = checker._packed()
    n = Q.shape[0]
    value = np.empty(n)
    index = np.empty(n, dtype=np.int64)
    count = np.empty(n, dtype=np.int32)
    if n:
        with nb.parallel_chunksize(1):
            reduce_batch(Q, blob, K.chunk_size(n, nb.get_num_threads()), value, index, count)
    return value, index, count


def closest_pair(checker: Checker, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(distance, pair index)`` of the closest active pair per configuration of ``q (N, nq)``
    (or scalars for ``q (nq,)``), without the ``(N, P)`` matrix."""
    Q, single = checker.robot.check_configurations(q)
    value, index, _ = reduce(checker, np.ascontiguousarray(Q))
    return (value[0], index[0]) if single else (value, index)


def colliding_counts(checker: Checker, q: np.ndarray) -> np.ndarray | int:
    """Number of active pairs with distance < 0 per configuration of ``q (N, nq)`` -> (N,) int32
    (an int for ``q (nq,)``), without the ``(N, P)`` matrix."""
    Q, single = checker.robot.check_configurations(q)
    _, _, count = reduce(checker, np.ascontiguousarray(Q))
    return int(count[0]) if single else count
