"""The paper's collision test (Section III), compiled: critical points, spheres, steps 1–8.

Capsule P is the circular capsule (or a sphere); capsule Q is a circular capsule, an elliptical
capsule, or an ellipsoid (an elliptical capsule of length 0, the paper's shoulder-girdle case).
Q's ends: ``q0`` = top = ``center + h z``, ``q1`` = bottom = ``center - h z``; P's ends
``p0 = center - h z``, ``p1 = center + h z``.

Steps (the paper's list, III.A):

1. critical points on P's axis line: ``p_c`` (eqs 3–5 for a circular Q, 9–11 for an elliptical
   Q), ``p_t`` and ``p_b`` (eq 6, or eqs 12–13);
2. distances ``d_i`` from each critical point to Q: for a circular Q ``d_c`` = |p_c - q_c| (the
   common perpendicular), ``d_t`` = |p_t - q0|, ``d_b`` = |p_b - q1|; for an elliptical Q ``d_c``
   is the distance from the projection of p_c to the ellipse (eqs 16–22), ``d_t``/``d_b`` the
   distance from p_t/p_b to the top/bottom ellipsoid (eqs 23–24);
3. all ``d_i > d_m``: no collision;
4. which critical points lie on P's segment;
5. such a point with ``d_i < d_m`` (for p_c also with its foot on Q's segment) is a collision;
6. P's end points against Q's three sections (cylinder: eq 14 or 16–22 with the foot on the
   segment, ends: eq 15 or 23–24);
7. all above ``d_m``: no collision; 8. otherwise collision.

``d_m = r_p + r_q`` for two circular capsules, ``r_p`` for an elliptical Q.

Where the paper is silent or misprinted, this implementation does the following (also in
:func:`paper_collide`):

* eq (4) as printed (``((p0 - q0) × u_q l_q)·n / n·n`` with unit ``n``) is not the closest point
  of the two lines (wrong sign and scale); the standard line–line formula it cites is used:
  ``μ_c = ((q0 - p0) × u_q)·(u_p × u_q) / |u_p × u_q|²``;
* step 5 prints ``d_i > d_m`` for a collision; ``d_i < d_m`` is meant and used;
* eq (21) tests ``F(k)`` at the closest point (always 0); the sign is taken from ``F(s)`` at the
  sphere centre, and a centre inside the ellipse gives a negative (signed) distance;
* parallel axes (``|u_p × u_q| ≤ 1e-12``, or ``α ≤ 1e-24/a²`` in eq 10): p_c has no unique value
  and is skipped; p_t, p_b and the end points still decide;
* "p_i lies on the segment" (``|p_i - p0| + |p_i - p1| = l_p``) is tested as ``0 ≤ μ ≤ l_p``;
  the cylinder section of an elliptical Q counts when the axial coordinate lies within it;
* the largest root of the quartic (18) / sextic (23–24) is the unique root of the rational form
  on ``t > -min(r_i²)``; it is found with Eberly's bisection (:mod:`.ellipse`), exactly;
  distances to the end ellipsoids are to the whole ellipsoids, as in the paper;
* pairs the paper does not define (sphere–sphere, and ellipsoid/elliptical capsule against
  ellipsoid/elliptical capsule) fall back to the exact signed distance's sign and value;
* the returned distance is ``min(valid d) - d_m`` over the distances the scheme computed up to
  its decision (at a step-3 exit: over ``d_c, d_t, d_b``); it is the paper's estimate, not exact.
"""

from __future__ import annotations

import math

from numba import njit

from ..shapes import P_A, P_B, P_C, P_CX, P_CY, P_CZ, P_HALF
from .ellipse import closest_point_ellipse, closest_point_ellipsoid

NAN = math.nan
# section codes: P: 0 cylinder, 1 end p0, 2 end p1, 3 sphere; Q: 0 cylinder, 1 top q0, 2 bottom q1
P_SECTIONS = ("cylinder", "end p0", "end p1", "sphere")
Q_SECTIONS = ("cylinder", "top q0", "bottom q1")


@njit(cache=True, error_model="numpy")
def _local(pq, x, y, z):
    """Coordinates of (x, y, z) in Q's frame with origin at Q's top end centre."""
    h = pq[P_HALF]
    rx = x - (pq[0] + h * pq[5])
    ry = y - (pq[1] + h * pq[8])
    rz = z - (pq[2] + h * pq[11])
    return (pq[3] * rx + pq[6] * ry + pq[9] * rz,
            pq[4] * rx + pq[7] * ry + pq[10] * rz,
            pq[5] * rx + pq[8] * ry + pq[11] * rz)


