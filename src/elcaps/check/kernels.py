"""Compiled per-configuration and batched kernels of the checker.

Per configuration: forward kinematics of the compiled joints (:mod:`elcaps.robot.kinematics`), every
shape's world pose once, then the shape pairs. Shape pairs are stored sorted in two groups:

- *round* pairs (sphere / capsule against sphere / capsule): the narrow phase's segment–segment
  kernel inlined (:func:`elcaps.geometry.narrowphase.segment.segment_params_core`, the one ``elcaps.distance``
  uses too), ``distance = |closest points| - r_a - r_b``;
- *general* pairs (anything with an ellipsoid or an elliptical capsule): the narrow phase's
  kernels, behind a conservative pre-test on each shape's *outer* capsule (the axis segment swept
  by a ball of radius max(a, b, c), which contains the shape) and *inner* capsule (radius
  min(a, b, c), contained in the shape).

A link pair's distance is the minimum over its shape pairs. Batches run ``prange`` over chunks of
:data:`CHUNK` configurations (fewer for small batches: :func:`chunk_size`), each chunk with its own
scratch arrays, so that each configuration is
computed by one thread with the same operations whatever the thread count, and memory beyond the
output is a few tens of kilobytes per chunk. Chunks are handed to the threads one at a time (the caller
wraps the call in ``numba.parallel_chunksize(1)``), which balances uneven work (``in_collision``
stops early) and a core that is busy with something else.

Round pairs in :func:`config_distances` are computed by *rows*: the pairs of one shape ``a`` with a
run of consecutive shapes ``b0 <= b < b0 + n`` (``n`` rounded up to a multiple of :data:`ROW_PAD`),
so that the inner loop reads the world segments of ``b`` contiguously and runs in full SIMD
iterations, without the per-pair gather that otherwise costs more than the distance itself. A run
also covers the inactive shapes between two active ones when the gap is at most :data:`ROW_GAP`;
those extra values are never read. :func:`config_in_collision` keeps the gather
(:func:`round_block`), because it stops early in an order of its own (the most often colliding
pairs first, with only their joints posed before they are tested: :func:`first_poses`); both
compute each pair with the same operations on the same inputs, so their distances agree bit for
bit.

The kernels' arguments are the named tuples of :mod:`elcaps.check.layout` (``kin``: KinArrays,
``shapes``: Shapes, ``sp``: ShapePairs, ``rows``: Rows, ``first``: FirstPoses, ``scratch``:
Scratch), built once by :func:`elcaps.check.plan.plan_checker`; their slots are named there
(``SEG_*``, ``STATIC_*``, ``GATHER_*``) and in :mod:`elcaps.geometry.shapes` (``P_*``). The world
segments are stored by columns, ``scratch.seg (SEG_SIZE, S + ROW_PAD)`` (padding columns are zero).

Reference counting: the per-configuration kernels that are called, not inlined, are compiled with
``**NO_REFCOUNT`` (numba's ``_nrt=False``: its reference counting off in that function). With it on,
numba increments and decrements the reference count of every array a function receives or views, an
atomic operation each, and a call with a dozen arrays cost more than its work (the lead test of the
Talos capsule fit: 0.15 against 0.11 µs a configuration; numba's IR: 22 increments and 36
decrements in ``_pose_lead``). These kernels allocate nothing and keep no array, so they need no
counting. A callee compiled from such a kernel inherits the option, so the two calls that reach an
allocation (the narrow phase's EPA) go through wrappers compiled with ``**REFCOUNT``:
:func:`_general_value` and :func:`_overlap_exact`. A kernel without reference counting that allocated would
not compile, so the option cannot hide a leak.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..geometry.narrowphase.kernels import general_value_bounded, overlap_fast, paper_collide, signed_distance
from ..geometry.narrowphase.segment import segment_params_core
from ..geometry.shapes import P_A, P_B, P_C, P_CENTER, P_HALF, P_ROT, PACKED_SIZE
from ..kernel_memory import NO_REFCOUNT, REFCOUNT
from ..robot.fk_kernels import joint_placement
from ..robot.kinematics import joint_placements_one
from .certificates import APART, OVERLAP, UNDECIDED, cheap_verdict
from .layout import (
    GATHER_DA,
    GATHER_DB,
    GATHER_R,
    GATHER_SIZE,
    SEG_D,
    SEG_INV_LEN2,
    SEG_LEN2,
    SEG_MOVING,
    SEG_P0,
    SEG_R_INNER,
    SEG_R_OUTER,
    SEG_SIZE,
    STATIC_BALLS,
    STATIC_INV_A,
    STATIC_INV_B,
    STATIC_LEN2_A,
    STATIC_LEN2_B,
    STATIC_R_OUTER,
    Scratch,
)

CHUNK = 64  # configurations per parallel work item (at most; see chunk_size)
IC_CHUNK = 256  # the same for in_collision, whose configurations are mostly decided by one pair
ROW_PAD = 8  # a row's length is a multiple of this: 8 doubles, one AVX-512 vector (two AVX2 ones)
ROW_GAP = 8  # more inactive shapes than this between two active ones start a new row
_U = nb.uint64  # row indices are unsigned: no negative-index wraparound in the SIMD loop


def chunk_size(n: int, threads: int, most: int = CHUNK) -> int:
    """Configurations per parallel work item for a batch of ``n``: ``most``, or fewer so that
    every thread gets at least four chunks (a batch of 200 on 2 threads: 25, not 64, which would
    leave one thread 128 configurations and the other 72). Results do not depend on it.
    ``in_collision`` takes :data:`IC_CHUNK`: a chunk's scratch costs about 1 µs to set up, and a
    configuration the lead pair decides about 0.08 µs (the Talos capsule fit, 5,000 configurations:
    0.090 µs a configuration with chunks of 64, 0.078–0.080 with 256)."""
    return max(1, min(most, n // (4 * max(threads, 1))))


# Fast-math flags of the vectorised round-pair loop: no NaN / inf / signed-zero assumptions only, so
# that min / max vectorise; no contraction or reassociation, so every element is computed by the
# same IEEE operations whether it falls in the SIMD body or the scalar remainder.
_ROUND_FLAGS = {"nnan", "ninf", "nsz"}


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=_ROUND_FLAGS)
def _round_distance(rx, ry, rz, dx, dy, dz, ex, ey, ez, a, e, inv_a, inv_e):
    """Distance between segments p + s·d and q + t·e, s, t in [0, 1], given r = p - q, the squared
    lengths ``a = |d|²``, ``e = |e|²`` and their inverses (``segment.inverse_len2``).

    The closest points come from the narrow phase's one segment–segment kernel
    (:func:`elcaps.geometry.narrowphase.segment.segment_params_core`: cross-product stationary point,
    length-relative thresholds, branch free so that the loop over pairs is SIMD-vectorised), the
    same that ``elcaps.distance`` uses for capsule pairs.
    """
    s, t = segment_params_core(rx, ry, rz, dx, dy, dz, ex, ey, ez, a, e, inv_a, inv_e)
    x = rx + s * dx - t * ex
    y = ry + s * dy - t * ey
    z = rz + s * dz - t * ez
    return np.sqrt(x * x + y * y + z * z)


@nb.njit(cache=True, inline="always", error_model="numpy")
def segment_distance(seg, a, b):
    """Distance between the axis segments of shapes ``a`` and ``b`` (columns of ``seg (10, S)``)."""
    return _round_distance(seg[SEG_P0, a] - seg[SEG_P0, b], seg[SEG_P0 + 1, a] - seg[SEG_P0 + 1, b],
                           seg[SEG_P0 + 2, a] - seg[SEG_P0 + 2, b],
                           seg[SEG_D, a], seg[SEG_D + 1, a], seg[SEG_D + 2, a], seg[SEG_D, b], seg[SEG_D + 1, b],
                           seg[SEG_D + 2, b], seg[SEG_LEN2, a], seg[SEG_LEN2, b], seg[SEG_INV_LEN2, a],
                           seg[SEG_INV_LEN2, b])


def plan_rows(sp_a: np.ndarray, sp_b: np.ndarray, n_round: int) -> tuple[np.ndarray, ...]:
    """Rows of the round shape pairs ``k < n_round`` for :func:`round_rows` (see the module notes).

    Returns ``(row_a, row_b0, row_len, row_off (G,), row_index (n_round,))``, uint64.
    """
    by_a: dict[int, list[int]] = {}
    for k in range(n_round):
        by_a.setdefault(int(sp_a[k]), []).append(int(sp_b[k]))
    runs: list[tuple[int, int, int]] = []  # (a, b0, b_last)
    for a, bs in by_a.items():
        bs = sorted(set(bs))
        start = end = bs[0]
        for b in bs[1:]:
            if b - end > ROW_GAP:
                runs.append((a, start, end))
                start = b
            end = b
        runs.append((a, start, end))
    row_a, row_b0, row_len, row_off = [], [], [], []
    where: dict[tuple[int, int], int] = {}
    offset = 0
    for a, b0, last in runs:
        n = -(-(last - b0 + 1) // ROW_PAD) * ROW_PAD
        row_a.append(a)
        row_b0.append(b0)
        row_len.append(n)
        row_off.append(offset)
        for b in range(b0, last + 1):
            where[(a, b)] = offset + b - b0
        offset += n
    index = [where[(int(sp_a[k]), int(sp_b[k]))] for k in range(n_round)]
    return tuple(np.array(x, dtype=np.uint64) for x in (row_a, row_b0, row_len, row_off, index))


@nb.njit(cache=True, error_model="numpy", fastmath=_ROUND_FLAGS, **NO_REFCOUNT)
def round_rows(seg, rows, buf):
    """Signed distances of the round pairs by rows: ``buf[row_off[g] + j]`` is the pair
    (``row_a[g]``, ``row_b0[g] + j``), ``j < row_len[g]``. The inner loop is SIMD-vectorised."""
    for g in range(rows.a.shape[0]):
        a = rows.a[g]
        b0 = rows.b0[g]
        o = rows.offset[g]
        ax, ay, az = seg[SEG_P0, a], seg[SEG_P0 + 1, a], seg[SEG_P0 + 2, a]
        ux, uy, uz = seg[SEG_D, a], seg[SEG_D + 1, a], seg[SEG_D + 2, a]
        ra, la, ila = seg[SEG_R_OUTER, a], seg[SEG_LEN2, a], seg[SEG_INV_LEN2, a]
        for j in range(rows.length[g]):
            b = b0 + _U(j)
            buf[o + _U(j)] = _round_distance(ax - seg[SEG_P0, b], ay - seg[SEG_P0 + 1, b], az - seg[SEG_P0 + 2, b],
                                             ux, uy, uz, seg[SEG_D, b], seg[SEG_D + 1, b], seg[SEG_D + 2, b], la,
                                             seg[SEG_LEN2, b], ila, seg[SEG_INV_LEN2, b]) - (ra + seg[SEG_R_OUTER, b])


@nb.njit(cache=True, error_model="numpy", fastmath=_ROUND_FLAGS, **NO_REFCOUNT)
def round_block(seg, sp_a, sp_b, static, k0, k1, gather, dist):
    """Signed distances ``dist[k]`` of round shape pairs ``k0 <= k < k1``.

    The pairs' world data (p_a − p_b, d_a, d_b) are first gathered into ``gather (9, K)``
    (structure of arrays) so that the distance loop is SIMD-vectorised; what does not move with
    the configuration is read from ``static (5, K)``: r_a + r_b, |d_a|², |d_b|² and their inverses.
    """
    for k in range(k0, k1):
        a = sp_a[k]
        b = sp_b[k]
        for c in range(3):
            gather[GATHER_R + c, k] = seg[SEG_P0 + c, a] - seg[SEG_P0 + c, b]
            gather[GATHER_DA + c, k] = seg[SEG_D + c, a]
            gather[GATHER_DB + c, k] = seg[SEG_D + c, b]
    for k in range(k0, k1):
        dist[k] = _round_distance(gather[GATHER_R, k], gather[GATHER_R + 1, k], gather[GATHER_R + 2, k],
                                  gather[GATHER_DA, k], gather[GATHER_DA + 1, k], gather[GATHER_DA + 2, k],
                                  gather[GATHER_DB, k], gather[GATHER_DB + 1, k], gather[GATHER_DB + 2, k],
                                  static[STATIC_LEN2_A, k], static[STATIC_LEN2_B, k], static[STATIC_INV_A, k],
                                  static[STATIC_INV_B, k]) - static[STATIC_R_OUTER, k]


@nb.njit(cache=True, inline="always")
def _placement(oMi, j):
    """The 12 floats of joint placement ``oMi[j]`` (``[R row-major, t]``), all loaded before the caller
    stores anything: a store to a float64 array may alias ``oMi`` for the compiler, which would
    otherwise reload them after every store (measured: world segments 2.5× slower)."""
    return (oMi[j, 0], oMi[j, 1], oMi[j, 2], oMi[j, 3], oMi[j, 4], oMi[j, 5], oMi[j, 6], oMi[j, 7], oMi[j, 8],
            oMi[j, 9], oMi[j, 10], oMi[j, 11])


@nb.njit(cache=True, inline="always")
def world_shape(s0, oMi, shape_joint, shape_local, world):
    """World packed params ``world[s0]`` of shape ``s0`` from its joint's placement."""
    j = shape_joint[s0]
    if j < 0:
        for k in range(PACKED_SIZE):
            world[s0, k] = shape_local[s0, k]
        return
    m0, m1, m2, m3, m4, m5, m6, m7, m8, t0, t1, t2 = _placement(oMi, _U(j))
    s = _U(s0)
    x, y, z = shape_local[s, P_CENTER], shape_local[s, P_CENTER + 1], shape_local[s, P_CENTER + 2]
    r0, r1, r2 = shape_local[s, P_ROT], shape_local[s, P_ROT + 1], shape_local[s, P_ROT + 2]
    r3, r4, r5 = shape_local[s, P_ROT + 3], shape_local[s, P_ROT + 4], shape_local[s, P_ROT + 5]
    r6, r7, r8 = shape_local[s, P_ROT + 6], shape_local[s, P_ROT + 7], shape_local[s, P_ROT + 8]
    ea, eb, ec, eh = shape_local[s, P_A], shape_local[s, P_B], shape_local[s, P_C], shape_local[s, P_HALF]
    world[s, P_CENTER] = t0 + m0 * x + m1 * y + m2 * z
    world[s, P_CENTER + 1] = t1 + m3 * x + m4 * y + m5 * z
    world[s, P_CENTER + 2] = t2 + m6 * x + m7 * y + m8 * z
    world[s, P_ROT] = m0 * r0 + m1 * r3 + m2 * r6
    world[s, P_ROT + 1] = m0 * r1 + m1 * r4 + m2 * r7
    world[s, P_ROT + 2] = m0 * r2 + m1 * r5 + m2 * r8
    world[s, P_ROT + 3] = m3 * r0 + m4 * r3 + m5 * r6
    world[s, P_ROT + 4] = m3 * r1 + m4 * r4 + m5 * r7
    world[s, P_ROT + 5] = m3 * r2 + m4 * r5 + m5 * r8
    world[s, P_ROT + 6] = m6 * r0 + m7 * r3 + m8 * r6
    world[s, P_ROT + 7] = m6 * r1 + m7 * r4 + m8 * r7
    world[s, P_ROT + 8] = m6 * r2 + m7 * r5 + m8 * r8
    world[s, P_A], world[s, P_B], world[s, P_C], world[s, P_HALF] = ea, eb, ec, eh  # unchanged


