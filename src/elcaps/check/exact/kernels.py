"""Compiled GJK / EPA between convex hulls (vertex sets) under rigid poses, batched over configurations.

A hull is a run of rows ``V[s:e]`` (joint frame) of the packed vertex array, posed by a flat
placement ``M`` (12,) = ``[R row-major, t]`` (:mod:`elcaps.robot.kinematics`). Its support point in a world
direction ``d`` is ``R v* + t`` with ``v* = argmax_v v·(Rᵀd)`` over its vertices: one pass over the
vertices, no adjacency needed.

The GJK and EPA are the ones of :mod:`elcaps.geometry.narrowphase.gjk` / :mod:`elcaps.geometry.narrowphase.epa` (the
simplex reduction ``_reduce`` is imported; EPA's polytope growth, with its flood-filled horizon and its
upper-bound fallback when uncertified, is restated here for hull supports), with the hull support in
place of the packed shapes' one:

- :func:`hull_intersect` — boolean GJK: stops as soon as a direction ``v`` with ``v·w > 0`` (a
  separating plane) is found, or the simplex encloses the origin (or ``|v| ≤ 1e-12`` m);
- :func:`hull_distance` — GJK distance with witnesses; when the hulls intersect, EPA's penetration
  depth (exact for polytopes up to 1e-11 m) and its witnesses; returns the signed distance.

Batched kernels (``prange`` over chunks of configurations; per configuration one forward kinematics
and a loop over the flagged pairs; a configuration with nothing flagged costs nothing):
:func:`collide_batch`, :func:`distance_batch`; and :func:`witnesses_one` for one configuration.
Before any GJK, two bounding spheres that are apart decide a geometry pair (exactly: the spheres
contain the hulls).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ...geometry.narrowphase.gjk import GJK_MAX_ITER, GJK_TOL, INTERSECT_TOL, _reduce
from ...robot.kinematics import joint_placements_one

CHUNK = 16  # configurations per parallel work item
EPA_TOL = 1e-11
EPA_MAX_VERTS = 400
_MAX_FACES = 4 * EPA_MAX_VERTS


@nb.njit(cache=True, inline="always", error_model="numpy")
def _set_face(f, i, j, k, V, F, FN, FO, alive):
    """Face ``f`` = (i, j, k) of the EPA polytope: unit normal and plane offset."""
    F[f, 0], F[f, 1], F[f, 2] = i, j, k
    e1x, e1y, e1z = V[j, 0] - V[i, 0], V[j, 1] - V[i, 1], V[j, 2] - V[i, 2]
    e2x, e2y, e2z = V[k, 0] - V[i, 0], V[k, 1] - V[i, 1], V[k, 2] - V[i, 2]
    nx = e1y * e2z - e1z * e2y
    ny = e1z * e2x - e1x * e2z
    nz = e1x * e2y - e1y * e2x
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    alive[f] = True
    if nn <= 0.0:
        FN[f, 0], FN[f, 1], FN[f, 2] = 0.0, 0.0, 1.0
        FO[f] = np.inf
        return
    nx /= nn
    ny /= nn
    nz /= nn
    FN[f, 0], FN[f, 1], FN[f, 2] = nx, ny, nz
    cx = (V[i, 0] + V[j, 0] + V[k, 0]) / 3.0
    cy = (V[i, 1] + V[j, 1] + V[k, 1]) / 3.0
    cz = (V[i, 2] + V[j, 2] + V[k, 2]) / 3.0
    FO[f] = nx * cx + ny * cy + nz * cz


@nb.njit(cache=True, inline="always", error_model="numpy")
def _neighbour(f, e, F, alive, nf):
    """The live face across edge ``e`` of face ``f`` (the one holding the reversed edge), or -1."""
    i = F[f, e]
    j = F[f, (e + 1) % 3]
    for g in range(nf):
        if g == f or not alive[g]:
            continue
        for e2 in range(3):
            if F[g, e2] == j and F[g, (e2 + 1) % 3] == i:
                return g
    return -1


@nb.njit(cache=True, error_model="numpy")
def _add_point(nv, V, F, FN, FO, alive, nf, eps, vis, edges, start, seen):
    """Insert vertex ``nv`` (stored in V) into the EPA polytope. Returns (new nf, ok).

    The visible faces are found by a flood fill over face adjacency from ``start`` (a face the point
    lies above; -1: the face it is farthest above), so the removed region is connected and its
    horizon one closed loop even where ``A - B`` has large flat regions (two hulls' Minkowski
    difference is made of them).
    """
    px, py, pz = V[nv, 0], V[nv, 1], V[nv, 2]
    if start < 0:
        best = eps
        for f in range(nf):
            if alive[f]:
                h = FN[f, 0] * px + FN[f, 1] * py + FN[f, 2] * pz - FO[f]
                if h > best:
                    best = h
                    start = f
        if start < 0:
            return nf, False
    elif not FN[start, 0] * px + FN[start, 1] * py + FN[start, 2] * pz - FO[start] > eps:
        return nf, False
    for f in range(nf):
        seen[f] = False
    nvis = 1
    vis[0] = start
    seen[start] = True
    q = 0
    while q < nvis:
        f = vis[q]
        q += 1
        for e in range(3):
            g = _neighbour(f, e, F, alive, nf)
            if g < 0 or seen[g]:
                continue
            if FN[g, 0] * px + FN[g, 1] * py + FN[g, 2] * pz - FO[g] > eps:
                seen[g] = True
                vis[nvis] = g
                nvis += 1
    ne = 0
    for q in range(nvis):
        f = vis[q]
        for e in range(3):
            g = _neighbour(f, e, F, alive, nf)
            if g < 0 or not seen[g]:
                edges[ne, 0] = F[f, e]
                edges[ne, 1] = F[f, (e + 1) % 3]
                ne += 1
    for q in range(nvis):
        alive[vis[q]] = False
        FO[vis[q]] = np.inf
    slot = 0
    for q in range(ne):
        while slot < nf and alive[slot]:
            slot += 1
        if slot >= _MAX_FACES:
            return nf, False
        _set_face(slot, edges[q, 0], edges[q, 1], nv, V, F, FN, FO, alive)
        if slot >= nf:
            nf = slot + 1
        slot += 1
    return nf, True


@nb.njit(cache=True, inline="always", error_model="numpy")
def hull_support(V, NB, NO, s, e, M, dx, dy, dz, hint):
    """World support point of hull ``V[s:e]`` posed by ``M`` (12,) in direction ``d``.

    A hull whose vertices carry a neighbour graph (``NB[NO[i]:NO[i + 1]]``: the vertices sharing an
    edge of the hull with vertex ``i``) is searched by steepest ascent from vertex ``hint`` (-1: the
    first): a vertex no neighbour improves on maximises a linear function over a convex polytope.
    Without a graph (small or flat hulls), every vertex is scanned. Returns ``(x, y, z, index)``.
    """
    lx = M[0] * dx + M[3] * dy + M[6] * dz
    ly = M[1] * dx + M[4] * dy + M[7] * dz
    lz = M[2] * dx + M[5] * dy + M[8] * dz
    if NO[s + 1] > NO[s]:
        bi = s if hint < 0 else hint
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
    W = np.empty((4, 3))
    WA = np.empty((4, 3))
    WB = np.empty((4, 3))
    lam = np.zeros(4)
    ha = -1
    hb = -1
    if dx * dx + dy * dy + dz * dz == 0.0:
        dx = 1.0
    ax, ay, az, ha = hull_support(V, NB, NO, sa, ea, Ma, dx, dy, dz, ha)
    bx, by, bz, hb = hull_support(V, NB, NO, sb, eb, Mb, -dx, -dy, -dz, hb)
    W[0, 0], W[0, 1], W[0, 2] = ax - bx, ay - by, az - bz
    n = 1
    lam[0] = 1.0
    vx, vy, vz = W[0, 0], W[0, 1], W[0, 2]
    best = vx * vx + vy * vy + vz * vz
    for _ in range(GJK_MAX_ITER):
        vv = vx * vx + vy * vy + vz * vz
        if vv <= INTERSECT_TOL * INTERSECT_TOL:
            return True
        ax, ay, az, ha = hull_support(V, NB, NO, sa, ea, Ma, -vx, -vy, -vz, ha)
        bx, by, bz, hb = hull_support(V, NB, NO, sb, eb, Mb, vx, vy, vz, hb)
        wx, wy, wz = ax - bx, ay - by, az - bz
        vw = vx * wx + vy * wy + vz * wz
        if vw > 0.0:  # the plane normal to v through w separates the origin from A - B
            return False
        if vv - vw <= GJK_TOL * math.sqrt(vv):
            return False  # converged on a positive distance |v| > 1e-12
        dup = False
        for q in range(n):
            if W[q, 0] == wx and W[q, 1] == wy and W[q, 2] == wz:
                dup = True
        if dup:
            return False
        W[n, 0], W[n, 1], W[n, 2] = wx, wy, wz
        n = _reduce(n + 1, W, WA, WB, lam)
        if n == 4:
            return True
        vx = vy = vz = 0.0
        for q in range(n):
            vx += lam[q] * W[q, 0]
            vy += lam[q] * W[q, 1]
            vz += lam[q] * W[q, 2]
        nn = vx * vx + vy * vy + vz * vz
        if nn >= best * (1.0 - 1e-15):
            return math.sqrt(min(best, nn)) <= INTERSECT_TOL
        best = nn
    return math.sqrt(best) <= INTERSECT_TOL


@nb.njit(cache=True, error_model="numpy")
def hull_gjk(V, NB, NO, sa, ea, Ma, sb, eb, Mb, dx, dy, dz, wa, wb):
    """GJK distance between two posed hulls; writes witness points ``wa``, ``wb`` (3,) (world).

    Returns ``(intersecting, distance)``; when intersecting the distance is 0 and the witnesses
    are meaningless.
    """
    W = np.empty((4, 3))
    WA = np.empty((4, 3))
    WB = np.empty((4, 3))
    lam = np.zeros(4)
    ha = -1
    hb = -1
    if dx * dx + dy * dy + dz * dz == 0.0:
        dx = 1.0
    ax, ay, az, ha = hull_support(V, NB, NO, sa, ea, Ma, dx, dy, dz, ha)
    bx, by, bz, hb = hull_support(V, NB, NO, sb, eb, Mb, -dx, -dy, -dz, hb)
    W[0, 0], W[0, 1], W[0, 2] = ax - bx, ay - by, az - bz
    WA[0, 0], WA[0, 1], WA[0, 2] = ax, ay, az
    WB[0, 0], WB[0, 1], WB[0, 2] = bx, by, bz
    n = 1
    lam[0] = 1.0
    vx, vy, vz = W[0, 0], W[0, 1], W[0, 2]
    best = vx * vx + vy * vy + vz * vz
    for k in range(3):
        wa[k] = WA[0, k]
        wb[k] = WB[0, k]
    for _ in range(GJK_MAX_ITER):
        vv = vx * vx + vy * vy + vz * vz
        if vv <= INTERSECT_TOL * INTERSECT_TOL:
            return True, 0.0
        ax, ay, az, ha = hull_support(V, NB, NO, sa, ea, Ma, -vx, -vy, -vz, ha)
        bx, by, bz, hb = hull_support(V, NB, NO, sb, eb, Mb, vx, vy, vz, hb)
        wx, wy, wz = ax - bx, ay - by, az - bz
        vw = vx * wx + vy * wy + vz * wz
        if vv - vw <= GJK_TOL * math.sqrt(vv):
            break
        dup = False
        for q in range(n):
            if W[q, 0] == wx and W[q, 1] == wy and W[q, 2] == wz:
                dup = True
        if dup:
            break
        W[n, 0], W[n, 1], W[n, 2] = wx, wy, wz
        WA[n, 0], WA[n, 1], WA[n, 2] = ax, ay, az
        WB[n, 0], WB[n, 1], WB[n, 2] = bx, by, bz
        n = _reduce(n + 1, W, WA, WB, lam)
        if n == 4:
            return True, 0.0
        vx = vy = vz = 0.0
        pax = pay = paz = pbx = pby = pbz = 0.0
        for q in range(n):
            vx += lam[q] * W[q, 0]
            vy += lam[q] * W[q, 1]
            vz += lam[q] * W[q, 2]
            pax += lam[q] * WA[q, 0]
            pay += lam[q] * WA[q, 1]
            paz += lam[q] * WA[q, 2]
            pbx += lam[q] * WB[q, 0]
            pby += lam[q] * WB[q, 1]
            pbz += lam[q] * WB[q, 2]
        nv = vx * vx + vy * vy + vz * vz
        if nv < best:
            wa[0], wa[1], wa[2] = pax, pay, paz
            wb[0], wb[1], wb[2] = pbx, pby, pbz
        if nv >= best * (1.0 - 1e-15):
            break
        best = nv
    ex = wa[0] - wb[0]
    ey = wa[1] - wb[1]
    ez = wa[2] - wb[2]
    d = math.sqrt(ex * ex + ey * ey + ez * ez)
    if d <= INTERSECT_TOL:
        return True, 0.0
    return False, d


@nb.njit(cache=True, error_model="numpy")
def hull_epa(V, NB, NO, sa, ea, Ma, sb, eb, Mb, scale, wa, wb) -> float:
    """Penetration depth (≥ 0) of two intersecting posed hulls; writes witnesses ``wa``, ``wb`` (3,).

    :func:`elcaps.geometry.narrowphase.epa.epa`'s algorithm (start: the 6 axis supports; grow the face of
    smallest offset until its support gap is ≤ 1e-11 m) on the hull supports. ``scale`` is a length
    bounding both hulls (it sets the visibility tolerance 1e-13 ``scale``).
    """
    V_ = np.empty((EPA_MAX_VERTS, 3))
    VA = np.empty((EPA_MAX_VERTS, 3))
    VB = np.empty((EPA_MAX_VERTS, 3))
    F = np.empty((_MAX_FACES, 3), dtype=np.int64)
    FN = np.empty((_MAX_FACES, 3))
    FO = np.empty(_MAX_FACES)
    alive = np.zeros(_MAX_FACES, dtype=np.bool_)
    vis = np.empty(_MAX_FACES, dtype=np.int64)
    edges = np.empty((_MAX_FACES, 2), dtype=np.int64)
    seen = np.zeros(_MAX_FACES, dtype=np.bool_)
    eps = 1e-13 * scale
    ha = -1
    hb = -1
    nd = 6
    D = np.zeros((nd, 3))
    for q in range(3):
        D[2 * q, q] = -1.0
        D[2 * q + 1, q] = 1.0
    for q in range(nd):
        mx, my, mz = D[q, 0], D[q, 1], D[q, 2]
        ax, ay, az, ha = hull_support(V, NB, NO, sa, ea, Ma, mx, my, mz, ha)
        bx, by, bz, hb = hull_support(V, NB, NO, sb, eb, Mb, -mx, -my, -mz, hb)
        V_[q, 0], V_[q, 1], V_[q, 2] = ax - bx, ay - by, az - bz
        VA[q, 0], VA[q, 1], VA[q, 2] = ax, ay, az
        VB[q, 0], VB[q, 1], VB[q, 2] = bx, by, bz
    # initial tetrahedron: vertex 0; the farthest from it; from their line; from their plane
    i0 = 0
    i1 = 0
    best = -1.0
    for q in range(nd):
        d = (V_[q, 0] - V_[i0, 0]) ** 2 + (V_[q, 1] - V_[i0, 1]) ** 2 + (V_[q, 2] - V_[i0, 2]) ** 2
        if d > best:
            best = d
            i1 = q
    ux, uy, uz = V_[i1, 0] - V_[i0, 0], V_[i1, 1] - V_[i0, 1], V_[i1, 2] - V_[i0, 2]
    i2 = 0
    best = -1.0
    for q in range(nd):
        wx, wy, wz = V_[q, 0] - V_[i0, 0], V_[q, 1] - V_[i0, 1], V_[q, 2] - V_[i0, 2]
        cx = uy * wz - uz * wy
        cy = uz * wx - ux * wz
        cz = ux * wy - uy * wx
        d = cx * cx + cy * cy + cz * cz
        if d > best:
            best = d
            i2 = q
    wx, wy, wz = V_[i2, 0] - V_[i0, 0], V_[i2, 1] - V_[i0, 1], V_[i2, 2] - V_[i0, 2]
    nx = uy * wz - uz * wy
    ny = uz * wx - ux * wz
    nz = ux * wy - uy * wx
    i3 = 0
    best = -1.0
    sgn = 0.0
    for q in range(nd):
        d = (V_[q, 0] - V_[i0, 0]) * nx + (V_[q, 1] - V_[i0, 1]) * ny + (V_[q, 2] - V_[i0, 2]) * nz
        if abs(d) > best:
            best = abs(d)
            i3 = q
            sgn = d
    order = np.empty(nd, dtype=np.int64)
    order[0], order[1], order[2], order[3] = i0, i1, i2, i3
    m = 4
    for q in range(nd):
        if q != i0 and q != i1 and q != i2 and q != i3:
            order[m] = q
            m += 1
    T = V_[:nd].copy()
    TA = VA[:nd].copy()
    TB = VB[:nd].copy()
    for q in range(nd):
        for k in range(3):
            V_[q, k] = T[order[q], k]
            VA[q, k] = TA[order[q], k]
            VB[q, k] = TB[order[q], k]
    if sgn > 0.0:
        _set_face(0, 0, 2, 1, V_, F, FN, FO, alive)
        _set_face(1, 0, 1, 3, V_, F, FN, FO, alive)
        _set_face(2, 1, 2, 3, V_, F, FN, FO, alive)
        _set_face(3, 2, 0, 3, V_, F, FN, FO, alive)
    else:
        _set_face(0, 0, 1, 2, V_, F, FN, FO, alive)
        _set_face(1, 0, 3, 1, V_, F, FN, FO, alive)
        _set_face(2, 1, 3, 2, V_, F, FN, FO, alive)
        _set_face(3, 2, 3, 0, V_, F, FN, FO, alive)
    nf = 4
    nv = 4
    for q in range(4, nd):
        if nv != q:
            for k in range(3):
                V_[nv, k] = V_[q, k]
                VA[nv, k] = VA[q, k]
                VB[nv, k] = VB[q, k]
        nf, ok = _add_point(nv, V_, F, FN, FO, alive, nf, eps, vis, edges, -1, seen)
        if ok:
            nv += 1
    fbest = 0
    gap = np.inf
    omin = np.inf
    # the smallest support value met: h_K(m) >= depth for every unit m, whatever the polytope's state
    ub = np.inf
    uax = uay = uaz = ubx = uby = ubz = 0.0
    while True:
        fbest = -1
        omin = np.inf
        for f in range(nf):
            if FO[f] < omin:
                omin = FO[f]
                fbest = f
        mx, my, mz = FN[fbest, 0], FN[fbest, 1], FN[fbest, 2]
        ax, ay, az, ha = hull_support(V, NB, NO, sa, ea, Ma, mx, my, mz, ha)
        bx, by, bz, hb = hull_support(V, NB, NO, sb, eb, Mb, -mx, -my, -mz, hb)
        wx, wy, wz = ax - bx, ay - by, az - bz
        hw = mx * wx + my * wy + mz * wz
        if hw < ub:
            ub = hw
            uax, uay, uaz, ubx, uby, ubz = ax, ay, az, bx, by, bz
        gap = ub - omin
        if gap <= EPA_TOL or nv >= EPA_MAX_VERTS:
            break
        V_[nv, 0], V_[nv, 1], V_[nv, 2] = wx, wy, wz
        VA[nv, 0], VA[nv, 1], VA[nv, 2] = ax, ay, az
        VB[nv, 0], VB[nv, 1], VB[nv, 2] = bx, by, bz
        nf, ok = _add_point(nv, V_, F, FN, FO, alive, nf, eps, vis, edges, fbest, seen)
        if not ok:
            break
        nv += 1
    if not (gap <= EPA_TOL and omin >= 0.0):
        # not certified: the upper bound of the depth (never a shallower overlap than the truth)
        wa[0], wa[1], wa[2] = uax, uay, uaz
        wb[0], wb[1], wb[2] = ubx, uby, ubz
        return max(ub, 0.0)
    depth = FO[fbest]
    mx, my, mz = FN[fbest, 0], FN[fbest, 1], FN[fbest, 2]
    i, j, k = F[fbest, 0], F[fbest, 1], F[fbest, 2]
    px, py, pz = depth * mx, depth * my, depth * mz
    ax, ay, az = V_[i, 0] - px, V_[i, 1] - py, V_[i, 2] - pz
    bx, by, bz = V_[j, 0] - px, V_[j, 1] - py, V_[j, 2] - pz
    cx, cy, cz = V_[k, 0] - px, V_[k, 1] - py, V_[k, 2] - pz
    ai = mx * (by * cz - bz * cy) + my * (bz * cx - bx * cz) + mz * (bx * cy - by * cx)
    aj = mx * (cy * az - cz * ay) + my * (cz * ax - cx * az) + mz * (cx * ay - cy * ax)
    ak = mx * (ay * bz - az * by) + my * (az * bx - ax * bz) + mz * (ax * by - ay * bx)
    area = ai + aj + ak
    if area > 0.0:
        lu, lv, lw = ai / area, aj / area, ak / area
    else:
        lu, lv, lw = 1.0, 0.0, 0.0
    for q in range(3):
        wa[q] = lu * VA[i, q] + lv * VA[j, q] + lw * VA[k, q]
        wb[q] = lu * VB[i, q] + lv * VB[j, q] + lw * VB[k, q]
    return max(depth, 0.0)


@nb.njit(cache=True, error_model="numpy")
def geometry_pair_distance(V, NB, NO, off, center, radius, a, b, Ma, Mb, wa, wb) -> float:
    """Signed distance (GJK, or -EPA depth when overlapping) of packed geometries ``a``, ``b``."""
    cax, cay, caz = _center(center[a], Ma)
    cbx, cby, cbz = _center(center[b], Mb)
    intersecting, d = hull_gjk(V, NB, NO, off[a], off[a + 1], Ma, off[b], off[b + 1], Mb,
                               cbx - cax, cby - cay, cbz - caz, wa, wb)
    if not intersecting:
        return d
    scale = radius[a] + radius[b] + math.sqrt(cax * cax + cay * cay + caz * caz)
    return -hull_epa(V, NB, NO, off[a], off[a + 1], Ma, off[b], off[b + 1], Mb, scale, wa, wb)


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
