"""GJK distance between two packed shapes (or their cores) on support functions.

The Minkowski difference ``K = A - B`` is explored with the support mapping
``s_K(d) = s_A(d) - s_B(-d)``; the simplex is reduced with Ericson's closest-point-on-simplex
regions (vertex, edge, face, tetrahedron). Stopping rule: the duality gap between the upper bound
``|v|`` and the lower bound ``v·w/|v|`` is at most :data:`GJK_TOL` (1e-11 m), or no progress is made
(``|v|²`` does not decrease by more than a relative 1e-15), or :data:`GJK_MAX_ITER` (256)
iterations. ``|v| ≤`` :data:`INTERSECT_TOL` (1e-12 m) or a tetrahedron containing the origin means
the two sets intersect; the caller then runs EPA. Witness points are the barycentric combinations
of the simplex's support points, so ``|wa - wb| = |v|`` exactly and both lie within the duality gap
of their surfaces.

The loops are generic over the support mapping: :func:`gjk_distance` and :func:`gjk_within` take,
per set, its ``data`` (a registered ``NamedTuple``) and call
:func:`elcaps.geometry.narrowphase.support.support_of`, resolved at compile time on its class. The
packed shapes pass :class:`~elcaps.geometry.narrowphase.support.ShapeData` (:func:`gjk`,
:func:`gjk_overlap`); the exact tier its posed convex hulls
(:class:`elcaps.check.exact.kernels.HullData`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...kernel_memory import stack_empty_2d, stack_zeros_1d
from ..shapes import P_CX, P_CY, P_CZ
from .support import ShapeData, support_of

GJK_TOL = 1e-11
GJK_MAX_ITER = 256
INTERSECT_TOL = 1e-12


@njit(cache=True, inline="always", error_model="numpy")
def _dot(ax, ay, az, bx, by, bz):
    return ax * bx + ay * by + az * bz


@njit(cache=True, error_model="numpy")
def triangle_closest(ax, ay, az, bx, by, bz, cx, cy, cz):
    """Barycentric weights (u, v, w) of the point of triangle abc closest to the origin.

    Weights of vertices outside the closest feature are exactly 0.
    """
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    d1 = -_dot(abx, aby, abz, ax, ay, az)
    d2 = -_dot(acx, acy, acz, ax, ay, az)
    if d1 <= 0.0 and d2 <= 0.0:
        return 1.0, 0.0, 0.0
    d3 = -_dot(abx, aby, abz, bx, by, bz)
    d4 = -_dot(acx, acy, acz, bx, by, bz)
    if d3 >= 0.0 and d4 <= d3:
        return 0.0, 1.0, 0.0
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        return 1.0 - v, v, 0.0
    d5 = -_dot(abx, aby, abz, cx, cy, cz)
    d6 = -_dot(acx, acy, acz, cx, cy, cz)
    if d6 >= 0.0 and d5 <= d6:
        return 0.0, 0.0, 1.0
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        return 1.0 - w, 0.0, w
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return 0.0, 1.0 - w, w
    den = va + vb + vc
    if den == 0.0:  # degenerate: fall back to the vertex nearest the origin
        da = _dot(ax, ay, az, ax, ay, az)
        db = _dot(bx, by, bz, bx, by, bz)
        dc = _dot(cx, cy, cz, cx, cy, cz)
        if da <= db and da <= dc:
            return 1.0, 0.0, 0.0
        if db <= dc:
            return 0.0, 1.0, 0.0
        return 0.0, 0.0, 1.0
    v = vb / den
    w = vc / den
    return 1.0 - v - w, v, w


@njit(cache=True, inline="always", error_model="numpy")  # (hot: once per GJK iteration)
def _reduce(n, W, WA, WB, lam):
    """Closest point of the simplex W[:n] to the origin; compacts the simplex in place.

    Returns the new size (4 means the origin is inside the tetrahedron).
    """
    if n == 1:
        lam[0] = 1.0
        return 1
    if n == 2:
        abx = W[1, 0] - W[0, 0]
        aby = W[1, 1] - W[0, 1]
        abz = W[1, 2] - W[0, 2]
        den = abx * abx + aby * aby + abz * abz
        t = 0.0 if den == 0.0 else -(W[0, 0] * abx + W[0, 1] * aby + W[0, 2] * abz) / den
        if t <= 0.0:
            lam[0] = 1.0
            return 1
        if t >= 1.0:
            for k in range(3):
                W[0, k] = W[1, k]
                WA[0, k] = WA[1, k]
                WB[0, k] = WB[1, k]
            lam[0] = 1.0
            return 1
        lam[0] = 1.0 - t
        lam[1] = t
        return 2
    if n == 3:
        u, v, w = triangle_closest(W[0, 0], W[0, 1], W[0, 2], W[1, 0], W[1, 1], W[1, 2],
                                   W[2, 0], W[2, 1], W[2, 2])
        lam[0], lam[1], lam[2] = u, v, w
        return _compact(3, W, WA, WB, lam)
    # tetrahedron: faces (0,1,2|3), (0,2,3|1), (0,3,1|2), (1,3,2|0)
    best = np.inf
    bu = stack_zeros_1d(4)
    found = False
    for f in range(4):
        if f == 0:
            i, j, k, o = 0, 1, 2, 3
        elif f == 1:
            i, j, k, o = 0, 2, 3, 1
        elif f == 2:
            i, j, k, o = 0, 3, 1, 2
        else:
            i, j, k, o = 1, 3, 2, 0
        e1x, e1y, e1z = W[j, 0] - W[i, 0], W[j, 1] - W[i, 1], W[j, 2] - W[i, 2]
        e2x, e2y, e2z = W[k, 0] - W[i, 0], W[k, 1] - W[i, 1], W[k, 2] - W[i, 2]
        nx = e1y * e2z - e1z * e2y
        ny = e1z * e2x - e1x * e2z
        nz = e1x * e2y - e1y * e2x
        sp = -(W[i, 0] * nx + W[i, 1] * ny + W[i, 2] * nz)
        so = (W[o, 0] - W[i, 0]) * nx + (W[o, 1] - W[i, 1]) * ny + (W[o, 2] - W[i, 2]) * nz
        if sp * so < 0.0 or so == 0.0:
            found = True
            u, v, w = triangle_closest(W[i, 0], W[i, 1], W[i, 2], W[j, 0], W[j, 1], W[j, 2],
                                       W[k, 0], W[k, 1], W[k, 2])
            px = u * W[i, 0] + v * W[j, 0] + w * W[k, 0]
            py = u * W[i, 1] + v * W[j, 1] + w * W[k, 1]
            pz = u * W[i, 2] + v * W[j, 2] + w * W[k, 2]
            d = px * px + py * py + pz * pz
            if d < best:
                best = d
                bu[:] = 0.0
                bu[i] = u
                bu[j] = v
                bu[k] = w
    if not found:
        return 4
    for q in range(4):
        lam[q] = bu[q]
    return _compact(4, W, WA, WB, lam)


@njit(cache=True, inline="always", error_model="numpy")  # (hot: once per GJK iteration)
def _compact(n, W, WA, WB, lam):
    m = 0
    for q in range(n):
        if lam[q] > 0.0:
            if m != q:
                for k in range(3):
                    W[m, k] = W[q, k]
                    WA[m, k] = WA[q, k]
                    WB[m, k] = WB[q, k]
                lam[m] = lam[q]
            m += 1
    if m == 0:
        lam[0] = 1.0
        m = 1
    return m


@njit(cache=True, error_model="numpy")
def gjk_distance(da, db, dx, dy, dz, wa, wb):
    """Distance between the sets described by ``da`` and ``db`` (:func:`support_of`).

    ``d`` is the first search direction (any vector; B's centre minus A's is good). Writes the witness
    points into ``wa`` (3,) and ``wb`` (3,). Returns ``(intersecting, distance, iterations)``; when
    ``intersecting`` the distance is 0 and the witnesses are meaningless.
    """
    W = stack_empty_2d(4, 3)  # (on the stack: no allocation, elcaps/kernel_memory.py)
    WA = stack_empty_2d(4, 3)
    WB = stack_empty_2d(4, 3)
    lam = stack_zeros_1d(4)
    if dx * dx + dy * dy + dz * dz == 0.0:
        dx = 1.0
    ax, ay, az, ha = support_of(da, dx, dy, dz, -1)
    bx, by, bz, hb = support_of(db, -dx, -dy, -dz, -1)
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
    it = 0
    for it in range(GJK_MAX_ITER):
        vv = vx * vx + vy * vy + vz * vz
        if vv <= INTERSECT_TOL * INTERSECT_TOL:
            return True, 0.0, it
        ax, ay, az, ha = support_of(da, -vx, -vy, -vz, ha)
        bx, by, bz, hb = support_of(db, vx, vy, vz, hb)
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
            return True, 0.0, it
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
        return True, 0.0, it
    return False, d, it


@njit(cache=True, inline="always", error_model="numpy")
def _within(d, margin) -> bool:
    return d < margin or d <= INTERSECT_TOL


@njit(cache=True, error_model="numpy")
def gjk_within(da, db, dx, dy, dz, margin, ha, hb):
    """Whether dist(A, B) < ``margin`` (or ≤ :data:`INTERSECT_TOL`), GJK with early exit.

    A, B: the sets described by ``da``, ``db`` (:func:`support_of`); ``d`` the first search
    direction (B's centre minus A's, or a direction that separated them before); ``ha``, ``hb`` the
    supports' starting hints (-1: none). Stops as soon as the lower bound ``v·w/|v|`` exceeds
    ``margin`` (``margin = 0``: a plane normal to ``v`` separates) or the upper bound ``|v|`` falls
    below it, which away from contact takes few iterations.

    Returns ``(within, vx, vy, vz, ha, hb)``: the last direction ``v`` (a point of A - B; when not
    within, ``-v`` points from A towards B and separates them) and the last support hints.
    """
    W = stack_empty_2d(4, 3)  # (on the stack: no allocation, elcaps/kernel_memory.py)
    WA = stack_empty_2d(4, 3)
    WB = stack_empty_2d(4, 3)
    lam = stack_zeros_1d(4)
    if dx * dx + dy * dy + dz * dz == 0.0:
        dx = 1.0
    ax, ay, az, ha = support_of(da, dx, dy, dz, ha)
    bx, by, bz, hb = support_of(db, -dx, -dy, -dz, hb)
    W[0, 0], W[0, 1], W[0, 2] = ax - bx, ay - by, az - bz
    n = 1
    lam[0] = 1.0
    vx, vy, vz = W[0, 0], W[0, 1], W[0, 2]
    best = vx * vx + vy * vy + vz * vz
    for _ in range(GJK_MAX_ITER):
        vv = vx * vx + vy * vy + vz * vz
        if vv <= INTERSECT_TOL * INTERSECT_TOL:
            return True, vx, vy, vz, ha, hb
        nv = math.sqrt(vv)
        if nv < margin:
            return True, vx, vy, vz, ha, hb
        ax, ay, az, ha = support_of(da, -vx, -vy, -vz, ha)
        bx, by, bz, hb = support_of(db, vx, vy, vz, hb)
        wx, wy, wz = ax - bx, ay - by, az - bz
        vw = vx * wx + vy * wy + vz * wz
        if vw > margin * nv:
            return False, vx, vy, vz, ha, hb
        if vv - vw <= GJK_TOL * nv:
            return nv < margin, vx, vy, vz, ha, hb
        dup = False
        for q in range(n):
            if W[q, 0] == wx and W[q, 1] == wy and W[q, 2] == wz:
                dup = True
        if dup:
            return nv < margin, vx, vy, vz, ha, hb
        W[n, 0], W[n, 1], W[n, 2] = wx, wy, wz
        n = _reduce(n + 1, W, WA, WB, lam)
        if n == 4:
            return True, vx, vy, vz, ha, hb
        vx = vy = vz = 0.0
        for q in range(n):
            vx += lam[q] * W[q, 0]
            vy += lam[q] * W[q, 1]
            vz += lam[q] * W[q, 2]
        nn = vx * vx + vy * vy + vz * vz
        if nn >= best * (1.0 - 1e-15):
            return _within(math.sqrt(min(best, nn)), margin), vx, vy, vz, ha, hb
        best = nn
    return _within(math.sqrt(best), margin), vx, vy, vz, ha, hb


@njit(cache=True, error_model="numpy")
def gjk(pa, core_a, pb, core_b, wa, wb):
    """Distance between shape A (16,) and shape B (16,) (their cores if ``core_*``).

    Writes the witness points into ``wa`` (3,) and ``wb`` (3,). Returns ``(intersecting, distance,
    iterations)`` (:func:`gjk_distance` on the shapes' supports, first direction: the centres').
    """
    return gjk_distance(ShapeData(pa, core_a), ShapeData(pb, core_b), pb[P_CX] - pa[P_CX], pb[P_CY] - pa[P_CY],
                        pb[P_CZ] - pa[P_CZ], wa, wb)


@njit(cache=True, error_model="numpy")
def gjk_overlap(pa, core_a, pb, core_b, margin) -> bool:
    """Whether dist(A, B) < ``margin`` (A, B (16,), their cores if ``core_*``): :func:`gjk_within`.

    With ``margin`` = the sum of the core radii this is the collision decision ``signed distance < 0``.
    """
    return gjk_within(ShapeData(pa, core_a), ShapeData(pb, core_b), pb[P_CX] - pa[P_CX], pb[P_CY] - pa[P_CY],
                      pb[P_CZ] - pa[P_CZ], margin, -1, -1)[0]
