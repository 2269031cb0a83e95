"""Compiled GJK / EPA between convex hulls (vertex sets) under rigid poses, batched over configurations.

A hull is a run of rows ``V[s:e]`` (joint frame) of the packed vertex array, posed by a flat
placement ``M`` (12,) = ``[R row-major, t]`` (:mod:`elcaps.robot.kinematics`). Its support point in a world
direction ``d`` is ``R v* + t`` with ``v* = argmax_v v·(Rᵀd)`` over its vertices (:func:`hull_support`).

The GJK and EPA are those of the narrow phase, generic over the support mapping
(:func:`elcaps.geometry.narrowphase.gjk.gjk_within` / ``gjk_distance``,
:func:`elcaps.geometry.narrowphase.epa.epa_depth`, with its flood-filled horizon, its refusal of a
non-simple horizon and its upper bound when uncertified), called here with :func:`hull_support`:

- :func:`hull_intersect` — boolean GJK: stops as soon as a direction ``v`` with ``v·w > 0`` (a
  separating plane) is found, or the simplex encloses the origin (or ``|v| ≤ 1e-12`` m);
- :func:`geometry_pair_distance` — GJK distance with witnesses; when the hulls intersect, EPA's
  penetration depth (exact for polytopes up to 1e-11 m) and its witnesses; the signed distance.

Batched kernels (``prange`` over chunks of configurations; per configuration one forward kinematics
and a loop over the flagged pairs; a configuration with nothing flagged costs nothing):
:func:`collide_batch`, :func:`distance_batch`; and :func:`witnesses_one` for one configuration.
Before any GJK, two bounding spheres that are apart decide a geometry pair (exactly: the spheres
contain the hulls).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from ...geometry.narrowphase.epa import epa_depth
from ...geometry.narrowphase.gjk import gjk_distance, gjk_within
from ...geometry.narrowphase.support import register_support
from ...robot.kinematics import joint_placements_one

CHUNK = 16  # configurations per parallel work item


class HullData(NamedTuple):
    """One posed hull for the generic GJK / EPA: rows ``V[s:e]`` of the packed vertices (joint
    frame), their neighbour graph ``NB``, ``NO`` (:class:`elcaps.check.exact.hulls.Hulls`), the pose
    ``M`` (12,)."""

    V: np.ndarray
    NB: np.ndarray
    NO: np.ndarray
    s: int
    e: int
    M: np.ndarray


def hull_support(data, mx, my, mz, hint):  # (no annotations: numba matches them against the stub's)
    """World support point of hull ``data`` (:class:`HullData`) in direction ``m``.

    A hull whose vertices carry a neighbour graph (``NB[NO[i]:NO[i + 1]]``: the vertices sharing an
    edge of the hull with vertex ``i``) is searched by steepest ascent from vertex ``hint`` (-1: the
    first): a vertex no neighbour improves on maximises a linear function over a convex polytope.
    Without a graph (small or flat hulls), every vertex is scanned. Returns ``(x, y, z, index)``.
    Registered for :func:`elcaps.geometry.narrowphase.support.support_of` (inlined where called).
    """
    V, NB, NO, s, e, M = data.V, data.NB, data.NO, data.s, data.e, data.M
    lx = M[0] * mx + M[3] * my + M[6] * mz
    ly = M[1] * mx + M[4] * my + M[7] * mz
    lz = M[2] * mx + M[5] * my + M[8] * mz
    if NO[s + 1] > NO[s]:
        bi = hint  # (no conditional expression: numba's IR inlining trips on its phi node)
        if hint < 0:
            bi = s
        best = V[bi, 0] * lx + V[bi, 1] * ly + V[bi, 2] * lz
        while True:
            cur = bi
            for t in range(NO[cur], NO[cur + 1]):
                j = NB[t]
                h = V[j, 0] * lx + V[j, 1] * ly + V[j, 2] * lz
                if h > best:
                    best = h
                    bi = j
            if bi == cur:
                break
    else:
        best = -np.inf
        bi = s
        for i in range(s, e):
            h = V[i, 0] * lx + V[i, 1] * ly + V[i, 2] * lz
            if h > best:
                best = h
                bi = i
    px, py, pz = V[bi, 0], V[bi, 1], V[bi, 2]
    return (M[0] * px + M[1] * py + M[2] * pz + M[9],
            M[3] * px + M[4] * py + M[5] * pz + M[10],
            M[6] * px + M[7] * py + M[8] * pz + M[11], bi)


register_support(HullData, hull_support)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _center(c, M):
    return (M[0] * c[0] + M[1] * c[1] + M[2] * c[2] + M[9],
            M[3] * c[0] + M[4] * c[1] + M[5] * c[2] + M[10],
            M[6] * c[0] + M[7] * c[1] + M[8] * c[2] + M[11])


@nb.njit(cache=True, error_model="numpy")
def hull_intersect(V, NB, NO, sa, ea, Ma, sb, eb, Mb, dx, dy, dz) -> bool:
    """Whether hull A = ``V[sa:ea]`` posed by ``Ma`` and hull B = ``V[sb:eb]`` posed by ``Mb`` intersect.

    ``d`` is the first search direction (any non-zero vector; the centres' difference B - A is good).
    """
    return gjk_within(HullData(V, NB, NO, sa, ea, Ma), HullData(V, NB, NO, sb, eb, Mb), dx, dy, dz, 0.0, -1, -1)[0]


@nb.njit(cache=True, error_model="numpy")
def geometry_pair_distance(V, NB, NO, off, center, radius, a, b, Ma, Mb, wa, wb) -> float:
    """Signed distance (GJK, or -EPA depth when overlapping) of packed geometries ``a``, ``b``;
    writes world witness points ``wa``, ``wb`` (3,)."""
    cax, cay, caz = _center(center[a], Ma)
    cbx, cby, cbz = _center(center[b], Mb)
    da = HullData(V, NB, NO, off[a], off[a + 1], Ma)
    db = HullData(V, NB, NO, off[b], off[b + 1], Mb)
    intersecting, d, _ = gjk_distance(da, db, cbx - cax, cby - cay, cbz - caz, wa, wb)
    if not intersecting:
        return d
    scale = radius[a] + radius[b] + math.sqrt(cax * cax + cay * cay + caz * caz)
    normal = np.empty(3)
    depth, _, _ = epa_depth(da, db, scale, wa, wb, normal)
    return -max(depth, 0.0)


@nb.njit(cache=True, error_model="numpy")
def geometry_pair_intersect(V, NB, NO, off, center, radius, a, b, Ma, Mb) -> bool:
    """Whether packed geometries ``a`` and ``b`` intersect (bounding spheres first, then GJK)."""
    cax, cay, caz = _center(center[a], Ma)
    cbx, cby, cbz = _center(center[b], Mb)
    dx, dy, dz = cbx - cax, cby - cay, cbz - caz
    rr = radius[a] + radius[b]
    if dx * dx + dy * dy + dz * dz > rr * rr:
        return False
    return hull_intersect(V, NB, NO, off[a], off[a + 1], Ma, off[b], off[b + 1], Mb, dx, dy, dz)


@nb.njit(cache=True, inline="always")
def _any_row(flagged, k) -> bool:
    for p in range(flagged.shape[1]):
        if flagged[k, p]:
            return True
    return False


@nb.njit(cache=True, parallel=True, error_model="numpy")
def collide_batch(Q, parent, code, idx_q, placement, axis, gjoint, V, NB, NO, off, center, radius,
                  gpairs, poff, flagged, stop_at_first, out):
    """Decide the flagged link pairs of every configuration.

    Parameters
    ----------
    Q : (N, nq) configurations.
    parent, code, idx_q, placement, axis : the compiled kinematics (:class:`elcaps.robot.kinematics.Kinematics`).
    gjoint : (G,) compiled joint index of each packed geometry (J = the universe: identity row).
    V, off, center, radius : the packed hulls (:class:`elcaps.check.exact.hulls.Hulls`).
    gpairs : (GP, 2) packed geometry indices of the geometry pairs, grouped by link pair;
        link pair ``p`` owns rows ``poff[p]:poff[p + 1]`` (``poff`` (P + 1,)).
    flagged : (N, P) bool; out : (N, P) bool, written only where flagged (caller zeroes it).
    stop_at_first : stop a configuration at its first colliding pair.
    """
    n = Q.shape[0]
    npairs = flagged.shape[1]
    nj = parent.shape[0]
    nchunks = (n + CHUNK - 1) // CHUNK
    for c in nb.prange(nchunks):
        oMi = np.zeros((nj + 1, 12))
        oMi[nj, 0] = oMi[nj, 4] = oMi[nj, 8] = 1.0
        for k in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            if not _any_row(flagged, k):
                continue
            joint_placements_one(Q, k, parent, code, idx_q, placement, axis, oMi)
            for p in range(npairs):
                if not flagged[k, p]:
                    continue
                hit = False
                for g in range(poff[p], poff[p + 1]):
                    a = gpairs[g, 0]
                    b = gpairs[g, 1]
                    if geometry_pair_intersect(V, NB, NO, off, center, radius, a, b, oMi[gjoint[a]], oMi[gjoint[b]]):
                        hit = True
                        break
                if hit:
                    out[k, p] = True
                    if stop_at_first:
                        break


@nb.njit(cache=True, parallel=True, error_model="numpy")
def geometry_hits_batch(Q, parent, code, idx_q, placement, axis, gjoint, V, NB, NO, off, center, radius,
                        gpairs, poff, flagged, margin, out):
    """``out (N, GP)`` bool: whether the hulls of each geometry pair of the flagged link pairs are closer
    than ``margin`` metres (intersecting, or GJK distance < margin; the others left as they are, the
    caller zeroes ``out``). Same arguments as :func:`collide_batch`. The ``"meshes"`` tier's filter:
    hulls contain their meshes, so only these pairs go to coal; the margin covers coal's own
    tolerance (it calls meshes colliding that are apart by ~1e-6 m)."""
    n = Q.shape[0]
    npairs = flagged.shape[1]
    nj = parent.shape[0]
    nchunks = (n + CHUNK - 1) // CHUNK
    for c in nb.prange(nchunks):
        oMi = np.zeros((nj + 1, 12))
        oMi[nj, 0] = oMi[nj, 4] = oMi[nj, 8] = 1.0
        wa = np.empty(3)
        wb = np.empty(3)
        for k in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            if not _any_row(flagged, k):
                continue
            joint_placements_one(Q, k, parent, code, idx_q, placement, axis, oMi)
            for p in range(npairs):
                if not flagged[k, p]:
                    continue
                for g in range(poff[p], poff[p + 1]):
                    a = gpairs[g, 0]
                    b = gpairs[g, 1]
                    Ma, Mb = oMi[gjoint[a]], oMi[gjoint[b]]
                    cax, cay, caz = _center(center[a], Ma)
                    cbx, cby, cbz = _center(center[b], Mb)
                    dx, dy, dz = cbx - cax, cby - cay, cbz - caz
                    rr = radius[a] + radius[b] + margin
                    if dx * dx + dy * dy + dz * dz > rr * rr:
                        continue
                    if hull_intersect(V, NB, NO, off[a], off[a + 1], Ma, off[b], off[b + 1], Mb, dx, dy, dz):
                        out[k, g] = True
                    else:
                        d = geometry_pair_distance(V, NB, NO, off, center, radius, a, b, Ma, Mb, wa, wb)
                        out[k, g] = d < margin


@nb.njit(cache=True, parallel=True, error_model="numpy")
def distance_batch(Q, parent, code, idx_q, placement, axis, gjoint, V, NB, NO, off, center, radius,
                   gpairs, poff, flagged, out):
    """Signed distance of the flagged link pairs (min over their geometry pairs), (N, P) into ``out``.

    Same arguments as :func:`collide_batch`; entries not flagged are left as they are (the caller
    fills NaN). A geometry pair whose bounding spheres are farther apart than the link pair's best
    distance so far is skipped (it cannot lower the minimum).
    """
    n = Q.shape[0]
    npairs = flagged.shape[1]
    nj = parent.shape[0]
    nchunks = (n + CHUNK - 1) // CHUNK
    for c in nb.prange(nchunks):
        oMi = np.zeros((nj + 1, 12))
        oMi[nj, 0] = oMi[nj, 4] = oMi[nj, 8] = 1.0
        wa = np.empty(3)
        wb = np.empty(3)
        for k in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            if not _any_row(flagged, k):
                continue
            joint_placements_one(Q, k, parent, code, idx_q, placement, axis, oMi)
            for p in range(npairs):
                if not flagged[k, p]:
                    continue
                best = np.inf
                for g in range(poff[p], poff[p + 1]):
                    a = gpairs[g, 0]
                    b = gpairs[g, 1]
                    Ma = oMi[gjoint[a]]
                    Mb = oMi[gjoint[b]]
                    cax, cay, caz = _center(center[a], Ma)
                    cbx, cby, cbz = _center(center[b], Mb)
                    lower = math.sqrt((cbx - cax) ** 2 + (cby - cay) ** 2 + (cbz - caz) ** 2)
                    if lower - radius[a] - radius[b] >= best:
                        continue
                    d = geometry_pair_distance(V, NB, NO, off, center, radius, a, b, Ma, Mb, wa, wb)
                    if d < best:
                        best = d
                out[k, p] = best


@nb.njit(cache=True, error_model="numpy")
def witnesses_one(Q, k, parent, code, idx_q, placement, axis, gjoint, V, NB, NO, off, center, radius,
                  gpairs, poff, pairs, dist, pa, pb):
    """Signed distance and world witness points of link pairs ``pairs`` (K,) at configuration ``Q[k]``.

    Writes ``dist`` (K,), ``pa`` (K, 3) (on the first link), ``pb`` (K, 3) (on the second): those of
    the geometry pair of smallest signed distance.
    """
    nj = parent.shape[0]
    oMi = np.zeros((nj + 1, 12))
    oMi[nj, 0] = oMi[nj, 4] = oMi[nj, 8] = 1.0
    joint_placements_one(Q, k, parent, code, idx_q, placement, axis, oMi)
    wa = np.empty(3)
    wb = np.empty(3)
    for i in range(pairs.shape[0]):
        p = pairs[i]
        best = np.inf
        for g in range(poff[p], poff[p + 1]):
            a = gpairs[g, 0]
            b = gpairs[g, 1]
            d = geometry_pair_distance(V, NB, NO, off, center, radius, a, b, oMi[gjoint[a]], oMi[gjoint[b]], wa, wb)
            if d < best:
                best = d
                for q in range(3):
                    pa[i, q] = wa[q]
                    pb[i, q] = wb[q]
        dist[i] = best
