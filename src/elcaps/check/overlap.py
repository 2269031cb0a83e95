"""The filter pass of the exact tier: which active link pairs have overlapping shapes (compiled).

Per configuration, ``flags[i, p]`` is True when some shape pair of link pair ``p`` has a signed
distance below ``cutoff`` (``cutoff = 0``: the shapes overlap). No distance is computed where a
cheaper test decides:

- round pairs (sphere / capsule against sphere / capsule): the axis-segment distance minus the
  radii, the checker's own kernel (:func:`elcaps.check.kernels.round_block`), all pairs at once;
- general pairs (with an ellipsoid or elliptical capsule): outer capsules apart by more than the
  cutoff ⇒ not flagged; inner capsules within it ⇒ flagged; otherwise, with ``cutoff = 0``, the
  boolean narrow phase ``overlap_fast`` (GJK with early exit), else ``general_value_bounded``
  against the cutoff.

A link pair already flagged skips its remaining shape pairs. With ``cutoff = 0`` the flags are
``Checker.distances(Q) < 0`` (round pairs: the same operations; general pairs: the boolean narrow
phase, which agrees with the distance's sign; tested), at a fraction of the cost.
Because the shapes contain the links' collision geometry, a pair that is not flagged is apart on
the meshes and on their convex hulls: the flags are a certified filter for the exact tier.
"""

from __future__ import annotations

from typing import Any, NamedTuple, cast

import numba as nb
import numpy as np

from ..geometry.narrowphase.kernels import general_value_bounded
from ..robot.kinematics import joint_placements_one
from .certificates import OVERLAP, UNDECIDED, ball_buffer, balls_apart, pose_balls
from .exact.kernels import hull_pair_near, placement_buffer
from .hulls_packed import pack_hulls, unpack
from .kernels import (
    CHUNK,
    _general_pair_overlap,
    _pose,
    _scratch,
    capsules_verdict,
    round_block,
    segment_distance,
    world_pair,
)
from .layout import SEG_R_OUTER, KinArrays, Scratch, ShapePairs
from .packed import OK, check_rows


@nb.njit(cache=True, inline="always", error_model="numpy")
def _shape_pair_close(k, a, b, n_round, shape_kind, shape_joint, shape_local, oMi, world, seg, done, ball) -> bool:
    """Whether shape pair ``k`` (shapes ``a``, ``b``) overlaps (the test of :func:`config_flags`, cutoff 0):
    round pairs by their axis segments, general ones by the checker's per-pair test
    (:func:`elcaps.check.kernels._general_pair_overlap`)."""
    if balls_apart(ball, a, b, 0.0):
        return False
    if k < n_round:  # round shapes: exact
        return segment_distance(seg, a, b) - seg[SEG_R_OUTER, a] - seg[SEG_R_OUTER, b] < 0.0
    return _general_pair_overlap(a, b, oMi, shape_joint, shape_local, shape_kind, seg, world, done)


@nb.njit(cache=True, inline="always")
def _hull_placements(q, i, hull_kin, shared_kin, oMi, hMi):
    """The hulls' joint placements ``hMi`` at ``q[i]``: a copy of the shapes' ``oMi`` when both use the same
    kinematics (``shared_kin``), else computed."""
    if shared_kin:
        for j in range(hull_kin.parent.shape[0]):
            for e in range(12):
                hMi[j, e] = oMi[j, e]
    else:
        joint_placements_one(q, i, hull_kin.parent, hull_kin.code, hull_kin.idx_q, hull_kin.placement,
                             hull_kin.axis, hMi)


def same_kinematics(a: KinArrays, b: KinArrays) -> bool:
    """Whether two compiled kinematics are the same joints in the same order (then one's placements
    serve the other)."""
    return all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def _fused_args(checker) -> tuple:
    """The fused passes' arguments after ``q``, up to ``chint`` (cached on the checker): the shapes'
    plan in the fused order (:func:`hulls_order`), the exact tier's kinematics, whether they are the
    shapes' (:func:`same_kinematics`), its packed hulls and its warm start."""
    found = checker.__dict__.get("_fused_args")
    if found is None:
        tier = checker.exact_tier
        k = tier._kin
        hull_kin = KinArrays(k.parent, k.code, k.idx_q, k.placement, k.axis)
        found = checker.__dict__["_fused_args"] = (
            checker.plan.kin, checker.plan.shapes, hulls_order(checker), checker.plan.n_round, hull_kin,
            same_kinematics(hull_kin, checker.plan.kin), *tier._kernel_args()[5:], *tier._warm_args())
    return found


