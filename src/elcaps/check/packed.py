"""The packed form of a checker: its whole compiled data in ONE flat float64 array (single calls).

A numba call costs a fixed price per argument (typing and unboxing, ≈ 0.1 µs an array) and typing a
nested tuple of arrays in Python costs microseconds. For one configuration per call that is more
than the kernel itself, so :func:`pack` copies a checker's :class:`~elcaps.check.plan.CheckPlan` once
into a single ``blob``: a header, the int64, float64 and bool segments, and the per-call scratch
(``work``). The kernels rebuild the named tuples of :mod:`elcaps.check.layout` as views of the blob
(no copy) and call the same per-configuration code as the batched kernels, so the results are
bit-identical.

The views are made by the intrinsics of :func:`_viewer`: an array struct filled from the blob's
data pointer, a byte offset, a shape and C strides. (``reshape`` costs ≈ 25–60 ns a view through
numba's run-time helper, ``.view(dtype)`` ≈ 15 ns: with 25 views, most of a single call.)

Header (int64, at byte 0): ``hdr[2 k]`` the byte offset of segment ``k``, ``hdr[2 k + 1]`` its
length in elements. ``q`` is validated inside the kernels (:func:`check_rows`: nq values, finite,
unit-norm groups of norm² within :data:`UNIT_EXACT` of 1); a non-zero code sends the caller to the
full validation, which normalises or raises.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba as nb
import numpy as np
from numba import types
from numba.core import cgutils
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

from ..geometry.shapes import PACKED_SIZE
from ..kernel_memory import NO_REFCOUNT, REFCOUNT
from . import kernels as K
from .layout import (
    GATHER_SIZE,
    SEG_MOVING,
    SEG_SIZE,
    STATIC_SIZE,
    Compiled,
    FirstPoses,
    KinArrays,
    Rows,
    Scratch,
    ShapePairs,
    Shapes,
)

if TYPE_CHECKING:
    from .checker import Checker

# segments: int64
I_PARENT, I_CODE, I_IDX_Q, I_SHAPE_JOINT, I_SHAPE_KIND = 0, 1, 2, 3, 4
I_SP_A, I_SP_B, I_SP_PAIR = 5, 6, 7  # distance order
I_CSP_A, I_CSP_B, I_CSP_PAIR = 8, 9, 10  # in_collision order
I_ROW_A, I_ROW_B0, I_ROW_LEN, I_ROW_OFF, I_ROW_SLOT = 11, 12, 13, 14, 15  # stored int64, read as uint64
I_UNIT = 16  # unit-norm coordinate groups: (start, length) pairs
I_META = 17  # META_* scalars
# float64
F_PLACEMENT, F_AXIS, F_SHAPE_LOCAL, F_SEG_LOCAL, F_STATIC, F_CSTATIC = 18, 19, 20, 21, 22, 23
# bool (one byte each)
B_NEED_WORLD, B_FIRST_JOINT, B_FIRST_SHAPE = 24, 25, 26
W_WORK = 27  # float64 scratch (Scratch views)
I_LEAD = 28  # FirstPoses' lead stage
N_SEGMENTS = 29
# META_* scalars
META_NQ, META_N_ROUND, META_DIRECT, META_N_PAIRS, META_N_BUFFER, META_N_GATHER, META_N_JOINTS = 0, 1, 2, 3, 4, 5, 6
META_N_SHAPES, META_N_SHAPE_PAIRS = 7, 8
N_META = 9
# return codes (single in_collision: FREE / HIT; anything >= BAD_SHAPE: run the full validation)
OK = FREE = 0
HIT = 1
BAD_SHAPE, NOT_FINITE, NOT_UNIT = 2, 3, 4
LARGE_PAIRS = 1000  # shape pairs from which single calls scan on a fresh scratch (elcaps.check.single)
UNIT_EXACT = 2e-12  # |norm² - 1| at most this counts as unit (elcaps.robot.model._EXACT)


def _viewer(dtype: types.Type, ndim: int):
    """An intrinsic ``view(buffer, byte_offset, n0, n1)``: a C-contiguous ``dtype`` array of shape
    ``(n0,)`` (ndim 1; ``n1`` unused) or ``(n0, n1)`` over ``buffer``'s memory from ``byte_offset``,
    sharing its owner. The caller guarantees that it fits."""
    rtype = types.Array(dtype, ndim, "C")

    @intrinsic
    def view(typingctx, buffer, offset, n0, n1):
        sig = rtype(buffer, offset, n0, n1)

        def codegen(context, builder, sig, args):
            src = make_array(sig.args[0])(context, builder, args[0])
            dst = make_array(rtype)(context, builder)
            off, r, c = (context.cast(builder, v, t, types.intp) for v, t in zip(args[1:], sig.args[1:], strict=True))
            size = context.get_constant(types.intp, context.get_abi_sizeof(context.get_data_type(dtype)))
            start = builder.gep(builder.bitcast(src.data, cgutils.voidptr_t), [off])
            data = builder.bitcast(start, context.get_data_type(dtype).as_pointer())
            shape, strides = ([r], [size]) if ndim == 1 else ([r, c], [builder.mul(c, size), size])
            populate_array(dst, data=data, shape=cgutils.pack_array(builder, shape),
                           strides=cgutils.pack_array(builder, strides), itemsize=size, meminfo=src.meminfo,
                           parent=src.parent)
            return impl_ret_borrowed(context, builder, rtype, dst._getvalue())

        return sig, codegen

    return view


_i1 = _viewer(types.int64, 1)
_u1 = _viewer(types.uint64, 1)
_b1 = _viewer(types.boolean, 1)
_f1 = _viewer(types.float64, 1)
_f2 = _viewer(types.float64, 2)


@nb.njit(cache=True, inline="always")
def _seg_i(blob, hdr, k):
    return _i1(blob, hdr[2 * k], hdr[2 * k + 1], 0)


@nb.njit(cache=True, inline="always")
def _seg_u(blob, hdr, k):
    return _u1(blob, hdr[2 * k], hdr[2 * k + 1], 0)


@nb.njit(cache=True, inline="always")
def _seg_b(blob, hdr, k):
    return _b1(blob, hdr[2 * k], hdr[2 * k + 1], 0)


@nb.njit(cache=True, inline="always")
def _seg_f2(blob, hdr, k, nrows, ncols):
    return _f2(blob, hdr[2 * k], nrows, ncols)


@nb.njit(cache=True, inline="always")
def _header(blob):
    hdr = _i1(blob, 0, 2 * N_SEGMENTS, 0)
    return hdr, _seg_i(blob, hdr, I_META)


@nb.njit(cache=True, inline="always")
def _compiled(blob, hdr, meta):
    """The :class:`~elcaps.check.layout.Compiled` data as views of ``blob``."""
    nj, ns, k = meta[META_N_JOINTS], meta[META_N_SHAPES], meta[META_N_SHAPE_PAIRS]
    kin = KinArrays(_seg_i(blob, hdr, I_PARENT), _seg_i(blob, hdr, I_CODE), _seg_i(blob, hdr, I_IDX_Q),
                    _seg_f2(blob, hdr, F_PLACEMENT, nj, 12), _seg_f2(blob, hdr, F_AXIS, nj, 3))
    shapes = Shapes(_seg_i(blob, hdr, I_SHAPE_JOINT), _seg_i(blob, hdr, I_SHAPE_KIND),
                    _seg_f2(blob, hdr, F_SHAPE_LOCAL, ns, PACKED_SIZE), _seg_f2(blob, hdr, F_SEG_LOCAL, ns, SEG_SIZE),
                    _seg_b(blob, hdr, B_NEED_WORLD))
    sp = ShapePairs(_seg_i(blob, hdr, I_SP_A), _seg_i(blob, hdr, I_SP_B), _seg_i(blob, hdr, I_SP_PAIR),
                    _seg_f2(blob, hdr, F_STATIC, STATIC_SIZE, k))
    csp = ShapePairs(_seg_i(blob, hdr, I_CSP_A), _seg_i(blob, hdr, I_CSP_B), _seg_i(blob, hdr, I_CSP_PAIR),
                     _seg_f2(blob, hdr, F_CSTATIC, STATIC_SIZE, k))
    rows = Rows(_seg_u(blob, hdr, I_ROW_A), _seg_u(blob, hdr, I_ROW_B0), _seg_u(blob, hdr, I_ROW_LEN),
                _seg_u(blob, hdr, I_ROW_OFF), _seg_u(blob, hdr, I_ROW_SLOT))
    first = FirstPoses(_seg_b(blob, hdr, B_FIRST_JOINT), _seg_b(blob, hdr, B_FIRST_SHAPE), _seg_i(blob, hdr, I_LEAD))
    return Compiled(kin, shapes, sp, csp, rows, first)


@nb.njit(cache=True, inline="always")
def _scratch(work, hdr, meta):
    """The :class:`~elcaps.check.layout.Scratch` as views of the work segment of ``work`` (the blob):
    the layout of :func:`elcaps.check.kernels._scratch`."""
    o = hdr[2 * W_WORK]
    nj, ns = max(meta[META_N_JOINTS], 1), meta[META_N_SHAPES]
    ng, nbuf = max(meta[META_N_GATHER], ns, 3), meta[META_N_BUFFER]
    oMi = _f2(work, o, nj, 12)
    o += 8 * nj * 12
    world = _f2(work, o, ns, PACKED_SIZE)
    o += 8 * ns * PACKED_SIZE
    seg = _f2(work, o, SEG_SIZE, ns + K.ROW_PAD)
    o += 8 * SEG_SIZE * (ns + K.ROW_PAD)
    gather = _f2(work, o, GATHER_SIZE, ng)
    o += 8 * GATHER_SIZE * ng
    buf = _f1(work, o, nbuf, 0)
    o += 8 * nbuf
    return Scratch(oMi, world, seg, gather, buf, _f1(work, o, ns, 0))


@nb.njit(cache=True, inline="always")
def _fresh_scratch(data, meta):
    """The scratch of :func:`elcaps.check.kernels._scratch` (arrays of their own), for the kernels that
    run several configurations; ``data``: :func:`_compiled`. Why not the blob's own work segment: the
    kernels read the plan's views and write the scratch, and when they lie in one array (or the
    scratch's parts in one allocation) the compiler must assume that every store may change what the
    next loads read, so it reloads and does not vectorise the pair loops; separate fresh allocations
    cannot alias anything. Measured on the shipped Talos model (6,702 shape pairs), ``in_collision``
    of 300 configurations free on the shapes, one thread: 169 µs per configuration with the blob's
    work, 75 µs with fresh arrays (80 µs: the batched kernel on the plan's own arrays). A single call
    keeps the blob's work: the allocations would cost it more than they save on most calls
    (:func:`is_large`)."""
    return K._scratch(data.kin, data.shapes, meta[META_N_GATHER], meta[META_N_BUFFER])


def work_size(n_joints: int, n_shapes: int, n_gather: int, n_buffer: int) -> int:
    """Float64 elements of the work segment (the arrays of :func:`_scratch`)."""
    return (max(n_joints, 1) * 12 + n_shapes * PACKED_SIZE + SEG_SIZE * (n_shapes + K.ROW_PAD)
            + GATHER_SIZE * max(n_gather, n_shapes, 3) + n_buffer + n_shapes)


def pack_segments(segments: list[tuple[object, type]]) -> np.ndarray:
    """One float64 blob of ``(value, dtype)`` segments: a header ``hdr[2 k]`` (byte offset of segment
    ``k``), ``hdr[2 k + 1]`` (its length in elements), then each segment flattened, 8-byte aligned."""
    header = np.zeros(2 * len(segments), dtype=np.int64)
    parts = [header.view(np.uint8)]
    offset = header.nbytes
    for k, (value, dtype) in enumerate(segments):
        flat: np.ndarray = np.ascontiguousarray(np.asarray(value).astype(dtype).reshape(-1))
        raw = flat.view(np.uint8)
        raw = np.concatenate([raw, np.zeros(-len(raw) % 8, dtype=np.uint8)])  # 8-byte aligned segments
        header[2 * k], header[2 * k + 1] = offset, len(flat)
        parts.append(raw)
        offset += len(raw)
    parts[0] = header.view(np.uint8)
    return np.concatenate(parts).view(np.float64).copy()


def pack(checker: Checker) -> np.ndarray:
    """The checker's plan as one float64 blob (see the module notes), its work segment initialised
    (zero, and the world segments' rows that do not move)."""
    plan = checker.plan
    kin, shapes, sp, csp, rows, first = (plan.kin, plan.shapes, plan.shape_pairs, plan.collision_pairs, plan.rows,
                                         plan.first)
    robot = checker.robot
    unit = [x for sl in robot._unit_slices for x in (sl.start, sl.stop - sl.start)]
    n_rows = int(rows.offset[-1] + rows.length[-1]) if len(rows.length) else 0
    n_buffer = max(n_rows, len(sp.a), plan.n_round)
    meta = [0] * N_META
    meta[META_NQ], meta[META_N_ROUND], meta[META_DIRECT] = robot.nq, plan.n_round, int(plan.direct)
    meta[META_N_PAIRS], meta[META_N_BUFFER], meta[META_N_GATHER] = plan.n_pairs, n_buffer, plan.n_round
    meta[META_N_JOINTS], meta[META_N_SHAPES], meta[META_N_SHAPE_PAIRS] = len(kin.parent), len(shapes.joint), len(sp.a)
    n_work = work_size(len(kin.parent), len(shapes.joint), plan.n_round, n_buffer)
    segments: dict[int, tuple[object, type]] = {
        I_PARENT: (kin.parent, np.int64), I_CODE: (kin.code, np.int64), I_IDX_Q: (kin.idx_q, np.int64),
        I_SHAPE_JOINT: (shapes.joint, np.int64), I_SHAPE_KIND: (shapes.kind, np.int64),
        I_SP_A: (sp.a, np.int64), I_SP_B: (sp.b, np.int64), I_SP_PAIR: (sp.pair, np.int64),
        I_CSP_A: (csp.a, np.int64), I_CSP_B: (csp.b, np.int64), I_CSP_PAIR: (csp.pair, np.int64),
        I_ROW_A: (rows.a, np.int64), I_ROW_B0: (rows.b0, np.int64), I_ROW_LEN: (rows.length, np.int64),
        I_ROW_OFF: (rows.offset, np.int64), I_ROW_SLOT: (rows.pair_slot, np.int64), I_UNIT: (unit, np.int64),
        I_META: (meta, np.int64),
        F_PLACEMENT: (kin.placement, np.float64), F_AXIS: (kin.axis, np.float64),
        F_SHAPE_LOCAL: (shapes.local, np.float64), F_SEG_LOCAL: (shapes.segment, np.float64),
        F_STATIC: (sp.static, np.float64), F_CSTATIC: (csp.static, np.float64),
        B_NEED_WORLD: (shapes.need_world, np.bool_), B_FIRST_JOINT: (first.joint, np.bool_),
        B_FIRST_SHAPE: (first.shape, np.bool_), W_WORK: (np.zeros(n_work), np.float64),
        I_LEAD: (first.lead, np.int64)}
    blob = pack_segments([segments[k] for k in range(N_SEGMENTS)])
    init_work(blob)
    return blob


@nb.njit(cache=True)
def init_work(blob):
    """Zero the work segment and set the rows of the world segments that do not move."""
    hdr, meta = _header(blob)
    work = _f1(blob, hdr[2 * W_WORK], hdr[2 * W_WORK + 1], 0)
    work[:] = 0.0
    ns = meta[META_N_SHAPES]
    seg_local = _seg_f2(blob, hdr, F_SEG_LOCAL, ns, SEG_SIZE)
    seg = _scratch(blob, hdr, meta).seg
    for s in range(ns):
        for k in range(SEG_MOVING, SEG_SIZE):
            seg[k, s] = seg_local[s, k]


@nb.njit(cache=True, **NO_REFCOUNT)
def check_rows(q, blob):
    """:data:`OK` if every row of ``q (N, nq)`` has nq finite values whose unit-norm groups have norm²
    within :data:`UNIT_EXACT` of 1, else the first failing code."""
    hdr, meta = _header(blob)
    if q.shape[1] != meta[META_NQ]:
        return BAD_SHAPE
    unit = _seg_i(blob, hdr, I_UNIT)
    for i in range(q.shape[0]):
        total = 0.0
        for k in range(q.shape[1]):
            total += q[i, k]
        if not np.isfinite(total):
            return NOT_FINITE
        for g in range(unit.shape[0] // 2):
            n2 = 0.0
            for k in range(unit[2 * g], unit[2 * g] + unit[2 * g + 1]):
                n2 += q[i, k] * q[i, k]
            if not abs(n2 - 1.0) <= UNIT_EXACT:
                return NOT_UNIT
    return OK


@nb.njit(cache=True, inline="always")
def _one_row(q):
    return _f2(q, 0, 1, q.shape[0])


@nb.njit(cache=True, **NO_REFCOUNT)
def single_in_collision(q, blob):
    """``in_collision`` of one configuration ``q (nq,)`` (float64, C-contiguous): :data:`HIT` or
    :data:`FREE`, or a validation code ≥ :data:`BAD_SHAPE` (nothing computed). On a model of at
    least :data:`LARGE_PAIRS` shape pairs the lead pair is tested on the blob's work and the rest,
    if it is clear, on a fresh scratch (:func:`_fresh_scratch`: half the cost of a full scan there)."""
    Q = _one_row(q)
    code = check_rows(Q, blob)
    if code != OK:
        return code
    hdr, meta = _header(blob)
    data = _compiled(blob, hdr, meta)
    n_round = meta[META_N_ROUND]
    scratch = _scratch(blob, hdr, meta)
    if data.first.lead[0] != 0 and K._lead_overlap(Q, 0, data.kin, data.shapes, data.collision_pairs, n_round,
                                                  data.first, scratch):
        return HIT
    hit = (_scan_on_fresh_scratch(Q, data, meta) if meta[META_N_SHAPE_PAIRS] >= LARGE_PAIRS else
           K.config_in_collision(Q, 0, data.kin, data.shapes, data.collision_pairs, n_round, data.first, scratch))
    return HIT if hit else FREE


@nb.njit(cache=True, **REFCOUNT)  # (reference counting on: it allocates)
def _scan_on_fresh_scratch(Q, d, meta):
    """:func:`~elcaps.check.kernels.config_in_collision` of ``Q[0]`` on a fresh scratch (:func:`_fresh_scratch`),
    freed here: a kernel without reference counting would never free arrays returned to it."""
    return K.config_in_collision(Q, 0, d.kin, d.shapes, d.collision_pairs, meta[META_N_ROUND], d.first,
                                 _fresh_scratch(d, meta))


@nb.njit(cache=True, **NO_REFCOUNT)
def single_in_collision_paper(q, blob):
    """:func:`single_in_collision` for ``method="paper"``."""
    Q = _one_row(q)
    code = check_rows(Q, blob)
    if code != OK:
        return code
    hdr, meta = _header(blob)
    data = _compiled(blob, hdr, meta)
    hit = K.config_in_collision_paper(Q, 0, data.kin, data.shapes, data.collision_pairs, _scratch(blob, hdr, meta))
    return HIT if hit else FREE


@nb.njit(cache=True, **NO_REFCOUNT)
def single_distances(q, blob, out):
    """Link-pair distances ``out (P,)`` of one configuration ``q (nq,)``; returns :data:`OK` or a
    validation code (then ``out`` is not written)."""
    Q = _one_row(q)
    code = check_rows(Q, blob)
    if code != OK:
        return code
    hdr, meta = _header(blob)
    data = _compiled(blob, hdr, meta)
    K.config_distances(Q, 0, data.kin, data.shapes, data.shape_pairs, data.rows, meta[META_DIRECT] != 0, 0.0, False,
                       _scratch(blob, hdr, meta), _one_row(out))
    return OK


@nb.njit(cache=True)
def packed_distances(q, blob, cutoff, use_cutoff, validate, out):
    """``out (N, P)`` distances of ``q (N, nq)`` on the calling thread, after :func:`check_rows` if
    ``validate`` (its code is returned; ``out`` is written only when it is :data:`OK`)."""
    code = check_rows(q, blob) if validate else OK
    if code != OK:
        return code
    hdr, meta = _header(blob)
    data = _compiled(blob, hdr, meta)
    scratch = _fresh_scratch(data, meta)
    direct = meta[META_DIRECT] != 0
    for k in range(q.shape[0]):
        K.config_distances(q, k, data.kin, data.shapes, data.shape_pairs, data.rows, direct, cutoff, use_cutoff,
                           scratch, out)
    return OK


@nb.njit(cache=True)
def packed_in_collision(q, blob, validate, out):
    """``out (N,)`` ``in_collision`` of ``q (N, nq)`` on the calling thread, after :func:`check_rows`
    if ``validate`` (its code is returned). ``method="exact"`` (the paper's tests:
    :func:`packed_in_collision_paper`, a kernel of its own so that each compiles only when used)."""
    code = check_rows(q, blob) if validate else OK
    if code != OK:
        return code
    hdr, meta = _header(blob)
    data = _compiled(blob, hdr, meta)
    K.in_collision_range(q, 0, q.shape[0], data.kin, data.shapes, data.collision_pairs, meta[META_N_ROUND], data.first,
                         _fresh_scratch(data, meta), out)
    return OK


@nb.njit(cache=True)
def packed_in_collision_paper(q, blob, validate, out):
    """:func:`packed_in_collision` for ``method="paper"``."""
    code = check_rows(q, blob) if validate else OK
    if code != OK:
        return code
    hdr, meta = _header(blob)
    data = _compiled(blob, hdr, meta)
    scratch = _fresh_scratch(data, meta)
    for k in range(q.shape[0]):
        out[k] = K.config_in_collision_paper(q, k, data.kin, data.shapes, data.collision_pairs, scratch)
    return OK


__all__ = ["FREE", "HIT", "OK", "check_rows", "init_work", "pack", "pack_segments", "packed_distances",
           "packed_in_collision", "packed_in_collision_paper", "single_distances", "single_in_collision",
           "single_in_collision_paper", "work_size"]
