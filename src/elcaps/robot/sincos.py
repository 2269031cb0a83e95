"""Sine and cosine of one angle together, branch free (numba, inlined): the joint angles of the kinematics.

``np.sin`` and ``np.cos`` are two calls into the C library, about 19 ns for both on the project's
sandbox; every revolute joint of every configuration pays them. :func:`sincos` reduces the angle to
``r`` in [-π/4, π/4] by Cody–Waite (``x = k·π/2 + r``, π/2 split into three parts of 33 bits, so that
``k·part`` is exact for ``|x| < 1e5``), evaluates fdlibm's minimax kernels ``__kernel_sin`` and
``__kernel_cos`` on ``r``, and picks the quadrant by selects rather than branches (the quadrant of a
random angle is a coin toss): about 8 ns for both. Against ``np.sin`` / ``np.cos``: at most 2 ulp
apart, equal in about 85 % of the values; within about 1e-14 of a multiple of π/2 a value near 0 can
be a few ulp off, by less than 1e-27 absolute (the reduction's error; tests/test_kinematics.py).
Angles with ``|x| >= 1e5`` (and non-finite ones) go to ``np.sin`` / ``np.cos``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

# fdlibm k_sin.c / k_cos.c
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
# fdlibm e_rem_pio2.c: 2/π, and π/2 in three parts of 33 bits
_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_1, _PIO2_2, _PIO2_3 = 1.57079632673412561417e+00, 6.07710050630396597660e-11, 2.02226624871116645580e-21
REDUCE_MAX = 1e5  # |x| from which np.sin / np.cos are used


@nb.njit(cache=True, inline="always")
def sincos(x):
    """``(sin x, cos x)`` of a float64 angle in radians."""
    if not abs(x) < REDUCE_MAX:
        return np.sin(x), np.cos(x)
    k = np.floor(x * _INV_PIO2 + 0.5)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    s = r + z * r * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    w = 1.0 - 0.5 * z
    c = w + (((1.0 - w) - 0.5 * z) + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6))))))
    n = np.int64(k)  # quadrant: (sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s) for n mod 4 = 0, 1, 2, 3
    odd = (n & 1) != 0
    sin_r = c if odd else s
    cos_r = s if odd else c
    return (1.0 - 2.0 * ((n >> 1) & 1)) * sin_r, (1.0 - 2.0 * (((n + 1) >> 1) & 1)) * cos_r


__all__ = ["REDUCE_MAX", "sincos"]
