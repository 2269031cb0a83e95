"""Closest points on an ellipse and an ellipsoid to a point (Eberly's robust bisection).

D. Eberly, "Distance from a Point to an Ellipse, an Ellipsoid, or a Hyperellipsoid" (Geometric
Tools, 2013). The closest point ``x`` to ``y`` satisfies ``x_i = r_i y_i / (s + r_i)`` for the
unique root ``s`` of a monotone function, found by bisection on a bracket that is valid for points
inside (``s`` in ``[z_last - 1, 0]``), outside (``[0, |r∘z| - 1]``) and on the surface; the
degenerate cases (a coordinate equal to zero, equal semi-axes) are handled explicitly. Bisection
runs until the bracket is narrower than 2^-52·(s + 1) (``x_i = r_i y_i/(s + r_i)`` is then exact
to rounding since ``s + r_i ≥ s + 1``), also for a ≈ b and b/a = 0.05.
"""

from __future__ import annotations

import math

from numba import njit

_MAX_BISECT = 1100
# stop when the bracket is below 2^-52 of s + 1 (>= s + r_i): x_i = r_i y_i / (s + r_i) is then
# exact to rounding; without it bisection near s = 0 would run on into subnormal numbers
_REL = 2.220446049250313e-16


@njit(cache=True, error_model="numpy")
def _root2(r0, z0, z1, g):
    n0 = r0 * z0
    s0 = z1 - 1.0
    s1 = 0.0 if g < 0.0 else math.hypot(n0, z1) - 1.0
    s = 0.0
    for _ in range(_MAX_BISECT):
        s = 0.5 * (s0 + s1)
        if s == s0 or s == s1 or s1 - s0 <= _REL * (s0 + 1.0):
            break
        q0 = n0 / (s + r0)
        q1 = z1 / (s + 1.0)
        gg = q0 * q0 + q1 * q1 - 1.0
        if gg > 0.0:
            s0 = s
        elif gg < 0.0:
            s1 = s
        else:
            break
    return s


@njit(cache=True, error_model="numpy")
def _ellipse_quadrant(e0, e1, y0, y1):
    """Closest point (x0, x1) and distance for e0 >= e1 > 0, y0, y1 >= 0."""
    if y1 > 0.0:
        if y0 > 0.0:
            z0 = y0 / e0
            z1 = y1 / e1
            g = z0 * z0 + z1 * z1 - 1.0
            if g != 0.0:
                r0 = (e0 / e1) ** 2
                sb = _root2(r0, z0, z1, g)
                x0 = r0 * y0 / (sb + r0)
                x1 = y1 / (sb + 1.0)
                return x0, x1, math.hypot(x0 - y0, x1 - y1)
            return y0, y1, 0.0
        return 0.0, e1, abs(y1 - e1)
    numer0 = e0 * y0
    denom0 = e0 * e0 - e1 * e1
    if numer0 < denom0:
        xde0 = numer0 / denom0
        x0 = e0 * xde0
        x1 = e1 * math.sqrt(max(0.0, 1.0 - xde0 * xde0))
        return x0, x1, math.hypot(x0 - y0, x1)
    return e0, 0.0, abs(y0 - e0)


@njit(cache=True, error_model="numpy")
def closest_point_ellipse(a, b, y0, y1):
    """Closest point on the ellipse ``(x/a)² + (y/b)² = 1`` to ``(y0, y1)``.

    Returns ``(x0, x1, signed_distance)``: negative inside, zero on, positive outside.
    """
    s0 = 1.0 if y0 >= 0.0 else -1.0
    s1 = 1.0 if y1 >= 0.0 else -1.0
    u0 = abs(y0)
    u1 = abs(y1)
    if a >= b:
        x0, x1, d = _ellipse_quadrant(a, b, u0, u1)
    else:
        x1, x0, d = _ellipse_quadrant(b, a, u1, u0)
    inside = (y0 / a) ** 2 + (y1 / b) ** 2 < 1.0
    return s0 * x0, s1 * x1, (-d if inside else d)


