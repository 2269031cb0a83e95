"""EPA (expanding polytope) penetration depth of two intersecting packed shapes.

The polytope is an inner approximation of ``K = A - B`` built from support points; it starts as the
convex hull of the support points in the 6 axis directions (an octahedron; ``_ND`` = 14 or 26 adds
the cube's corner and edge directions; 6 needs fewer vertices in all: 41 instead of 58 on the Talos
overlaps, 10 instead of 19 µs) and grows by incremental convex hull: the face with the smallest
plane offset is expanded by the support point along its normal. Because every vertex lies in
``K``, the smallest face offset is a lower bound of the penetration depth ``min_|m|=1 h_K(m)``
and ``h_K(n)`` of that face an upper bound; the loop stops when they differ by at most
:data:`EPA_TOL` (1e-11 m) or after
:data:`EPA_MAX_VERTS` (400) vertices. The returned depth is the lower bound; the gap is returned too.
When the loop ends without that certificate (the vertex cap, or a new vertex that no face sees), the
smallest support value ``h_K(m)`` met is returned instead: an upper bound of the depth whatever state
the polytope is in, so an uncertified result can only overstate a penetration, never understate it
or turn it into a separation.
Faces with negative offsets (origin outside the starting polytope) are expanded first, so the
result stays correct when GJK's simplex is not a usable start.
:func:`epa_depth` is generic over the support mapping (as :mod:`.gjk`): :func:`epa` runs it on two
packed shapes, the exact tier (:mod:`elcaps.check.exact.kernels`) on two posed convex hulls.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .support import ShapeData, shape_scale, support_of

EPA_TOL = 1e-11
EPA_MAX_VERTS = 400
_ND = 6  # starting directions: 6 (axes), 14 (axes and corners) or 26 (and edges of a cube)
_MAX_FACES = 4 * EPA_MAX_VERTS
_TET_ABOVE = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]], dtype=np.int64)  # starting faces
_TET_BELOW = np.array([[0, 1, 2], [0, 3, 1], [1, 3, 2], [2, 3, 0]], dtype=np.int64)


@njit(cache=True, inline="always", error_model="numpy")  # (hot: once per new face; two call sites)
def _set_face(f, i, j, k, V, F, FN, FO, alive):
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
    # offset from the mean of the three vertices (less rounding for slivers)
    cx = (V[i, 0] + V[j, 0] + V[k, 0]) / 3.0
    cy = (V[i, 1] + V[j, 1] + V[k, 1]) / 3.0
    cz = (V[i, 2] + V[j, 2] + V[k, 2]) / 3.0
    FO[f] = nx * cx + ny * cy + nz * cz


@njit(cache=True, error_model="numpy")
def _link_all(F, FA, alive, nf):
    """Face adjacency ``FA[f, e]`` (the face across edge ``e`` of ``f``) of every live face, by
    search (used once, for the starting tetrahedron)."""
    for f in range(nf):
        for e in range(3):
            FA[f, e] = -1
            if not alive[f]:
                continue
            i = F[f, e]
            j = F[f, (e + 1) % 3]
            for g in range(nf):
                if g != f and alive[g]:
                    for e2 in range(3):
                        if F[g, e2] == j and F[g, (e2 + 1) % 3] == i:
                            FA[f, e] = g


@njit(cache=True, inline="always", error_model="numpy")  # (hot: once per EPA iteration)
def _add_point(nv, V, F, FN, FO, FA, alive, nf, eps, vis, edges, start, seen, vstart, vend):
    """Insert vertex ``nv`` (already stored in V) into the hull. Returns (new nf, ok).

    The faces that see the point are found by a flood fill over the face adjacency ``FA`` from
    ``start`` (a face the point lies above, or -1 to take the face it is farthest above), so that the
    removed region is connected and its boundary (the horizon) one closed loop, even when the point
    is nearly coplanar with several faces (flat-capped shapes make large nearly flat regions of
    ``A - B``): testing every face against ``eps`` on its own picked faces on both sides of such a
    region and left a hull with holes, whose offsets were then no bounds (issue 12). A horizon that
    is not one simple loop (a vertex starting two of its edges) is refused: (nf, False), hull intact.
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
    nvis = 1
    vis[0] = start
    seen[start] = True
    q = 0
    while q < nvis:
        f = vis[q]
        q += 1
        for e in range(3):
            g = FA[f, e]
            if g >= 0 and not seen[g] and FN[g, 0] * px + FN[g, 1] * py + FN[g, 2] * pz - FO[g] > eps:
                seen[g] = True
                vis[nvis] = g
                nvis += 1
    ne = 0
    simple = True
    for q in range(nvis):  # horizon: edges of visible faces whose neighbour is not visible
        f = vis[q]
        for e in range(3):
            g = FA[f, e]
            if g < 0 or not seen[g]:
                i = F[f, e]
                if vstart[i] >= 0:
                    simple = False
                vstart[i] = 0
                edges[ne, 0] = i
                edges[ne, 1] = F[f, (e + 1) % 3]
                edges[ne, 2] = g
                ne += 1
    for q in range(ne):
        vstart[edges[q, 0]] = -1
    if not simple or ne < 3:
        for q in range(nvis):
            seen[vis[q]] = False
        return nf, False
    for q in range(nvis):
        alive[vis[q]] = False
        FO[vis[q]] = np.inf
        seen[vis[q]] = False
    # reuse dead slots first
    slot = 0
    for q in range(ne):
        while slot < nf and alive[slot]:
            slot += 1
        if slot >= _MAX_FACES:
            return nf, False
        i, j, g = edges[q, 0], edges[q, 1], edges[q, 2]
        _set_face(slot, i, j, nv, V, F, FN, FO, alive)
        FA[slot, 0] = g
        if g >= 0:
            for e2 in range(3):
                if F[g, e2] == j and F[g, (e2 + 1) % 3] == i:
                    FA[g, e2] = slot
        vstart[i] = slot
        vend[j] = slot
        edges[q, 2] = slot
        if slot >= nf:
            nf = slot + 1
        slot += 1
    for q in range(ne):  # the new faces around the new vertex
        i, j, f = edges[q, 0], edges[q, 1], edges[q, 2]
        FA[f, 1] = vstart[j]  # across (j, nv): the new face on the horizon edge starting at j
        FA[f, 2] = vend[i]  # across (nv, i): the one on the horizon edge ending at i
    for q in range(ne):
        vstart[edges[q, 0]] = -1
        vend[edges[q, 1]] = -1
    return nf, True