def single_args(checker) -> tuple:
    """:func:`hulls_single`'s arguments after ``q``, up to the margin (cached on the checker): the fused
    pass's data in one blob (:func:`elcaps.check.hulls_packed.pack_hulls`), the shapes' packed plan (for
    the validation of ``q``) and the exact tier's warm start."""
    found = checker.__dict__.get("_hulls_single_args")
    if found is None:
        kin, shapes, sp, n_round, hull_kin, shared_kin, *hulls, cdir, chint = _fused_args(checker)
        blob = pack_hulls(kin, shapes, sp, n_round, hull_kin, shared_kin, *hulls)
        found = checker.__dict__["_hulls_single_args"] = (blob, checker._packed(), cdir, chint)
    return found


def hulls_serial(checker, Q: np.ndarray, margin: float, out: np.ndarray, near: np.ndarray) -> bool:
    """:func:`hulls_single` on the checker's blobs; False (nothing written) if ``Q`` needs the full
    validation."""
    single: Any = hulls_single
    return single(Q, *single_args(checker), margin, out, near) == OK


SERIAL_MAX = CHUNK  # batches up to this size run on the calling thread (no thread launch)
_NO_NEAR = np.zeros((SERIAL_MAX, 0), dtype=np.bool_)  # hulls_serial's ``near`` for the first-hit pass


class HullWork(NamedTuple):
    """Per-thread work arrays of the fused passes (:func:`hull_work`)."""

    scratch: Scratch  # the shapes' (kernels._scratch)
    hMi: np.ndarray  # (J + 1, 12) the hulls' joint placements (row J: the identity)
    ball: np.ndarray  # (4, S) the shapes' bounding balls
    decided: np.ndarray  # (P,) bool: link pairs whose shapes already overlapped in this configuration


@nb.njit(cache=True)
def hull_work(kin, shapes, n_round, hull_kin, npairs):
    """A :class:`HullWork` for one thread."""
    scratch = _scratch(kin, shapes, n_round, n_round)
    return HullWork(scratch, placement_buffer(hull_kin.parent.shape[0]), ball_buffer(scratch.seg),
                    np.zeros(npairs, dtype=np.bool_))


@nb.njit(cache=True, inline="always", error_model="numpy")
def config_hulls(q, i, kin, shapes, sp, n_round, hull_kin, shared_kin, gjoint, V, NB, NO, off, center, radius,
                 gpairs, poff, cdir, chint, margin, work, near):
    """The fused pass on configuration ``q[i]``: the shapes' poses, then the shape pairs in the order of
    ``sp``; the first time a link pair's shapes overlap, its geometry pairs' hulls are tested (the hull
    kinematics computed once, on that first need). With ``near`` of length 0 (``"hulls"``): returns
    whether the configuration collides, stopping at the first link pair whose hulls intersect
    (``margin`` 0). Else (``"meshes"``): fills ``near (GP,)`` with the geometry pairs whose hulls are
    closer than ``margin`` (the caller zeroes it) and returns whether there is one.

    ``hull_kin``, ``gjoint``, ``V`` … ``poff``: :meth:`ExactTier._kernel_args` (hull kinematics and
    packed hulls, pair ``p`` owning geometry pairs ``gpairs[poff[p]:poff[p + 1]]``); ``shared_kin``:
    the hull kinematics are the shapes' ``kin`` (:func:`same_kinematics`), so the shapes' joint
    placements are copied instead of computed again; ``cdir (GP, 3)``, ``chint (GP, 2)``: this
    thread's rows of :meth:`ExactTier._warm_args` (the hull tests' warm start); ``work``: :func:`hull_work`.
    """
    shape_joint, shape_kind, shape_local = shapes.joint, shapes.kind, shapes.local
    sp_a, sp_b, sp_pair = sp.a, sp.b, sp.pair
    scratch, hMi, ball, decided = work.scratch, work.hMi, work.ball, work.decided
    oMi, world, seg, done = scratch.oMi, scratch.world, scratch.seg, scratch.done
    first_hit = near.shape[0] == 0
    _pose(q, i, kin, shapes, oMi, world, seg, True)
    pose_balls(seg, shape_joint.shape[0], ball)
    for s in range(shape_joint.shape[0]):
        done[s] = 0.0
    for p in range(decided.shape[0]):
        decided[p] = False
    posed = False
    found = False
    for k in range(sp_a.shape[0]):
        p = sp_pair[k]
        if decided[p]:
            continue
        if not _shape_pair_close(k, sp_a[k], sp_b[k], n_round, shape_kind, shape_joint, shape_local, oMi, world, seg,
                                 done, ball):
            continue
        decided[p] = True
        if not posed:
            _hull_placements(q, i, hull_kin, shared_kin, oMi, hMi)
            posed = True
        for g in range(poff[p], poff[p + 1]):
            ga = gpairs[g, 0]
            gb = gpairs[g, 1]
            if hull_pair_near(V, NB, NO, off, center, radius, ga, gb, hMi[gjoint[ga]], hMi[gjoint[gb]], margin,
                              cdir[g], chint[g]):
                found = True
                if first_hit:
                    return True
                near[g] = True
    return found