@njit(cache=True, error_model="numpy")
def _root3(r0, r1, z0, z1, z2, g):
    n0 = r0 * z0
    n1 = r1 * z1
    s0 = z2 - 1.0
    s1 = 0.0 if g < 0.0 else math.sqrt(n0 * n0 + n1 * n1 + z2 * z2) - 1.0
    s = 0.0
    for _ in range(_MAX_BISECT):
        s = 0.5 * (s0 + s1)
        if s == s0 or s == s1 or s1 - s0 <= _REL * (s0 + 1.0):
            break
        q0 = n0 / (s + r0)
        q1 = n1 / (s + r1)
        q2 = z2 / (s + 1.0)
        gg = q0 * q0 + q1 * q1 + q2 * q2 - 1.0
        if gg > 0.0:
            s0 = s
        elif gg < 0.0:
            s1 = s
        else:
            break
    return s


@njit(cache=True, error_model="numpy")
def _ellipsoid_octant(e0, e1, e2, y0, y1, y2):
    """Closest point and distance for e0 >= e1 >= e2 > 0 and y >= 0 (Eberly's case analysis)."""
    if y2 > 0.0:
        if y1 > 0.0:
            if y0 > 0.0:
                z0 = y0 / e0
                z1 = y1 / e1
                z2 = y2 / e2
                g = z0 * z0 + z1 * z1 + z2 * z2 - 1.0
                if g != 0.0:
                    r0 = (e0 / e2) ** 2
                    r1 = (e1 / e2) ** 2
                    sb = _root3(r0, r1, z0, z1, z2, g)
                    x0 = r0 * y0 / (sb + r0)
                    x1 = r1 * y1 / (sb + r1)
                    x2 = y2 / (sb + 1.0)
                    d = math.sqrt((x0 - y0) ** 2 + (x1 - y1) ** 2 + (x2 - y2) ** 2)
                    return x0, x1, x2, d
                return y0, y1, y2, 0.0
            x1, x2, d = _ellipse_quadrant(e1, e2, y1, y2)
            return 0.0, x1, x2, d
        if y0 > 0.0:
            x0, x2, d = _ellipse_quadrant(e0, e2, y0, y2)
            return x0, 0.0, x2, d
        return 0.0, 0.0, e2, abs(y2 - e2)
    denom0 = e0 * e0 - e2 * e2
    denom1 = e1 * e1 - e2 * e2
    numer0 = e0 * y0
    numer1 = e1 * y1
    if numer0 < denom0 and numer1 < denom1:
        xde0 = numer0 / denom0
        xde1 = numer1 / denom1
        discr = 1.0 - xde0 * xde0 - xde1 * xde1
        if discr > 0.0:
            x0 = e0 * xde0
            x1 = e1 * xde1
            x2 = e2 * math.sqrt(discr)
            return x0, x1, x2, math.sqrt((x0 - y0) ** 2 + (x1 - y1) ** 2 + x2 * x2)
    x0, x1, d = _ellipse_quadrant(e0, e1, y0, y1)
    return x0, x1, 0.0, d


@njit(cache=True, error_model="numpy")
def closest_point_ellipsoid(a, b, c, y0, y1, y2):
    """Closest point on the ellipsoid ``Σ (x_i/r_i)² = 1`` (axis aligned) to ``(y0, y1, y2)``.

    Returns ``(x0, x1, x2, signed_distance)``: negative inside, zero on, positive outside.
    """
    s0 = 1.0 if y0 >= 0.0 else -1.0
    s1 = 1.0 if y1 >= 0.0 else -1.0
    s2 = 1.0 if y2 >= 0.0 else -1.0
    # sort the axes in decreasing order: i0 >= i1 >= i2 (float tuples whatever the argument types)
    e = (a * 1.0, b * 1.0, c * 1.0)
    u = (abs(y0) * 1.0, abs(y1) * 1.0, abs(y2) * 1.0)
    i0, i1, i2 = 0, 1, 2
    if e[i0] < e[i1]:
        i0, i1 = i1, i0
    if e[i1] < e[i2]:
        i1, i2 = i2, i1
    if e[i0] < e[i1]:
        i0, i1 = i1, i0
    x0, x1, x2, d = _ellipsoid_octant(e[i0], e[i1], e[i2], u[i0], u[i1], u[i2])
    out0 = 0.0
    out1 = 0.0
    out2 = 0.0
    for k in range(3):
        idx = i0 if k == 0 else (i1 if k == 1 else i2)
        val = x0 if k == 0 else (x1 if k == 1 else x2)
        if idx == 0:
            out0 = val
        elif idx == 1:
            out1 = val
        else:
            out2 = val
    inside = (y0 / a) ** 2 + (y1 / b) ** 2 + (y2 / c) ** 2 < 1.0
    return s0 * out0, s1 * out1, s2 * out2, (-d if inside else d)