@njit(cache=True, error_model="numpy")
def _sphere_vs_q(circular, pq, sx, sy, sz):
    """Distances from a sphere centre to Q's three sections (III.C): (d_cyl, d_top, d_bot).

    ``d_cyl`` is NaN when the foot is not on Q's cylinder section (or Q has none).
    """
    h = pq[P_HALF]
    zx, zy, zz = pq[5], pq[8], pq[11]
    if circular:
        q0x, q0y, q0z = pq[0] + h * zx, pq[1] + h * zy, pq[2] + h * zz
        q1x, q1y, q1z = pq[0] - h * zx, pq[1] - h * zy, pq[2] - h * zz
        d_top = math.sqrt((sx - q0x) ** 2 + (sy - q0y) ** 2 + (sz - q0z) ** 2)  # eq 15
        d_bot = math.sqrt((sx - q1x) ** 2 + (sy - q1y) ** 2 + (sz - q1z) ** 2)
        d_cyl = NAN
        lq = 2.0 * h
        if lq > 0.0:
            tau = -((sx - q0x) * zx + (sy - q0y) * zy + (sz - q0z) * zz)  # along u_q = -z
            if 0.0 <= tau <= lq:
                ax, ay, az = sx - q0x, sy - q0y, sz - q0z
                bx, by, bz = sx - q1x, sy - q1y, sz - q1z
                cx = ay * bz - az * by
                cy = az * bx - ax * bz
                cz = ax * by - ay * bx
                d_cyl = math.sqrt(cx * cx + cy * cy + cz * cz) / lq  # eq 14
        return d_cyl, d_top, d_bot
    a, b, c = pq[P_A], pq[P_B], pq[P_C]
    lq = 2.0 * h
    x, y, z = _local(pq, sx, sy, sz)
    d_cyl = NAN
    if lq > 0.0 and -lq <= z <= 0.0:
        _, _, d_cyl = closest_point_ellipse(a, b, x, y)  # eqs 16-22, signed by F(s)
    _, _, _, d_top = closest_point_ellipsoid(a, b, c, x, y, z)  # eq 23
    _, _, _, d_bot = closest_point_ellipsoid(a, b, c, x, y, z + lq)  # eq 24
    return d_cyl, d_top, d_bot