@nb.njit(cache=True, parallel=True, error_model="numpy")
def hulls_in_collision_batch(q, kin, shapes, sp, n_round, hull_kin, shared_kin, gjoint, V, NB, NO, off, center,
                             radius, gpairs, poff, cdir, chint, out, chunk=CHUNK):
    """``out (N,)``: the shapes' filter and the ``"hulls"`` exact tier in one pass (:func:`config_hulls`),
    parallel over chunks of configurations. Equal to ``ExactTier.in_collision(q, flags(q, 0))`` (the
    flags are a certified filter; only the work differs). ``cdir``, ``chint``: per thread."""
    n = q.shape[0]
    none = np.zeros(0, dtype=np.bool_)
    for c in nb.prange((n + chunk - 1) // chunk):
        work = hull_work(kin, shapes, n_round, hull_kin, poff.shape[0] - 1)
        t = nb.get_thread_id()
        for i in range(c * chunk, min(n, (c + 1) * chunk)):
            out[i] = config_hulls(q, i, kin, shapes, sp, n_round, hull_kin, shared_kin, gjoint, V, NB, NO, off,
                                  center, radius, gpairs, poff, cdir[t], chint[t], 0.0, work, none)


# parallel=True although nothing in it runs in parallel (it has no prange, and numba's diagnostics
# find no loop to parallelise, so no thread is launched): numba's parallel pipeline compiles this
# call tree about 1.4x faster on free configurations (Talos auto fit, hulls: 25 against 35 µs a
# call; docs/performance.md). The shapes' single kernels gain nothing from it and keep the default.
@nb.njit(cache=True, parallel=True, error_model="numpy")
def hulls_single(q, blob, shapes_blob, cdir, chint, margin, out, near):
    """:func:`hulls_in_collision_batch` (``near`` (N, 0)) or :func:`hulls_near_batch` (``near (N, GP)``,
    zeroed by the caller) on the calling thread, for single calls and small batches: no thread launch
    (about 20 µs per call), and the fused pass's data as views of one blob (:func:`single_args`), so
    that numba's dispatch types seven arguments, not thirty-six. ``q (N, nq)`` is validated first
    against the shapes' packed plan (:func:`elcaps.check.packed.check_rows`): returns its code, and
    ``out (N,)`` is written only when it is :data:`~elcaps.check.packed.OK`."""
    code = check_rows(q, shapes_blob)
    if code != OK:
        return code
    kin, shapes, sp, n_round, hull_kin, shared_kin, gjoint, V, NB, NO, off, center, radius, gpairs, poff = unpack(blob)
    work = hull_work(kin, shapes, n_round, hull_kin, poff.shape[0] - 1)
    t = nb.get_thread_id()
    for i in range(q.shape[0]):
        out[i] = config_hulls(q, i, kin, shapes, sp, n_round, hull_kin, shared_kin, gjoint, V, NB, NO, off, center,
                              radius, gpairs, poff, cdir[t], chint[t], margin, work, near[i])
    return OK


@nb.njit(cache=True, parallel=True, error_model="numpy")
def hulls_near_batch(q, kin, shapes, sp, n_round, hull_kin, shared_kin, gjoint, V, NB, NO, off, center, radius,
                     gpairs, poff, cdir, chint, margin, out, chunk=CHUNK):
    """``out (N, GP)`` bool (caller zeroes it): the geometry pairs, of the link pairs whose shapes
    overlap, whose hulls intersect or are closer than ``margin`` — the shapes' filter and the
    ``"meshes"`` tier's hull filter (``geometry_hits_batch``) in one compiled pass (:func:`config_hulls`).
    Arguments as :func:`hulls_in_collision_batch`."""
    n = q.shape[0]
    for c in nb.prange((n + chunk - 1) // chunk):
        work = hull_work(kin, shapes, n_round, hull_kin, poff.shape[0] - 1)
        t = nb.get_thread_id()
        for i in range(c * chunk, min(n, (c + 1) * chunk)):
            config_hulls(q, i, kin, shapes, sp, n_round, hull_kin, shared_kin, gjoint, V, NB, NO, off, center,
                         radius, gpairs, poff, cdir[t], chint[t], margin, work, out[i])


def in_collision_meshes(checker, Q: np.ndarray) -> np.ndarray:
    """``(N,)`` bool: ``checker.in_collision(Q)`` for a checker with ``exact="meshes"``: one compiled pass
    (:func:`hulls_near_batch`) picks the geometry pairs coal must decide, then coal through Pinocchio
    on those only, stopping each configuration at its first collision. ``Q (N, nq)`` float64
    C-contiguous, already validated."""
    import pinocchio as pin

    from .exact.tier import MESH_MARGIN

    tier = checker.exact_tier
    near = np.zeros((Q.shape[0], len(tier.geometry_pairs)), dtype=np.bool_)
    args = _fused_args(checker)
    if not (Q.shape[0] <= SERIAL_MAX and hulls_serial(checker, Q, MESH_MARGIN, np.empty(Q.shape[0], dtype=np.bool_),
                                                       near)):
        chunk = max(1, min(CHUNK, Q.shape[0] // (4 * nb.get_num_threads())))
        with nb.parallel_chunksize(1):
            cast(Any, hulls_near_batch)(Q, *args, MESH_MARGIN, near, chunk)
    out = np.zeros(Q.shape[0], dtype=np.bool_)
    model, data, gm, gd = checker.robot.model, tier._data, tier._geom_model, tier._geom_data
    # per configuration, the geometry pairs whose link pair collides most often first (stop at first)
    perm = np.argsort(-_pair_frequency(checker)[tier._geometry_owner], kind="stable")
    rows, cols = np.nonzero(near[:, perm])
    if not len(rows):
        return out
    cols = perm[cols]
    starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
    ends = np.r_[starts[1:], len(rows)]
    collide, update = pin.computeCollision, pin.updateGeometryPlacements
    for s, e in zip(starts.tolist(), ends.tolist(), strict=True):
        i = int(rows[s])
        update(model, data, gm, gd, Q[i])
        for g in cols[s:e].tolist():
            if collide(gm, gd, g):
                out[i] = True
                break
    return out


ORDER_SAMPLES = 256  # random configurations that order the pairs of the fused pass (most colliding hulls first)
ORDER_SEED = 20261213


def _pair_frequency(checker) -> np.ndarray:
    """(P,) how often each link pair collides (the checker's exact tier) on :data:`ORDER_SAMPLES`
    random configurations; cached on the checker."""
    often = checker.__dict__.get("_pair_frequency")
    if often is None:
        sample = np.ascontiguousarray(checker.robot.random_configurations(ORDER_SAMPLES, seed=ORDER_SEED))
        often = checker.__dict__["_pair_frequency"] = checker.colliding_pairs(sample).mean(axis=0)
    return often


def hulls_order(checker) -> ShapePairs:
    """The checker's in_collision shape pairs (``plan.collision_pairs``) reordered for the fused pass: link pairs
    whose hulls collide most often on :data:`ORDER_SAMPLES` random configurations first (stable, so
    the checker's order otherwise). Cached on the checker. The result never depends on the order."""
    found = checker.__dict__.get("_hulls_order")
    if found is None:
        often = _pair_frequency(checker)
        sa, sb, spp, static = checker.plan.collision_pairs
        nr = checker.plan.n_round
        order = np.concatenate([np.argsort(-often[spp[:nr]], kind="stable"),
                                nr + np.argsort(-often[spp[nr:]], kind="stable")])
        found = checker.__dict__["_hulls_order"] = ShapePairs(np.ascontiguousarray(sa[order]),
                                                              np.ascontiguousarray(sb[order]),
                                                              np.ascontiguousarray(spp[order]),
                                                              np.ascontiguousarray(static[:, order]))
    return found


def in_collision_hulls(checker, Q: np.ndarray) -> np.ndarray:
    """``(N,)`` bool: ``checker.in_collision(Q)`` for a checker with ``exact="hulls"``, in one compiled pass
    (:func:`hulls_in_collision_batch`, pairs in :func:`hulls_order`). ``Q (N, nq)`` float64
    C-contiguous, already validated."""
    out = np.empty(Q.shape[0], dtype=np.bool_)
    if Q.shape[0] <= SERIAL_MAX and hulls_serial(checker, Q, 0.0, out, _NO_NEAR[: Q.shape[0]]):
        return out
    args = _fused_args(checker)
    chunk = max(1, min(CHUNK, Q.shape[0] // (4 * nb.get_num_threads())))
    with nb.parallel_chunksize(1):
        cast(Any, hulls_in_collision_batch)(Q, *args, out, chunk)
    return out


@nb.njit(cache=True, error_model="numpy")
def config_flags(q, i, kin, shapes, sp, n_round, cutoff, scratch, ball, out):
    """``out[i] (P,)`` bool: link pairs with a shape pair closer than ``cutoff`` at ``q[i]`` (``ball``:
    :func:`ball_buffer` of ``scratch.seg``)."""
    oMi, world, seg, done = scratch.oMi, scratch.world, scratch.seg, scratch.done
    shape_joint, shape_kind, shape_local = shapes.joint, shapes.kind, shapes.local
    sp_a, sp_b, sp_pair = sp.a, sp.b, sp.pair
    rdist = scratch.buffer
    _pose(q, i, kin, shapes, oMi, world, seg, True)
    pose_balls(seg, shape_joint.shape[0], ball)
    for s in range(shape_joint.shape[0]):
        done[s] = 0.0
    for p in range(out.shape[1]):
        out[i, p] = False
    round_block(seg, sp_a, sp_b, sp.static, 0, n_round, scratch.gather, rdist)
    for k in range(n_round):
        if rdist[k] < cutoff:
            out[i, sp_pair[k]] = True
    for k in range(n_round, sp_a.shape[0]):
        p = sp_pair[k]
        if out[i, p]:
            continue
        a = sp_a[k]
        b = sp_b[k]
        if balls_apart(ball, a, b, cutoff):
            continue
        if cutoff == 0.0:
            out[i, p] = _general_pair_overlap(a, b, oMi, shape_joint, shape_local, shape_kind, seg, world, done)
            continue
        by_capsules = capsules_verdict(seg, a, b, cutoff)
        if by_capsules != UNDECIDED:
            out[i, p] = by_capsules == OVERLAP  # inner capsules within the cutoff, or outer ones beyond it
            continue
        world_pair(a, b, oMi, shape_joint, shape_local, world, done)
        out[i, p] = general_value_bounded(shape_kind[a], world[a], shape_kind[b], world[b], cutoff) < cutoff


@nb.njit(cache=True, parallel=True)
def flags_batch(q, kin, shapes, sp, n_round, cutoff, out, chunk=CHUNK):
    """``out (N, P)`` flags for ``q (N, nq)``, parallel over chunks of ``chunk`` configurations."""
    n = q.shape[0]
    for c in nb.prange((n + chunk - 1) // chunk):
        scratch = _scratch(kin, shapes, n_round, n_round)
        ball = ball_buffer(scratch.seg)
        for k in range(c * chunk, min(n, (c + 1) * chunk)):
            config_flags(q, k, kin, shapes, sp, n_round, cutoff, scratch, ball, out)


@nb.njit(cache=True)
def flags_serial(q, kin, shapes, sp, n_round, cutoff, out):
    """Same as :func:`flags_batch` on the calling thread."""
    scratch = _scratch(kin, shapes, n_round, n_round)
    ball = ball_buffer(scratch.seg)
    for k in range(q.shape[0]):
        config_flags(q, k, kin, shapes, sp, n_round, cutoff, scratch, ball, out)


__all__ = ["HullWork", "config_flags", "config_hulls", "flags_batch", "flags_serial", "hull_work",
           "hulls_in_collision_batch", "hulls_near_batch", "hulls_serial", "hulls_single", "in_collision_hulls",
           "in_collision_meshes", "same_kinematics", "single_args"]
