"""Support functions of the packed shapes (ellipsoid swept along a segment).

Packed layout ``[center(0:3), rotation row-major(3:12), a, b, c, half_length]``. ``core=True`` drops
the ellipsoid and returns the support of the segment only (the core of a sphere or a capsule, whose
radius is added back by the caller, as coal does for its swept-sphere shapes).
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always", error_model="numpy")
def support(p, core, mx, my, mz):
    """Farthest point of the shape ``p`` (16,) in direction ``m`` -> (x, y, z)."""
    zx = p[5]
    zy = p[8]
    zz = p[11]
    dz = mx * zx + my * zy + mz * zz
    hs = p[15] if dz >= 0.0 else -p[15]
    x = p[0] + hs * zx
    y = p[1] + hs * zy
    z = p[2] + hs * zz
    if not core:
        l0 = p[3] * mx + p[6] * my + p[9] * mz
        l1 = p[4] * mx + p[7] * my + p[10] * mz
        a2 = p[12] * p[12]
        b2 = p[13] * p[13]
        c2 = p[14] * p[14]
        s0 = a2 * l0
        s1 = b2 * l1
        s2 = c2 * dz
        nrm = math.sqrt(s0 * l0 + s1 * l1 + s2 * dz)
        if nrm > 0.0:
            s0 /= nrm
            s1 /= nrm
            s2 /= nrm
            x += p[3] * s0 + p[4] * s1 + p[5] * s2
            y += p[6] * s0 + p[7] * s1 + p[8] * s2
            z += p[9] * s0 + p[10] * s1 + p[11] * s2
    return x, y, z


@njit(cache=True, inline="always", error_model="numpy")
def support_value(p, core, mx, my, mz) -> float:
    """Support function h(m) = max over the shape of m·x."""
    x, y, z = support(p, core, mx, my, mz)
    return mx * x + my * y + mz * z


@njit(cache=True, error_model="numpy")
def shape_scale(p, core) -> float:
    """A length that bounds the shape's size: |center| excluded, half length + largest semi-axis."""
    if core:
        return p[15]
    return p[15] + max(p[12], max(p[13], p[14]))