@nb.njit(cache=True, inline="always")
def world_segment(s0, oMi, shape_joint, seg_local, seg):
    """World segment column ``seg[0:6, s0]`` of shape ``s0`` from its joint's placement (the body of
    :func:`world_shapes`)."""
    j = shape_joint[s0]
    if j < 0:
        for k in range(SEG_MOVING):
            seg[k, s0] = seg_local[s0, k]
        return
    m0, m1, m2, m3, m4, m5, m6, m7, m8, t0, t1, t2 = _placement(oMi, _U(j))
    s = _U(s0)
    x, y, z = seg_local[s, SEG_P0], seg_local[s, SEG_P0 + 1], seg_local[s, SEG_P0 + 2]
    u, v, w = seg_local[s, SEG_D], seg_local[s, SEG_D + 1], seg_local[s, SEG_D + 2]
    seg[SEG_P0, s] = t0 + m0 * x + m1 * y + m2 * z
    seg[SEG_P0 + 1, s] = t1 + m3 * x + m4 * y + m5 * z
    seg[SEG_P0 + 2, s] = t2 + m6 * x + m7 * y + m8 * z
    seg[SEG_D, s] = m0 * u + m1 * v + m2 * w
    seg[SEG_D + 1, s] = m3 * u + m4 * v + m5 * w
    seg[SEG_D + 2, s] = m6 * u + m7 * v + m8 * w


