"""Compiled GJK / EPA between convex hulls (vertex sets) under rigid poses, batched over configurations.

A hull is a run of rows ``V[s:e]`` (joint frame) of the packed vertex array, posed by a flat
placement ``M`` (12,) = ``[R row-major, t]`` (:mod:`elcaps.robot.kinematics`). Its support point in a world
direction ``d`` is ``R v* + t`` with ``v* = argmax_v v·(Rᵀd)`` over its vertices (:func:`hull_support`).

The GJK and EPA are those of the narrow phase, generic over the support mapping
(:func:`elcaps.geometry.narrowphase.gjk.gjk_within` / ``gjk_distance``,
:func:`elcaps.geometry.narrowphase.epa.epa_depth`, with its flood-filled horizon, its refusal of a
non-simple horizon and its upper bound when uncertified), called here with :func:`hull_support`:

- :func:`hull_pair_near` — whether two hulls are closer than a margin (0: intersect): bounding
  spheres, then the pair's last separating plane (a warm start kept per thread and geometry pair),
  then boolean GJK, which stops as soon as a plane separates them by the margin, or the simplex
  encloses the origin (or ``|v| ≤ 1e-12`` m);
- :func:`geometry_pair_distance` — GJK distance with witnesses; when the hulls intersect, EPA's
  penetration depth (exact for polytopes up to 1e-11 m) and its witnesses; the signed distance.

Batched kernels (``prange`` over chunks of configurations; per configuration one forward kinematics
and a loop over the flagged pairs; a configuration with nothing flagged costs nothing):
:func:`collide_batch`, :func:`distance_batch`; and :func:`witnesses_one` for one configuration.
Before any GJK, two bounding spheres that are apart decide a geometry pair (exactly: the spheres
contain the hulls), and so does the pair's last separating plane when it still separates.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from ...geometry.narrowphase.epa import epa_depth
from ...geometry.narrowphase.gjk import gjk_distance, gjk_within
from ...geometry.narrowphase.support import register_support, support_of
from ...kernel_memory import NO_REFCOUNT
from ...robot.kinematics import joint_placements_one

CHUNK = 16  # configurations per parallel work item
CELLS = 4  # cube-map cells per face side of a hull's support directory (hulls.directory_directions)
DIRECTORY = 6 * CELLS * CELLS  # its entries


class HullData(NamedTuple):
    """One posed hull for the generic GJK / EPA: rows ``V[s:e]`` of the packed vertices (joint
    frame), their neighbour graph and support directories ``NB``, ``NO``
    (:class:`elcaps.check.exact.hulls.Hulls`), the pose ``M`` (12,), the packed geometry ``g``."""

    V: np.ndarray
    NB: np.ndarray
    NO: np.ndarray
    s: int
    e: int
    M: np.ndarray
    g: int


@nb.njit(cache=True, inline="always", error_model="numpy")
def directory_start(NB, NO, g, s, lx, ly, lz):
    """The hill climb's start for the local direction ``l``: the vertex the support directory of
    geometry ``g`` holds for the cube-map cell ``l`` falls in (:func:`elcaps.check.exact.hulls.directory_directions`),
    or ``s`` for a zero or non-finite direction."""
    ax, ay, az = abs(lx), abs(ly), abs(lz)
    if ax >= ay and ax >= az:
        m, u, v, face = ax, ly, lz, 0
        if lx < 0.0:
            face = 1
    elif ay >= az:
        m, u, v, face = ay, lx, lz, 2
        if ly < 0.0:
            face = 3
    else:
        m, u, v, face = az, lx, ly, 4
        if lz < 0.0:
            face = 5
    if not (0.0 < m < np.inf and abs(u) <= m and abs(v) <= m):  # (NaN fails every comparison)
        return s
    iu = min(max(int((u / m + 1.0) * (0.5 * CELLS)), 0), CELLS - 1)
    iv = min(max(int((v / m + 1.0) * (0.5 * CELLS)), 0), CELLS - 1)
    return NB[NO[NO.shape[0] - 1] + DIRECTORY * g + (face * CELLS + iu) * CELLS + iv]


def hull_support(data, mx, my, mz, hint):  # (no annotations: numba matches them against the stub's)
    """World support point of hull ``data`` (:class:`HullData`) in direction ``m``.

    A hull whose vertices carry a neighbour graph (``NB[NO[i]:NO[i + 1]]``: the vertices sharing an
    edge of the hull with vertex ``i``) is searched by steepest ascent from whichever is higher in
    ``m`` of vertex ``hint`` (-1: none) and the support directory's vertex for ``m``
    (:func:`directory_start`): a vertex no neighbour improves on maximises a linear function over a
    convex polytope, so the start changes only the number of steps. (From a random vertex a Talos hull
    took 49 dot products a support on average, from the directory's 12: throw-away ``climb.py``.)
    Without a graph (small or flat hulls), every vertex is scanned. Returns ``(x, y, z, index)``.
    Registered for :func:`elcaps.geometry.narrowphase.support.support_of` (inlined where called).
    """
    V, NB, NO, s, e, M = data.V, data.NB, data.NO, data.s, data.e, data.M
    lx = M[0] * mx + M[3] * my + M[6] * mz
    ly = M[1] * mx + M[4] * my + M[7] * mz
    lz = M[2] * mx + M[5] * my + M[8] * mz
    if NO[s + 1] > NO[s]:
        bi = directory_start(NB, NO, data.g, s, lx, ly, lz)
        best = V[bi, 0] * lx + V[bi, 1] * ly + V[bi, 2] * lz
        if hint >= 0:  # (no conditional expression: numba's IR inlining trips on its phi node)
            h = V[hint, 0] * lx + V[hint, 1] * ly + V[hint, 2] * lz
            if h > best:
                best = h
                bi = hint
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
def geometry_pair_distance(V, NB, NO, off, center, radius, a, b, Ma, Mb, wa, wb) -> float:
    """Signed distance (GJK, or -EPA depth when overlapping) of packed geometries ``a``, ``b``;
    writes world witness points ``wa``, ``wb`` (3,)."""
    cax, cay, caz = _center(center[a], Ma)
    cbx, cby, cbz = _center(center[b], Mb)
    da = HullData(V, NB, NO, off[a], off[a + 1], Ma, a)
    db = HullData(V, NB, NO, off[b], off[b + 1], Mb, b)
    intersecting, d, _ = gjk_distance(da, db, cbx - cax, cby - cay, cbz - caz, wa, wb)
    if not intersecting:
        return d
    scale = radius[a] + radius[b] + math.sqrt(cax * cax + cay * cay + caz * caz)
    normal = np.empty(3)
    depth, _, _ = epa_depth(da, db, scale, wa, wb, normal)
    return -max(depth, 0.0)


@nb.njit(cache=True, error_model="numpy", **NO_REFCOUNT)
def hull_pair_near(V, NB, NO, off, center, radius, a, b, Ma, Mb, margin, cdir, chint) -> bool:
    """Whether the hulls of packed geometries ``a``, ``b`` (posed by ``Ma``, ``Mb``) are closer than
    ``margin`` metres (``margin = 0``: whether they intersect).

    In order: their bounding spheres; the plane normal to the pair's last separating direction
    ``cdir`` (3,) (unit, in A's joint frame; zero: none yet), the supports started at its last
    vertices ``chint`` (2,) (-1: none); GJK with early exit (:func:`gjk_within`) from that
    direction, or from the centres' offset. When the hulls are apart, ``cdir`` and ``chint`` are
    updated (a warm start for the next configuration). The answer does not depend on the cache: a
    plane that separates by more than ``margin`` certifies it, and GJK decides the rest.
    """
    cax, cay, caz = _center(center[a], Ma)
    cbx, cby, cbz = _center(center[b], Mb)
    dx, dy, dz = cbx - cax, cby - cay, cbz - caz
    rr = radius[a] + radius[b] + margin
    if dx * dx + dy * dy + dz * dz > rr * rr:
        return False
    da = HullData(V, NB, NO, off[a], off[a + 1], Ma, a)
    db = HullData(V, NB, NO, off[b], off[b + 1], Mb, b)
    ha = chint[0]
    hb = chint[1]
    lx, ly, lz = cdir[0], cdir[1], cdir[2]
    ll = math.sqrt(lx * lx + ly * ly + lz * lz)
    if ll > 0.0:
        lx, ly, lz = lx / ll, ly / ll, lz / ll  # unit whatever the cache holds: the gap is a distance bound
        nx = Ma[0] * lx + Ma[1] * ly + Ma[2] * lz  # the cached direction in the world
        ny = Ma[3] * lx + Ma[4] * ly + Ma[5] * lz
        nz = Ma[6] * lx + Ma[7] * ly + Ma[8] * lz
        px, py, pz, ha = support_of(da, nx, ny, nz, ha)
        qx, qy, qz, hb = support_of(db, -nx, -ny, -nz, hb)
        chint[0] = ha
        chint[1] = hb
        if nx * (qx - px) + ny * (qy - py) + nz * (qz - pz) > margin:
            return False  # max over A of n·x + margin < min over B of n·x
        dx, dy, dz = nx, ny, nz
    within, vx, vy, vz, ha, hb = gjk_within(da, db, dx, dy, dz, margin, ha, hb)
    chint[0] = ha
    chint[1] = hb
    if not within:
        vv = math.sqrt(vx * vx + vy * vy + vz * vz)
        if vv > 0.0:  # -v points from A towards B: store it in A's frame
            wx, wy, wz = -vx / vv, -vy / vv, -vz / vv
            cdir[0] = Ma[0] * wx + Ma[3] * wy + Ma[6] * wz
            cdir[1] = Ma[1] * wx + Ma[4] * wy + Ma[7] * wz
            cdir[2] = Ma[2] * wx + Ma[5] * wy + Ma[8] * wz
    return within


@nb.njit(cache=True, inline="always")
def placement_buffer(nj):
    """(nj + 1, 12) joint placements for :func:`joint_placements_one`; row ``nj`` the identity
    (geometry on the universe)."""
    oMi = np.zeros((nj + 1, 12))
    oMi[nj, 0] = oMi[nj, 4] = oMi[nj, 8] = 1.0
    return oMi


@nb.njit(cache=True, inline="always")
def _any_row(flagged, k) -> bool:
    for p in range(flagged.shape[1]):
        if flagged[k, p]:
            return True
    return False


@nb.njit(cache=True, parallel=True, error_model="numpy")
def collide_batch(Q, parent, code, idx_q, placement, axis, gjoint, V, NB, NO, off, center, radius,
                  gpairs, poff, cdir, chint, flagged, stop_at_first, out):
    """Decide the flagged link pairs of every configuration.

    Parameters
    ----------
    Q : (N, nq) configurations.
    parent, code, idx_q, placement, axis : the compiled kinematics (:class:`elcaps.robot.kinematics.Kinematics`).
    gjoint : (G,) compiled joint index of each packed geometry (J = the universe: identity row).
    V, off, center, radius : the packed hulls (:class:`elcaps.check.exact.hulls.Hulls`).
    gpairs : (GP, 2) packed geometry indices of the geometry pairs, grouped by link pair;
        link pair ``p`` owns rows ``poff[p]:poff[p + 1]`` (``poff`` (P + 1,)).
    cdir, chint : (T, GP, 3) float64, (T, GP, 2) int64: per thread (``numba.get_thread_id``) and
        geometry pair, the warm start of :func:`hull_pair_near` (zeros / -1 to start cold).
    flagged : (N, P) bool; out : (N, P) bool, written only where flagged (caller zeroes it).
    stop_at_first : stop a configuration at its first colliding pair.
    """
    n = Q.shape[0]
    npairs = flagged.shape[1]
    nj = parent.shape[0]
    nchunks = (n + CHUNK - 1) // CHUNK
    for c in nb.prange(nchunks):
        oMi = placement_buffer(nj)
        t = nb.get_thread_id()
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
                    if hull_pair_near(V, NB, NO, off, center, radius, a, b, oMi[gjoint[a]], oMi[gjoint[b]], 0.0,
                                      cdir[t, g], chint[t, g]):
                        hit = True
                        break
                if hit:
                    out[k, p] = True
                    if stop_at_first:
                        break


@nb.njit(cache=True, parallel=True, error_model="numpy")
def geometry_hits_batch(Q, parent, code, idx_q, placement, axis, gjoint, V, NB, NO, off, center, radius,
                        gpairs, poff, cdir, chint, flagged, margin, out):
    """``out (N, GP)`` bool: whether the hulls of each geometry pair of the flagged link pairs are closer
    than ``margin`` metres (:func:`hull_pair_near`; the others left as they are, the caller zeroes
    ``out``). Same arguments as :func:`collide_batch`. The ``"meshes"`` tier's filter: hulls contain
    their meshes, so only these pairs go to coal; the margin covers coal's own tolerance (it calls
    meshes colliding that are apart by ~1e-6 m)."""
    n = Q.shape[0]
    npairs = flagged.shape[1]
    nj = parent.shape[0]
    nchunks = (n + CHUNK - 1) // CHUNK
    for c in nb.prange(nchunks):
        oMi = placement_buffer(nj)
        t = nb.get_thread_id()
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
                    out[k, g] = hull_pair_near(V, NB, NO, off, center, radius, a, b, oMi[gjoint[a]], oMi[gjoint[b]],
                                               margin, cdir[t, g], chint[t, g])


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
        oMi = placement_buffer(nj)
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
    oMi = placement_buffer(nj)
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