@njit(cache=True, error_model="numpy")
def paper_details(kind_p, pp, kind_q, pq):
    """The paper's test with everything it computes; ``kind_p <= kind_q``, P a sphere or capsule.

    Returns a tuple ``(collision, distance, case, step, pc(3), pt(3), pb(3), d_c, d_t, d_b,
    d_p0(3), d_p1(3))`` where ``case = 3*P_section + Q_section`` (-1 for no collision), ``step`` the
    decision step (3, 5, 7, 8; 0 for the sphere test), critical points / distances NaN when not
    defined or not computed, and ``d_p0``/``d_p1`` the end-point distances to Q's (cylinder, top,
    bottom).
    """
    circular = kind_q == 1
    rp = pp[P_A]
    dm = rp + pq[P_A] if circular else rp
    nan3 = (NAN, NAN, NAN)
    if kind_p == 0:
        dcy, dto, dbo = _sphere_vs_q(circular, pq, pp[0], pp[1], pp[2])
        best = math.inf
        kbest = 0
        for k in range(3):
            d = dcy if k == 0 else (dto if k == 1 else dbo)
            if not math.isnan(d) and d < best:
                best = d
                kbest = k
        case = 9 + kbest if best < dm else -1
        return (best < dm, best - dm, case, 0, nan3, nan3, nan3, NAN, NAN, NAN,
                (dcy, dto, dbo), nan3)
    # capsule P
    hp = pp[P_HALF]
    upx, upy, upz = pp[5], pp[8], pp[11]
    lp = 2.0 * hp
    p0x, p0y, p0z = pp[0] - hp * upx, pp[1] - hp * upy, pp[2] - hp * upz
    hq = pq[P_HALF]
    lq = 2.0 * hq
    pc = nan3
    mu_c = NAN
    foot_ok = False
    if circular:
        q0x, q0y, q0z = pq[0] + hq * pq[5], pq[1] + hq * pq[8], pq[2] + hq * pq[11]
        q1x, q1y, q1z = pq[0] - hq * pq[5], pq[1] - hq * pq[8], pq[2] - hq * pq[11]
        uqx, uqy, uqz = -pq[5], -pq[8], -pq[11]  # from q0 to q1
        nx = upy * uqz - upz * uqy
        ny = upz * uqx - upx * uqz
        nz = upx * uqy - upy * uqx
        nn = nx * nx + ny * ny + nz * nz
        d_c = NAN
        if nn > 1e-24 and lq > 0.0:
            wx, wy, wz = q0x - p0x, q0y - p0y, q0z - p0z
            # mu = ((q0 - p0) x u_q) . n / |n|^2 ; nu = ((q0 - p0) x u_p) . n / |n|^2 (from q0)
            cx = wy * uqz - wz * uqy
            cy = wz * uqx - wx * uqz
            cz = wx * uqy - wy * uqx
            mu_c = (cx * nx + cy * ny + cz * nz) / nn
            cx = wy * upz - wz * upy
            cy = wz * upx - wx * upz
            cz = wx * upy - wy * upx
            nu = (cx * nx + cy * ny + cz * nz) / nn
            pc = (p0x + mu_c * upx, p0y + mu_c * upy, p0z + mu_c * upz)
            qcx, qcy, qcz = q0x + nu * uqx, q0y + nu * uqy, q0z + nu * uqz
            d_c = math.sqrt((pc[0] - qcx) ** 2 + (pc[1] - qcy) ** 2 + (pc[2] - qcz) ** 2)
            foot_ok = 0.0 <= nu <= lq
        mu_t = (q0x - p0x) * upx + (q0y - p0y) * upy + (q0z - p0z) * upz  # eq 6
        mu_b = (q1x - p0x) * upx + (q1y - p0y) * upy + (q1z - p0z) * upz
        pt = (p0x + mu_t * upx, p0y + mu_t * upy, p0z + mu_t * upz)
        pb = (p0x + mu_b * upx, p0y + mu_b * upy, p0z + mu_b * upz)
        d_t = math.sqrt((pt[0] - q0x) ** 2 + (pt[1] - q0y) ** 2 + (pt[2] - q0z) ** 2)
        d_b = math.sqrt((pb[P_CX] - q1x) ** 2 + (pb[P_CY] - q1y) ** 2 + (pb[P_CZ] - q1z) ** 2)
    else:
        a, b, c = pq[P_A], pq[P_B], pq[P_C]
        x0, y0, z0 = _local(pq, p0x, p0y, p0z)
        ux = pq[3] * upx + pq[6] * upy + pq[9] * upz
        uy = pq[4] * upx + pq[7] * upy + pq[10] * upz
        uz = pq[5] * upx + pq[8] * upy + pq[11] * upz
        ia2, ib2, ic2 = 1.0 / (a * a), 1.0 / (b * b), 1.0 / (c * c)
        d_c = NAN
        alpha = ux * ux * ia2 + uy * uy * ib2  # eq 9: F = alpha l^2 + beta l + gamma
        if lq > 0.0 and alpha > 1e-24 * ia2:
            beta = 2.0 * (x0 * ux * ia2 + y0 * uy * ib2)
            mu_c = -beta / (2.0 * alpha)  # eq 10
            pc = (p0x + mu_c * upx, p0y + mu_c * upy, p0z + mu_c * upz)  # eq 11
            zc = z0 + mu_c * uz
            _, _, d_c = closest_point_ellipse(a, b, x0 + mu_c * ux, y0 + mu_c * uy)
            foot_ok = -lq <= zc <= 0.0
        alpha3 = alpha + uz * uz * ic2
        beta_t = 2.0 * (x0 * ux * ia2 + y0 * uy * ib2 + z0 * uz * ic2)  # eq 12
        beta_b = 2.0 * (x0 * ux * ia2 + y0 * uy * ib2 + (z0 + lq) * uz * ic2)  # eq 13
        mu_t = -beta_t / (2.0 * alpha3)
        mu_b = -beta_b / (2.0 * alpha3)
        pt = (p0x + mu_t * upx, p0y + mu_t * upy, p0z + mu_t * upz)
        pb = (p0x + mu_b * upx, p0y + mu_b * upy, p0z + mu_b * upz)
        _, _, _, d_t = closest_point_ellipsoid(a, b, c, x0 + mu_t * ux, y0 + mu_t * uy, z0 + mu_t * uz)
        _, _, _, d_b = closest_point_ellipsoid(a, b, c, x0 + mu_b * ux, y0 + mu_b * uy,
                                               z0 + mu_b * uz + lq)
    # step 3
    mind = math.inf
    for d in (d_c, d_t, d_b):
        if not math.isnan(d) and d < mind:
            mind = d
    if mind > dm:
        return (False, mind - dm, -1, 3, pc, pt, pb, d_c, d_t, d_b, nan3, nan3)
    # steps 4-5
    best = math.inf
    case = -1
    bestcol = math.inf
    for k in range(3):
        d = d_c if k == 0 else (d_t if k == 1 else d_b)
        mu = mu_c if k == 0 else (mu_t if k == 1 else mu_b)
        if math.isnan(d) or not (0.0 <= mu <= lp):
            continue
        if k == 0 and not foot_ok:
            continue
        best = min(best, d)
        if d < dm and d < bestcol:
            bestcol = d
            case = k  # P cylinder (0) against Q section k
    if case >= 0:
        return (True, best - dm, case, 5, pc, pt, pb, d_c, d_t, d_b, nan3, nan3)
    # steps 6-8
    e0 = _sphere_vs_q(circular, pq, p0x, p0y, p0z)
    e1 = _sphere_vs_q(circular, pq, pp[0] + hp * upx, pp[1] + hp * upy, pp[2] + hp * upz)
    for j in range(2):
        ee = e0 if j == 0 else e1
        for k in range(3):
            d = ee[k]
            if math.isnan(d):
                continue
            best = min(best, d)
            if d < dm and d < bestcol:
                bestcol = d
                case = 3 * (1 + j) + k
    if case >= 0:
        return (True, best - dm, case, 8, pc, pt, pb, d_c, d_t, d_b, e0, e1)
    return (False, best - dm, -1, 7, pc, pt, pb, d_c, d_t, d_b, e0, e1)