@nb.njit(cache=True, **NO_REFCOUNT)
def world_shapes(oMi, shape_joint, shape_local, seg_local, need_world, world, seg, lazy=False, select=None,
                 want=True):
    """World segment columns ``seg[0:6, s]`` of every shape (rows 6–9 do not move and are set by
    :func:`_scratch`) and world packed params of those that need them (none with ``lazy``: the
    caller computes them with :func:`world_shape` when a pair needs them). With ``select`` (S,)
    bool, only the shapes with ``select[s] == want`` (an empty ``select``: every shape)."""
    for s in range(shape_joint.shape[0]):
        if select is not None:
            if select.shape[0] > 0 and select[s] != want:
                continue
        world_segment(s, oMi, shape_joint, seg_local, seg)
        if need_world[s] and not lazy:
            world_shape(s, oMi, shape_joint, shape_local, world)


@nb.njit(cache=True, inline="always")
def _pose(q, i, kin, shapes, oMi, world, seg, lazy=False):
    every = shapes.need_world[:0]  # an empty selection (every joint, every shape), typed as in config_in_collision:
    # one compiled specialisation of joint_placements_one and world_shapes serves both
    joint_placements_one(q, i, kin.parent, kin.code, kin.idx_q, kin.placement, kin.axis, oMi, every,
                         bool(True))  # noqa: UP018
    world_shapes(oMi, shapes.joint, shapes.local, shapes.segment, shapes.need_world, world, seg, bool(lazy), every,
                 bool(True))  # noqa: UP018


@nb.njit(cache=True, error_model="numpy", **REFCOUNT)  # (reference counting on: EPA allocates)
def _general_value(kind_a, world_a, kind_b, world_b, bound):
    """:func:`~elcaps.geometry.narrowphase.kernels.general_value_bounded`, out of line, so that its
    callers can run without numba's reference counting (see the module notes)."""
    return general_value_bounded(kind_a, world_a, kind_b, world_b, bound)


