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

import numba as nb

from ..geometry.narrowphase.kernels import general_value_bounded, overlap_fast
from .kernels import CHUNK, _pose, _scratch, round_block, segment_distance, world_shape


@nb.njit(cache=True, error_model="numpy")
def config_flags(q, i, kin, shapes, sp, n_round, cutoff, scratch, out):
    """``out[i] (P,)`` bool: link pairs with a shape pair closer than ``cutoff`` at ``q[i]``."""
    oMi, world, seg, gather, rdist, done = scratch
    shape_joint, shape_kind, shape_local, _, _ = shapes
    sp_a, sp_b, sp_pair, static = sp
    _pose(q, i, kin, shapes, oMi, world, seg, True)
    for s in range(shape_joint.shape[0]):
        done[s] = 0.0
    for p in range(out.shape[1]):
        out[i, p] = False
    round_block(seg, sp_a, sp_b, static, 0, n_round, gather, rdist)
    for k in range(n_round):
        if rdist[k] < cutoff:
            out[i, sp_pair[k]] = True
    for k in range(n_round, sp_a.shape[0]):
        p = sp_pair[k]
        if out[i, p]:
            continue
        a = sp_a[k]
        b = sp_b[k]
        axis = segment_distance(seg, a, b)
        if axis - seg[6, a] - seg[6, b] >= cutoff:
            continue  # outer capsules apart
        if axis - seg[7, a] - seg[7, b] < cutoff:
            out[i, p] = True  # inner capsules within the cutoff
            continue
        if done[a] == 0.0:
            world_shape(a, oMi, shape_joint, shape_local, world)
            done[a] = 1.0
        if done[b] == 0.0:
            world_shape(b, oMi, shape_joint, shape_local, world)
            done[b] = 1.0
        if cutoff == 0.0:
            out[i, p] = overlap_fast(shape_kind[a], world[a], shape_kind[b], world[b])
        else:
            out[i, p] = general_value_bounded(shape_kind[a], world[a], shape_kind[b], world[b], cutoff) < cutoff


@nb.njit(cache=True, parallel=True)
def flags_batch(q, kin, shapes, sp, n_round, cutoff, out, chunk=CHUNK):
    """``out (N, P)`` flags for ``q (N, nq)``, parallel over chunks of ``chunk`` configurations."""
    n = q.shape[0]
    for c in nb.prange((n + chunk - 1) // chunk):
        scratch = _scratch(kin, shapes, n_round, n_round)
        for k in range(c * chunk, min(n, (c + 1) * chunk)):
            config_flags(q, k, kin, shapes, sp, n_round, cutoff, scratch, out)


@nb.njit(cache=True)
def flags_serial(q, kin, shapes, sp, n_round, cutoff, out):
    """Same as :func:`flags_batch` on the calling thread."""
    scratch = _scratch(kin, shapes, n_round, n_round)
    for k in range(q.shape[0]):
        config_flags(q, k, kin, shapes, sp, n_round, cutoff, scratch, out)


__all__ = ["config_flags", "flags_batch", "flags_serial"]
