"""The fused exact pass's data in ONE flat float64 array, for single calls and small batches.

Numba's dispatch types and unboxes every argument on every call: the serial fused pass took 36
arrays (the shapes' plan in the fused order, the hull kinematics and the packed hulls), about 6 µs
a call, more than the work on a small robot. :func:`pack_hulls` copies them once into a blob (the
layout of :mod:`elcaps.check.packed`: a header of byte offsets and lengths, then 8-byte aligned
segments), and :func:`hulls_single` rebuilds the named tuples as views of it (no copy) and runs
:func:`elcaps.check.overlap.config_hulls` on each configuration, after validating ``q`` against
the shapes' packed plan (:func:`elcaps.check.packed.check_rows`). The warm start of the hull tests
(``cdir``, ``chint``) changes from call to call, so it stays two arguments of its own.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np
from numba import types

from .layout import KinArrays, ShapePairs, Shapes
from .packed import _f1, _i1, _seg_b, _seg_f2, _seg_i, _viewer, pack_segments

_i2 = _viewer(types.int64, 2)

# segments
(K_PARENT, K_CODE, K_IDX_Q, K_PLACEMENT, K_AXIS, S_JOINT, S_KIND, S_LOCAL, S_SEGMENT, S_NEED_WORLD, SP_A, SP_B,
 SP_PAIR, SP_STATIC, H_PARENT, H_CODE, H_IDX_Q, H_PLACEMENT, H_AXIS, GJOINT, VERTICES, NEIGHBORS, NEIGHBOR_OFFSETS,
 OFFSETS, CENTER, RADIUS, GPAIRS, POFF, META) = range(29)
N_SEGMENTS = 29
M_N_ROUND, M_SHARED_KIN = 0, 1  # the META segment's scalars


def pack_hulls(kin: KinArrays, shapes: Shapes, sp: ShapePairs, n_round: int, hull_kin: KinArrays, shared_kin: bool,
               gjoint: np.ndarray, V: np.ndarray, NB: np.ndarray, NO: np.ndarray, off: np.ndarray,
               center: np.ndarray, radius: np.ndarray, gpairs: np.ndarray, poff: np.ndarray) -> np.ndarray:
    """The blob of the fused pass's arguments (those of :func:`elcaps.check.overlap.hulls_in_collision_batch`
    between ``q`` and the warm start)."""
    values: list[Any] = [*kin, *shapes, *sp, *hull_kin, gjoint, V, NB, NO, off, center, radius, gpairs, poff,
                         [n_round, int(shared_kin)]]
    return pack_segments([(v, _dtype(v)) for v in values])


def _dtype(value: Any) -> type:
    kind = np.asarray(value).dtype.kind
    return np.bool_ if kind == "b" else (np.float64 if kind == "f" else np.int64)


@nb.njit(cache=True, inline="always")
def _f(blob, hdr, k, ncols):
    """Segment ``k`` as a C-contiguous ``(len / ncols, ncols)`` float64 view."""
    return _seg_f2(blob, hdr, k, hdr[2 * k + 1] // ncols, ncols)


@nb.njit(cache=True, inline="always")
def unpack(blob):
    """The fused pass's arguments as views of ``blob``: ``(kin, shapes, sp, n_round, hull_kin, shared_kin,
    gjoint, V, NB, NO, off, center, radius, gpairs, poff)``."""
    hdr = _i1(blob, 0, 2 * N_SEGMENTS, 0)
    kin = KinArrays(_seg_i(blob, hdr, K_PARENT), _seg_i(blob, hdr, K_CODE), _seg_i(blob, hdr, K_IDX_Q),
                    _f(blob, hdr, K_PLACEMENT, 12), _f(blob, hdr, K_AXIS, 3))
    ns = hdr[2 * S_JOINT + 1]
    shapes = Shapes(_seg_i(blob, hdr, S_JOINT), _seg_i(blob, hdr, S_KIND), _seg_f2(blob, hdr, S_LOCAL, ns, 16),
                    _seg_f2(blob, hdr, S_SEGMENT, ns, hdr[2 * S_SEGMENT + 1] // max(ns, 1)),
                    _seg_b(blob, hdr, S_NEED_WORLD))
    nk = hdr[2 * SP_A + 1]
    sp = ShapePairs(_seg_i(blob, hdr, SP_A), _seg_i(blob, hdr, SP_B), _seg_i(blob, hdr, SP_PAIR),
                    _seg_f2(blob, hdr, SP_STATIC, hdr[2 * SP_STATIC + 1] // max(nk, 1), nk))
    hull_kin = KinArrays(_seg_i(blob, hdr, H_PARENT), _seg_i(blob, hdr, H_CODE), _seg_i(blob, hdr, H_IDX_Q),
                         _f(blob, hdr, H_PLACEMENT, 12), _f(blob, hdr, H_AXIS, 3))
    meta = _seg_i(blob, hdr, META)
    gpairs = _i2(blob, hdr[2 * GPAIRS], hdr[2 * GPAIRS + 1] // 2, 2)
    return (kin, shapes, sp, meta[M_N_ROUND], hull_kin, meta[M_SHARED_KIN] != 0, _seg_i(blob, hdr, GJOINT),
            _f(blob, hdr, VERTICES, 3), _seg_i(blob, hdr, NEIGHBORS), _seg_i(blob, hdr, NEIGHBOR_OFFSETS),
            _seg_i(blob, hdr, OFFSETS), _f(blob, hdr, CENTER, 3), _f1(blob, hdr[2 * RADIUS], hdr[2 * RADIUS + 1], 0),
            gpairs, _seg_i(blob, hdr, POFF))


__all__ = ["N_SEGMENTS", "pack_hulls", "unpack"]