@nb.njit(cache=True, error_model="numpy", **NO_REFCOUNT)
def config_distances(q, i, kin, shapes, sp, rows, direct, cutoff, use_cutoff, scratch, out):
    """Link-pair signed distances ``out[i] (P,)`` for configuration ``q[i]`` (q: (N, nq)).

    Round pairs by rows (:func:`round_rows`). ``direct``: the round shape pairs are exactly the
    link pairs, in order (one shape per link), so their distances are copied straight to ``out[i]``.
    With ``use_cutoff``, ``out = min(distance, cutoff)``. The general shape pairs of a link pair
    are computed closest outer capsules first, and a shape pair is not computed when its outer
    capsules are farther apart than ``cutoff`` or than the link pair's minimum so far (nor is its
    exact distance when a cheaper lower bound already exceeds them: ``general_value_bounded``).
    The result is the exact minimum whatever the order, so it does not depend on it.
    """
    world, seg, rowbuf = scratch.world, scratch.seg, scratch.buffer
    _pose(q, i, kin, shapes, scratch.oMi, world, seg)
    shape_kind = shapes.kind
    sp_a, sp_b, sp_pair = sp.a, sp.b, sp.pair
    row_index = rows.pair_slot
    n_round = row_index.shape[0]
    round_rows(seg, rows, rowbuf)
    if direct:
        for k in range(n_round):
            out[i, k] = rowbuf[row_index[k]]
    else:
        for p in range(out.shape[1]):
            out[i, p] = np.inf
        for k in range(n_round):  # (a min, not a branch: which shape pair is closest is a coin toss)
            p = sp_pair[k]
            out[i, p] = min(out[i, p], rowbuf[row_index[k]])
    lower = rowbuf  # (the round pairs' values are in out[i] by now)
    k1 = n_round
    while k1 < sp_a.shape[0]:  # general shape pairs, one link pair (a contiguous run) at a time
        k0 = k1
        p = sp_pair[k0]
        while k1 < sp_a.shape[0] and sp_pair[k1] == p:
            a = sp_a[k1]
            b = sp_b[k1]
            lower[k1] = segment_distance(seg, a, b) - seg[SEG_R_OUTER, a] - seg[SEG_R_OUTER, b]  # outer capsules
            k1 += 1
        best = out[i, p]
        while True:  # best first: the shape pair whose outer capsules are closest
            kb = -1
            m = np.inf
            for k in range(k0, k1):
                if lower[k] < m:
                    m = lower[k]
                    kb = k
            bound = min(best, cutoff) if use_cutoff else best
            if kb < 0 or m > bound:
                break  # no other shape pair can lower this pair's minimum, or beyond the cutoff
            lower[kb] = np.inf
            a = sp_a[kb]
            b = sp_b[kb]
            d = _general_value(shape_kind[a], world[a], shape_kind[b], world[b], bound)
            if d < best:
                best = d
        out[i, p] = best
    if use_cutoff:
        for p in range(out.shape[1]):
            if out[i, p] > cutoff:
                out[i, p] = cutoff


BLOCK = 64  # round pairs tested between two early-stop checks
ONE_PASS_SHARE = 0.75  # first pairs' share of the joints from which in_collision poses all at once
BALL_PASS = 16  # general pairs from which _general_overlap tests their bounding balls in a loop of their own
BALL_BLOCK = 256  # general pairs per such loop


@nb.njit(cache=True, fastmath=_ROUND_FLAGS, **NO_REFCOUNT)
def ball_centres(seg, ns, mid):
    """Rows 0–2 of ``mid``: the centres of the ``ns`` shapes' bounding balls, their axis segments' midpoints."""
    for s in range(ns):
        mid[0, s] = seg[SEG_P0, s] + 0.5 * seg[SEG_D, s]
        mid[1, s] = seg[SEG_P0 + 1, s] + 0.5 * seg[SEG_D + 1, s]
        mid[2, s] = seg[SEG_P0 + 2, s] + 0.5 * seg[SEG_D + 2, s]


@nb.njit(cache=True, fastmath=_ROUND_FLAGS, **NO_REFCOUNT)
def ball_gaps(sp_a, sp_b, balls, k0, k1, mid, gap):
    """``gap[k] = |c_a - c_b|² - balls[k]²`` for the general pairs ``k0 <= k < k1`` (≥ 0: their bounding
    balls are apart), ``c`` the balls' centres (:func:`ball_centres`). A loop of its own with unsigned
    indices (no wraparound), so that it vectorises: about 4× faster than the test inside the pair loop
    (Talos's shipped model, 6,702 pairs). The balls are grown by a relative 1e-12 (``plan``), far beyond
    the rounding of the centres."""
    m0, m1, m2 = mid[0], mid[1], mid[2]
    for k in range(_U(k0), _U(k1)):
        a = _U(sp_a[k])
        b = _U(sp_b[k])
        dx = m0[a] - m0[b]
        dy = m1[a] - m1[b]
        dz = m2[a] - m2[b]
        gap[k] = dx * dx + dy * dy + dz * dz - balls[k] * balls[k]


FIRST_ROUND = 4  # round pairs tested first, before the poses of the other joints and shapes
FIRST_GENERAL = 2  # general pairs tested first, likewise