@njit(cache=True, error_model="numpy")
def epa(pa, core_a, pb, core_b, wa, wb, normal):
    """Penetration depth of A (16,) into B (16,) (their cores if ``core_*``): :func:`epa_depth` on
    the shapes' supports. Same outputs."""
    scale = shape_scale(pa, core_a) + shape_scale(pb, core_b)
    return epa_depth(ShapeData(pa, core_a), ShapeData(pb, core_b), scale, wa, wb, normal)


@njit(cache=True, error_model="numpy")
def epa_depth(da, db, scale, wa, wb, normal):
    """Penetration depth of the intersecting sets described by ``da`` and ``db``
    (:func:`elcaps.geometry.narrowphase.support.support_of`, as :func:`.gjk.gjk_distance`).

    ``scale`` is a length bounding both sets (it sets the visibility tolerance 1e-13 ``scale``).
    Writes witness points ``wa``, ``wb`` (3,) and the unit ``normal`` (3,) (the direction of the
    smallest translation of B that separates, i.e. d(signed distance)/d(translation of B)).
    Returns ``(depth, gap, vertices)``: depth (lower bound; when uncertified the upper bound), gap =
    upper - lower bound.
    """
    V = np.empty((EPA_MAX_VERTS, 3))
    VA = np.empty((EPA_MAX_VERTS, 3))
    VB = np.empty((EPA_MAX_VERTS, 3))
    F = np.empty((_MAX_FACES, 3), dtype=np.int64)
    FN = np.empty((_MAX_FACES, 3))
    FO = np.empty(_MAX_FACES)
    alive = np.zeros(_MAX_FACES, dtype=np.bool_)
    vis = np.empty(_MAX_FACES, dtype=np.int64)
    edges = np.empty((_MAX_FACES, 3), dtype=np.int64)
    seen = np.zeros(_MAX_FACES, dtype=np.bool_)
    FA = np.empty((_MAX_FACES, 3), dtype=np.int64)
    vstart = np.full(EPA_MAX_VERTS, -1, dtype=np.int64)
    vend = np.full(EPA_MAX_VERTS, -1, dtype=np.int64)
    eps = 1e-13 * scale
    ha = -1
    hb = -1
    # starting directions: the _ND axis / corner / edge directions of a cube
    nd = 0
    D = np.empty((_ND, 3))
    for i in range(-1, 2):
        for j in range(-1, 2):
            for k in range(-1, 2):
                nz_ = (i != 0) + (j != 0) + (k != 0)
                if nz_ == 0 or (nz_ == 2 and _ND == 14) or (nz_ > 1 and _ND == 6):
                    continue
                s = 1.0 / math.sqrt(i * i + j * j + k * k)
                D[nd, 0], D[nd, 1], D[nd, 2] = i * s, j * s, k * s
                nd += 1
    for q in range(_ND):
        mx, my, mz = D[q, 0], D[q, 1], D[q, 2]
        ax, ay, az, ha = support_of(da, mx, my, mz, ha)
        bx, by, bz, hb = support_of(db, -mx, -my, -mz, hb)
        V[q, 0], V[q, 1], V[q, 2] = ax - bx, ay - by, az - bz
        VA[q, 0], VA[q, 1], VA[q, 2] = ax, ay, az
        VB[q, 0], VB[q, 1], VB[q, 2] = bx, by, bz
    # initial tetrahedron: 0 = direction (-1,-1,-1); farthest; farthest from line; from plane
    i0 = 0
    i1 = 0
    best = -1.0
    for q in range(_ND):
        d = (V[q, 0] - V[i0, 0]) ** 2 + (V[q, 1] - V[i0, 1]) ** 2 + (V[q, 2] - V[i0, 2]) ** 2
        if d > best:
            best = d
            i1 = q
    ux, uy, uz = V[i1, 0] - V[i0, 0], V[i1, 1] - V[i0, 1], V[i1, 2] - V[i0, 2]
    i2 = 0
    best = -1.0
    for q in range(_ND):
        wx, wy, wz = V[q, 0] - V[i0, 0], V[q, 1] - V[i0, 1], V[q, 2] - V[i0, 2]
        cx = uy * wz - uz * wy
        cy = uz * wx - ux * wz
        cz = ux * wy - uy * wx
        d = cx * cx + cy * cy + cz * cz
        if d > best:
            best = d
            i2 = q
    wx, wy, wz = V[i2, 0] - V[i0, 0], V[i2, 1] - V[i0, 1], V[i2, 2] - V[i0, 2]
    nx = uy * wz - uz * wy
    ny = uz * wx - ux * wz
    nz = ux * wy - uy * wx
    i3 = 0
    best = -1.0
    sgn = 0.0
    for q in range(_ND):
        d = (V[q, 0] - V[i0, 0]) * nx + (V[q, 1] - V[i0, 1]) * ny + (V[q, 2] - V[i0, 2]) * nz
        if abs(d) > best:
            best = abs(d)
            i3 = q
            sgn = d
    # reorder the vertex storage: put i0..i3 first, then the rest
    order = np.empty(_ND, dtype=np.int64)
    order[0], order[1], order[2], order[3] = i0, i1, i2, i3
    m = 4
    for q in range(_ND):
        if q != i0 and q != i1 and q != i2 and q != i3:
            order[m] = q
            m += 1
    T = V[:_ND].copy()
    TA = VA[:_ND].copy()
    TB = VB[:_ND].copy()
    for q in range(_ND):
        for k in range(3):
            V[q, k] = T[order[q], k]
            VA[q, k] = TA[order[q], k]
            VB[q, k] = TB[order[q], k]
    # (faces from a table, not literal indices: numba compiles a callee once per combination of
    # literal arguments)
    tet = _TET_ABOVE if sgn > 0.0 else _TET_BELOW  # vertex 3 above face (0,1,2): (0,2,1) winding
    for f in range(4):
        _set_face(f, tet[f, 0], tet[f, 1], tet[f, 2], V, F, FN, FO, alive)
    nf = 4
    nv = 4
    _link_all(F, FA, alive, nf)
    for q in range(4, _ND):
        if nv != q:
            for k in range(3):
                V[nv, k] = V[q, k]
                VA[nv, k] = VA[q, k]
                VB[nv, k] = VB[q, k]
        # (int(...): values, not literals, so that both calls share one compiled _add_point)
        nf, ok = _add_point(int(nv), V, F, FN, FO, FA, alive, int(nf), eps, vis, edges, int(-1),  # noqa: RUF046, UP018
                            seen, vstart, vend)
        if ok:
            nv += 1
    gap = np.inf
    fbest = 0
    # the smallest support value seen: h_K(m) >= depth for every unit m (an upper bound that
    # holds whatever happened to the polytope), with its direction and support points
    ub = np.inf
    ubx = uby = ubz = 0.0
    uax = uay = uaz = ubbx = ubby = ubbz = 0.0
    while True:
        fbest = -1
        omin = np.inf
        for f in range(nf):
            if FO[f] < omin:
                omin = FO[f]
                fbest = f
        mx, my, mz = FN[fbest, 0], FN[fbest, 1], FN[fbest, 2]
        ax, ay, az, ha = support_of(da, mx, my, mz, ha)
        bx, by, bz, hb = support_of(db, -mx, -my, -mz, hb)
        wx, wy, wz = ax - bx, ay - by, az - bz
        hw = mx * wx + my * wy + mz * wz
        if hw < ub:
            ub = hw
            ubx, uby, ubz = mx, my, mz
            uax, uay, uaz, ubbx, ubby, ubbz = ax, ay, az, bx, by, bz
        gap = ub - omin
        if gap <= EPA_TOL or nv >= EPA_MAX_VERTS:
            break
        V[nv, 0], V[nv, 1], V[nv, 2] = wx, wy, wz
        VA[nv, 0], VA[nv, 1], VA[nv, 2] = ax, ay, az
        VB[nv, 0], VB[nv, 1], VB[nv, 2] = bx, by, bz
        nf, ok = _add_point(int(nv), V, F, FN, FO, FA, alive, int(nf), eps, vis, edges, int(fbest), seen, vstart,
                            vend)
        if not ok:
            break
        nv += 1
    if not (gap <= EPA_TOL and omin >= 0.0):
        # not certified (vertex cap, or a degenerate insertion): return the upper bound of the depth
        # (a signed distance at most the true one, never a missed or shallower overlap)
        normal[0], normal[1], normal[2] = ubx, uby, ubz
        wa[0], wa[1], wa[2] = uax, uay, uaz
        wb[0], wb[1], wb[2] = ubbx, ubby, ubbz
        return ub, gap, nv
    # witnesses: barycentric coordinates of the projection of the origin on the best face
    depth = FO[fbest]
    mx, my, mz = FN[fbest, 0], FN[fbest, 1], FN[fbest, 2]
    i, j, k = F[fbest, 0], F[fbest, 1], F[fbest, 2]
    px, py, pz = depth * mx, depth * my, depth * mz
    # signed areas with cross products against the unit normal (error ~ eps/sin of the face's
    # smallest angle, not eps/sin² as with the Gram determinant): faces near convergence are slivers
    ax, ay, az = V[i, 0] - px, V[i, 1] - py, V[i, 2] - pz
    bx, by, bz = V[j, 0] - px, V[j, 1] - py, V[j, 2] - pz
    cx, cy, cz = V[k, 0] - px, V[k, 1] - py, V[k, 2] - pz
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
    # K = A - B; the minimiser m of h_K is the direction that increases the distance when B moves.
    normal[0], normal[1], normal[2] = mx, my, mz
    return depth, gap, nv