@nb.njit(cache=True, error_model="numpy", **NO_REFCOUNT)  # (not inlined: one compiled copy serves both calls)
def _general_overlap(k0, k1, oMi, shapes, sp, seg, world, done, gather, gap):
    """Whether some general shape pair ``k0 <= k < k1`` overlaps (cheapest test first: the bounding balls
    about the axis segments' midpoints, the outer and inner capsules, a separating plane or an interior
    point (:func:`elcaps.check.certificates.cheap_verdict`), then ``overlap_fast``); computes
    shapes' world params lazily (``done[s]``). More than :data:`BALL_PASS` pairs: their balls by blocks
    of :data:`BALL_BLOCK`, in the vectorised :func:`ball_gaps` (``gather`` and ``gap (≥ k1,)`` its work
    arrays), so that an early overlap does not pay for the whole pass."""
    balls = sp.static[STATIC_BALLS]
    many = k1 - k0 > BALL_PASS and gap.shape[0] >= k1
    if many:
        ball_centres(seg, shapes.joint.shape[0], gather)
    for k in range(k0, k1):
        a = sp.a[k]
        b = sp.b[k]
        if many:
            if (k - k0) % BALL_BLOCK == 0:  # the next block's balls
                ball_gaps(sp.a, sp.b, balls, k, min(k + BALL_BLOCK, k1), gather, gap)
            if gap[k] >= 0.0:
                continue  # bounding balls apart
        else:
            dx = seg[SEG_P0, a] + 0.5 * seg[SEG_D, a] - seg[SEG_P0, b] - 0.5 * seg[SEG_D, b]
            dy = seg[SEG_P0 + 1, a] + 0.5 * seg[SEG_D + 1, a] - seg[SEG_P0 + 1, b] - 0.5 * seg[SEG_D + 1, b]
            dz = seg[SEG_P0 + 2, a] + 0.5 * seg[SEG_D + 2, a] - seg[SEG_P0 + 2, b] - 0.5 * seg[SEG_D + 2, b]
            if dx * dx + dy * dy + dz * dz >= balls[k] * balls[k]:
                continue  # bounding balls apart
        if _general_pair_overlap(a, b, oMi, shapes.joint, shapes.local, shapes.kind, seg, world, done):
            return True
    return False


@nb.njit(cache=True, error_model="numpy", **REFCOUNT)  # (reference counting on: EPA allocates)
def _overlap_exact(kind_a, world_a, kind_b, world_b):
    """:func:`~elcaps.geometry.narrowphase.kernels.overlap_fast`, out of line, so that its callers can
    run without numba's reference counting (see the module notes)."""
    return overlap_fast(kind_a, world_a, kind_b, world_b)


@nb.njit(cache=True, error_model="numpy", **NO_REFCOUNT)  # (not inlined: one compiled copy serves every caller)
def _general_pair_overlap(a, b, oMi, shape_joint, shape_local, shape_kind, seg, world, done):
    """Whether general shapes ``a``, ``b`` overlap, once their bounding balls are known to meet: the outer and
    inner capsules (:func:`capsules_verdict`), a separating plane or an interior point
    (:func:`elcaps.check.certificates.cheap_verdict`), then ``overlap_fast``; world params lazily (``done``)."""
    by_capsules = capsules_verdict(seg, a, b, 0.0)
    if by_capsules != UNDECIDED:
        return by_capsules == OVERLAP
    world_pair(a, b, oMi, shape_joint, shape_local, world, done)
    verdict = cheap_verdict(seg, a, b, world[a], world[b])
    if verdict != UNDECIDED:
        return verdict == OVERLAP
    return _overlap_exact(shape_kind[a], world[a], shape_kind[b], world[b])


@nb.njit(cache=True, inline="always")
def capsules_verdict(seg, a, b, cutoff):
    """Shapes ``a``, ``b`` by their outer and inner capsules against ``cutoff`` (0: overlap): ``OVERLAP``
    when the inner ones are closer than it, ``APART`` when the outer ones are not, else
    ``UNDECIDED`` (the codes of :func:`~elcaps.check.certificates.cheap_verdict`)."""
    axis = segment_distance(seg, a, b)
    if axis - seg[SEG_R_OUTER, a] - seg[SEG_R_OUTER, b] >= cutoff:
        return APART
    if axis - seg[SEG_R_INNER, a] - seg[SEG_R_INNER, b] < cutoff:
        return OVERLAP
    return UNDECIDED


@nb.njit(cache=True, inline="always")
def world_pair(a, b, oMi, shape_joint, shape_local, world, done):
    """World params of shapes ``a`` and ``b`` (:func:`world_shape`), each unless ``done`` marks it."""
    if done[a] == 0.0:
        world_shape(a, oMi, shape_joint, shape_local, world)
        done[a] = 1.0
    if done[b] == 0.0:
        world_shape(b, oMi, shape_joint, shape_local, world)
        done[b] = 1.0


@nb.njit(cache=True, error_model="numpy", **NO_REFCOUNT)
def config_in_collision_paper(q, i, kin, shapes, sp, scratch):
    """``method="paper"``: whether some shape pair collides at ``q[i]`` by the paper's test
    (:func:`~elcaps.geometry.narrowphase.kernels.paper_collide`), in the order of ``sp``, stopping
    at the first. A kernel of its own, so that the exact method never compiles the paper's tests."""
    world = scratch.world
    _pose(q, i, kin, shapes, scratch.oMi, world, scratch.seg)
    for k in range(sp.a.shape[0]):
        a = sp.a[k]
        b = sp.b[k]
        hit, _d = paper_collide(shapes.kind[a], world[a], shapes.kind[b], world[b])
        if hit:
            return True
    return False


@nb.njit(cache=True, error_model="numpy", **NO_REFCOUNT)  # (not inlined: one compiled copy of the kinematics)
def _pose_lead(q, i, parent, code, idx_q, placement, axis, shape_joint, seg_local, sp_a, sp_b, lead, oMi, seg):
    """The lead pair's two world segments at ``q[i]`` in the frame of its root joint (``lead``:
    ``FirstPoses.lead``): only the joints below the root on the way to its two shapes."""
    root, k = lead[1], lead[2]
    if root >= 0:
        for c in range(12):
            oMi[root, c] = 0.0
        oMi[root, 0] = oMi[root, 4] = oMi[root, 8] = 1.0
    for t in range(lead[3]):  # the lead joints, parents first
        joint_placement(q, i, lead[4 + t], parent, code, idx_q, placement, axis, oMi)
    world_segment(sp_a[k], oMi, shape_joint, seg_local, seg)
    world_segment(sp_b[k], oMi, shape_joint, seg_local, seg)


@nb.njit(cache=True, error_model="numpy", inline="always")
def lead_round_overlap(q, i, parent, code, idx_q, placement, axis, shape_joint, seg_local, sp_a, sp_b, static, lead,
                       oMi, seg):
    """Whether the lead pair, a round one (``lead[2] < n_round``), overlaps at ``q[i]`` (:func:`_pose_lead`,
    then its axis segments' distance against the radii: :func:`round_block`'s arithmetic for one pair,
    without its gather, 0.07 µs a configuration on the Talos capsule fit), on the arrays themselves rather
    than the named tuples that hold them (with numba's reference counting on, a kernel that unpacked the
    tuples paid for it on every call, more than this test costs: 0.15 against 0.29 µs a configuration on
    the Talos capsule fit, one thread; the module notes)."""
    _pose_lead(q, i, parent, code, idx_q, placement, axis, shape_joint, seg_local, sp_a, sp_b, lead, oMi, seg)
    k = lead[2]
    return segment_distance(seg, sp_a[k], sp_b[k]) - static[STATIC_R_OUTER, k] < 0.0


@nb.njit(cache=True, error_model="numpy", **NO_REFCOUNT)  # (not inlined; no reference counting: module notes)
def lead_general_overlap(q, i, parent, code, idx_q, placement, axis, shape_joint, seg_local, shape_local, shape_kind,
                         sp_a, sp_b, balls, lead, oMi, seg, world, done):
    """Whether the lead pair, a general one (``lead[2] >= n_round``), overlaps at ``q[i]``: the tests of
    :func:`_general_overlap` for that one pair, posed by :func:`_pose_lead`, on the arrays themselves (as
    :func:`lead_round_overlap`). ``balls``: ``sp.static[STATIC_BALLS]``. Its shapes' world params are
    computed in the root's frame and marked not done again."""
    _pose_lead(q, i, parent, code, idx_q, placement, axis, shape_joint, seg_local, sp_a, sp_b, lead, oMi, seg)
    k = lead[2]
    a, b = sp_a[k], sp_b[k]
    dx = seg[SEG_P0, a] + 0.5 * seg[SEG_D, a] - seg[SEG_P0, b] - 0.5 * seg[SEG_D, b]
    dy = seg[SEG_P0 + 1, a] + 0.5 * seg[SEG_D + 1, a] - seg[SEG_P0 + 1, b] - 0.5 * seg[SEG_D + 1, b]
    dz = seg[SEG_P0 + 2, a] + 0.5 * seg[SEG_D + 2, a] - seg[SEG_P0 + 2, b] - 0.5 * seg[SEG_D + 2, b]
    if dx * dx + dy * dy + dz * dz >= balls[k] * balls[k]:
        return False  # bounding balls apart
    done[a] = 0.0
    done[b] = 0.0
    hit = _general_pair_overlap(a, b, oMi, shape_joint, shape_local, shape_kind, seg, world, done)
    done[a] = 0.0  # (in the root's frame)
    done[b] = 0.0
    return hit


@nb.njit(cache=True, error_model="numpy", inline="always")
def _lead_overlap(q, i, kin, shapes, sp, n_round, first, scratch):
    """Whether the lead pair (``first.lead``) overlaps at ``q[i]``, posed in the frame of its root joint
    (:func:`_pose_lead`). A signed distance does not depend on the frame; the placements written here
    are overwritten by the caller's world poses (the first joints contain the lead joints and the
    root), and the caller marks every shape's world params not done after it."""
    oMi, world, seg, done = scratch.oMi, scratch.world, scratch.seg, scratch.done
    lead = first.lead
    k = lead[2]
    if k < n_round:
        return lead_round_overlap(q, i, kin.parent, kin.code, kin.idx_q, kin.placement, kin.axis, shapes.joint,
                                  shapes.segment, sp.a, sp.b, sp.static, lead, oMi, seg)
    return lead_general_overlap(q, i, kin.parent, kin.code, kin.idx_q, kin.placement, kin.axis, shapes.joint,
                                shapes.segment, shapes.local, shapes.kind, sp.a, sp.b, sp.static[STATIC_BALLS], lead,
                                oMi, seg, world, done)


@nb.njit(cache=True, error_model="numpy", **NO_REFCOUNT)
def config_in_collision(q, i, kin, shapes, sp, n_round, first, scratch):
    """Whether some shape pair overlaps (signed distance < 0) at ``q[i]``.

    Stops at the first overlap found. The pairs come in the checker's collision order (a greedy
    cover of sampled configurations: :func:`elcaps.check.order.greedy_cover`). The lead pair goes
    first, posed in its root joint's frame by the caller (:func:`_lead_overlap`; where that poses fewer joints); then
    the first :data:`FIRST_ROUND` round pairs and the first
    :data:`FIRST_GENERAL` general pairs are tested before the poses of the other joints and shapes
    are computed (the rest of the round pairs then go by blocks of :data:`BLOCK`).
    ``first`` (:class:`~elcaps.check.layout.FirstPoses`) marks the joints and shapes those pairs need
    (built once by the checker), so a configuration that collides there costs only their part of
    the kinematics. Where those are most of the joints (empty ``first.joint``, :func:`first_poses`),
    everything is posed at once and every pair tested in one pass. The round-pair distances are those of
    :func:`config_distances`, bit for bit (the lead pair's, in its root's frame, only up to rounding:
    it can add an overlap by a few ulps, the world-frame test that follows never misses one).
    The caller has tested the lead pair already (:func:`in_collision_range`, the packed single call). A
    round lead pair is tested again here, in the world frame (a few nanoseconds, and verdicts bit for bit
    those of the distances); a general one is not: its verdict in its root's frame stands (the costliest
    test of a configuration it leaves clear: on the Talos auto fit, whose lead pair is clear in 10 % of
    random configurations, its ``overlap_fast`` alone takes 0.39 µs there (0.67 µs before Newton's
    ``apart_only``), against 0.19 µs where it overlaps). The two frames' verdicts differ only where the signed
    distance is within rounding of 0 (about 1e-16 m), far inside the nanometre every fitted shape is
    grown by (:data:`elcaps.fitting.fit.ROUNDING_MARGIN`).
    """
    oMi, world, seg, gather, rdist, done = (scratch.oMi, scratch.world, scratch.seg, scratch.gather, scratch.buffer,
                                            scratch.done)
    sp_a, sp_b, static = sp.a, sp.b, sp.static
    g0 = n_round + 1 if first.lead[0] != 0 and first.lead[2] >= n_round else n_round  # (general lead: done)
    for s in range(shapes.joint.shape[0]):
        done[s] = 0.0  # world params of general shapes: computed when a pair needs them
    if first.joint.shape[0] == 0:  # one pass: every joint and shape, then every pair
        _pose(q, i, kin, shapes, oMi, world, seg, True)
        if _round_overlap(seg, sp_a, sp_b, static, 0, n_round, gather, rdist):
            return True
        return g0 < sp_a.shape[0] and _general_overlap(g0, sp_a.shape[0], oMi, shapes, sp, seg, world, done, gather,
                                                       rdist)
    # (bool(...), int(...): flags and indices typed as values, not literals, so that one compiled
    # specialisation of each callee serves both phases)
    joint_placements_one(q, i, kin.parent, kin.code, kin.idx_q, kin.placement, kin.axis, oMi, first.joint,
                         bool(True))  # noqa: UP018
    world_shapes(oMi, shapes.joint, shapes.local, shapes.segment, shapes.need_world, world, seg, bool(True),  # noqa: UP018
                 first.shape, bool(True))  # noqa: UP018
    k1 = min(FIRST_ROUND, n_round)
    round_block(seg, sp_a, sp_b, static, int(0), k1, gather, rdist)  # noqa: RUF046, UP018
    for k in range(k1):
        if rdist[k] < 0.0:
            return True
    g1 = min(n_round + FIRST_GENERAL, sp_a.shape[0])  # (the general pairs ``first`` poses for)
    if g1 > g0 and _general_overlap(g0, g1, oMi, shapes, sp, seg, world, done, gather, rdist):
        return True
    joint_placements_one(q, i, kin.parent, kin.code, kin.idx_q, kin.placement, kin.axis, oMi, first.joint,
                         bool(False))  # noqa: UP018
    world_shapes(oMi, shapes.joint, shapes.local, shapes.segment, shapes.need_world, world, seg, bool(True),  # noqa: UP018
                 first.shape, bool(False))  # noqa: UP018
    if _round_overlap(seg, sp_a, sp_b, static, k1, n_round, gather, rdist):
        return True
    return g1 < sp_a.shape[0] and _general_overlap(g1, sp_a.shape[0], oMi, shapes, sp, seg, world, done, gather,
                                                  rdist)


@nb.njit(cache=True, inline="always")
def _round_overlap(seg, sp_a, sp_b, static, k0, k1, gather, rdist):
    """Whether some round pair ``k0 <= k < k1`` overlaps, by blocks of :data:`BLOCK` (one call when they fit
    in one: measured 0.25 µs a configuration faster on panda than the loop)."""
    if k1 - k0 <= BLOCK:
        round_block(seg, sp_a, sp_b, static, k0, k1, gather, rdist)
        for k in range(k0, k1):
            if rdist[k] < 0.0:
                return True
        return False
    for b0 in range(k0, k1, BLOCK):
        b1 = min(b0 + BLOCK, k1)
        round_block(seg, sp_a, sp_b, static, b0, b1, gather, rdist)
        for k in range(b0, b1):
            if rdist[k] < 0.0:
                return True
    return False


def first_poses(kin_parent: np.ndarray, shape_joint: np.ndarray, sp_a: np.ndarray, sp_b: np.ndarray,
                n_round: int, lead: int = 0) -> tuple[np.ndarray, ...]:
    """The fields of :class:`~elcaps.check.layout.FirstPoses`: ``first_joint (J,)``, ``first_shape (S,)``
    bool, the joints (with their ancestors) and shapes of the first :data:`FIRST_ROUND` round pairs and
    :data:`FIRST_GENERAL` general pairs of :func:`config_in_collision`'s order, or both empty (one pass)
    where those are at least :data:`ONE_PASS_SHARE` of the joints: splitting the scan there costs more
    than it saves (panda, 7 of 9 joints: 1.18 µs against 0.87 µs a configuration, one thread); then the
    lead stage for shape pair ``lead`` (one of those): ``[on, root, lead, n, the n lead joints
    ascending]`` int64, on only when it poses fewer joints than the scan's first stage does."""
    first_shape = np.zeros(len(shape_joint), dtype=np.bool_)
    first_joint = np.zeros(len(kin_parent), dtype=np.bool_)
    picks = list(range(min(FIRST_ROUND, n_round))) + list(range(n_round, min(n_round + FIRST_GENERAL, len(sp_a))))
    for k in picks:
        for s in (int(sp_a[k]), int(sp_b[k])):
            first_shape[s] = True
            j = int(shape_joint[s])
            while j >= 0 and not first_joint[j]:
                first_joint[j] = True
                j = int(kin_parent[j])
    n_first = int(first_joint.sum())
    if n_first >= ONE_PASS_SHARE * len(kin_parent):
        first_joint, first_shape = first_joint[:0], first_shape[:0]
        n_first = len(kin_parent)
    if lead not in picks:
        return first_joint, first_shape, np.array([0, -1, 0, 0], dtype=np.int64)

    def chain(s: int) -> list[int]:
        out, j = [], int(shape_joint[s])
        while j >= 0:
            out.append(j)
            j = int(kin_parent[j])
        return out

    chain_a, chain_b = chain(int(sp_a[lead])), chain(int(sp_b[lead]))
    common = set(chain_a) & set(chain_b)
    root = max(common) if common else -1  # (parents come before their children)
    joints = sorted({j for j in chain_a + chain_b if j > root})  # (ascending: parents first)
    on = int(len(joints) < n_first)
    return first_joint, first_shape, np.array([on, root, lead, len(joints), *joints], dtype=np.int64)


@nb.njit(cache=True)
def _scratch(kin, shapes, n_gather, n_buffer):
    """Per-thread work arrays: joint placements, world shapes, world segment columns (their rows
    6–9 set here, padding columns zero), a (9, n_gather) gather (the round pairs of in_collision),
    a buffer of ``n_buffer`` values (distances: the rows' values, then the general pairs' lower
    bounds; in_collision: one per round pair), and per-shape flags (S,)."""
    nj = kin.parent.shape[0]
    seg_local = shapes.segment
    ns = seg_local.shape[0]
    seg = np.zeros((SEG_SIZE, ns + ROW_PAD))
    for s in range(ns):
        for k in range(SEG_MOVING, SEG_SIZE):
            seg[k, s] = seg_local[s, k]
    return Scratch(np.empty((max(nj, 1), 12)), np.zeros((ns, PACKED_SIZE)), seg,
                   np.empty((GATHER_SIZE, max(n_gather, ns, 3))), np.empty(n_buffer), np.zeros(ns))


@nb.njit(cache=True, inline="always")
def _row_buffer_size(rows):
    row_len, row_off = rows.length, rows.offset
    g = row_len.shape[0]
    n = np.int64(0)
    if g > 0:
        n = np.int64(row_off[g - 1]) + np.int64(row_len[g - 1])
    return n


@nb.njit(cache=True, parallel=True)
def distances_batch(q, kin, shapes, sp, rows, direct, cutoff, use_cutoff, out, chunk=CHUNK):
    """``out (N, P)`` link-pair distances for ``q (N, nq)`` (parallel over chunks of ``chunk``
    configurations, see :func:`chunk_size`)."""
    n = q.shape[0]
    for c in nb.prange((n + chunk - 1) // chunk):
        scratch = _scratch(kin, shapes, 0, max(_row_buffer_size(rows), sp.a.shape[0]))
        for k in range(c * chunk, min(n, (c + 1) * chunk)):
            config_distances(q, k, kin, shapes, sp, rows, direct, cutoff, use_cutoff, scratch, out)


@nb.njit(cache=True)
def distances_serial(q, kin, shapes, sp, rows, direct, cutoff, use_cutoff, out):
    """Same as :func:`distances_batch` on the calling thread (small batches, single calls)."""
    scratch = _scratch(kin, shapes, 0, max(_row_buffer_size(rows), sp.a.shape[0]))
    for k in range(q.shape[0]):
        config_distances(q, k, kin, shapes, sp, rows, direct, cutoff, use_cutoff, scratch, out)


@nb.njit(cache=True, error_model="numpy", **NO_REFCOUNT)
def in_collision_range(q, k0, k1, kin, shapes, sp, n_round, first, scratch, out):
    """``out[k]``: :func:`config_in_collision` of ``q[k]`` for ``k0 <= k < k1``. The lead pair is tested
    first by :func:`lead_round_overlap` or :func:`lead_general_overlap` on the arrays unpacked once for
    the whole range, so that a configuration it decides never pays for unpacking the named tuples (with
    reference counting on: 0.15 against 0.57 µs a configuration on the Talos capsule fit, where it
    decides every random configuration)."""
    lead = first.lead
    on = lead[0] != 0
    round_lead = lead[2] < n_round
    parent, code, idx_q, placement, axis = kin.parent, kin.code, kin.idx_q, kin.placement, kin.axis
    shape_joint, seg_local, shape_local, shape_kind = shapes.joint, shapes.segment, shapes.local, shapes.kind
    sp_a, sp_b, static = sp.a, sp.b, sp.static
    balls = static[STATIC_BALLS]
    oMi, world, seg, done = scratch.oMi, scratch.world, scratch.seg, scratch.done
    for k in range(k0, k1):
        if not on:
            hit = False
        elif round_lead:
            hit = lead_round_overlap(q, k, parent, code, idx_q, placement, axis, shape_joint, seg_local, sp_a, sp_b,
                                     static, lead, oMi, seg)
        else:
            hit = lead_general_overlap(q, k, parent, code, idx_q, placement, axis, shape_joint, seg_local,
                                       shape_local, shape_kind, sp_a, sp_b, balls, lead, oMi, seg, world, done)
        out[k] = hit or config_in_collision(q, k, kin, shapes, sp, n_round, first, scratch)


@nb.njit(cache=True, parallel=True)
def _in_collision_batch(q, kin, shapes, sp, n_round, first, out, chunk):
    n = q.shape[0]
    for c in nb.prange((n + chunk - 1) // chunk):
        scratch = _scratch(kin, shapes, n_round, max(n_round, sp.a.shape[0]))
        in_collision_range(q, c * chunk, min(n, (c + 1) * chunk), kin, shapes, sp, n_round, first, scratch, out)


@nb.njit(cache=True, parallel=True)
def _in_collision_batch_paper(q, kin, shapes, sp, out, chunk):
    n = q.shape[0]
    for c in nb.prange((n + chunk - 1) // chunk):
        scratch = _scratch(kin, shapes, 0, 0)
        for k in range(c * chunk, min(n, (c + 1) * chunk)):
            out[k] = config_in_collision_paper(q, k, kin, shapes, sp, scratch)


def in_collision_batch(q: np.ndarray, kin: tuple, shapes: tuple, sp: tuple, n_round: int, paper: bool,
                       first: tuple, out: np.ndarray, chunk: int = CHUNK) -> None:
    """``out (N,)`` bools for ``q (N, nq)`` (parallel over chunks of ``chunk`` configurations).
    ``paper``: the paper's tests (a kernel of its own, compiled only when used)."""
    if paper:
        _in_collision_batch_paper(q, kin, shapes, sp, out, chunk)
    else:
        _in_collision_batch(q, kin, shapes, sp, n_round, first, out, chunk)


@nb.njit(cache=True)
def witnesses(q, kin, shapes, sp, n_pairs, dist, best_a, best_b, wa, wb, normal):
    """For one configuration: per link pair the closest shape pair, its witness points and normal.

    Writes ``dist (P,)``, ``best_a, best_b (P,)`` shape indices, ``wa, wb, normal (P, 3)`` (world
    frame, unit normal from A to B).
    """
    scratch = _scratch(kin, shapes, 0, 0)
    oMi, world, seg = scratch.oMi, scratch.world, scratch.seg
    shape_kind = shapes.kind
    need = np.ones(shapes.joint.shape[0], dtype=np.bool_)
    # (values, not literals, and an empty selection: the specialisations of _pose)
    joint_placements_one(q.reshape(1, -1), int(0), kin.parent, kin.code, kin.idx_q, kin.placement, kin.axis,  # noqa: RUF046, UP018
                         oMi, need[:0], bool(True))  # noqa: UP018
    world_shapes(oMi, shapes.joint, shapes.local, shapes.segment, need, world, seg, bool(False), need[:0],  # noqa: UP018
                 bool(True))  # noqa: UP018
    sp_a, sp_b, sp_pair = sp.a, sp.b, sp.pair
    ta = np.empty(3)
    tb = np.empty(3)
    tn = np.empty(3)
    for p in range(n_pairs):
        dist[p] = np.inf
    for k in range(sp_a.shape[0]):
        a = sp_a[k]
        b = sp_b[k]
        p = sp_pair[k]
        d = signed_distance(shape_kind[a], world[a], shape_kind[b], world[b], ta, tb, tn)
        if d < dist[p]:
            dist[p] = d
            best_a[p] = a
            best_b[p] = b
            wa[p] = ta
            wb[p] = tb
            normal[p] = tn
