"""Support functions of the packed shapes (ellipsoid swept along a segment).

Packed layout ``[center(0:3), rotation row-major(3:12), a, b, c, half_length]``. ``core=True`` drops
the ellipsoid and returns the support of the segment only (the core of a sphere or a capsule, whose
radius is added back by the caller, as coal does for its swept-sphere shapes).

The generic GJK / EPA (:func:`elcaps.geometry.narrowphase.gjk.gjk_distance`, ``gjk_within``,
:func:`elcaps.geometry.narrowphase.epa.epa_depth`) call :func:`support_of` ``(data, mx, my, mz, hint)
-> (x, y, z, hint)``, which numba resolves at compile time on the class of ``data`` (a
``NamedTuple`` registered with :func:`register_support`): a direct, inlined call, no function
pointer. ``hint`` is an int a support may start its search from (a hull's last vertex; the shapes
ignore it). :class:`ShapeData` ``(p, core)`` is the packed shapes' data; the exact tier registers
its convex hulls (:class:`elcaps.check.exact.kernels.HullData`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numba import njit, types
from numba.core.errors import NumbaIRAssumptionWarning
from numba.extending import overload

from ..shapes import (
    P_A,
    P_B,
    P_C,
    P_CX,
    P_CY,
    P_CZ,
    P_HALF,
    P_R00,
    P_R01,
    P_R02,
    P_R10,
    P_R11,
    P_R12,
    P_R20,
    P_R21,
    P_R22,
)

_PYTHON_SUPPORTS: dict[type, Callable[..., Any]] = {}

# numba's ``overload(inline="always")`` versions the variables of a function it inlines at several
# call sites without adding them to the caller's scope, and its SSA pass then warns (an internal
# "pedantic check"; numba issues 7802, 9489: the compiled code is right). Silenced for elcaps' own
# source lines only; the tests check the inlined kernels against coal and exact references.
warnings.filterwarnings("ignore", category=NumbaIRAssumptionWarning, module=r".*[/\\]elcaps[/\\]")


def support_of(data: Any, mx: float, my: float, mz: float, hint: int) -> tuple[float, float, float, int]:
    """Support point of the set described by ``data`` in direction ``m`` -> (x, y, z, hint).

    Compiled code resolves it on ``type(data)`` at compile time (:func:`register_support`); called
    from Python it dispatches on the same registry.
    """
    return _PYTHON_SUPPORTS[type(data)](data, mx, my, mz, hint)


def register_support(cls: type, fn: Callable[..., Any]) -> None:
    """Make :func:`support_of` run ``fn(data, mx, my, mz, hint)`` for ``data`` of the ``NamedTuple``
    class ``cls``: inlined at each compiled call site (``fn`` is a plain Python function, so numba
    inlines one level of IR: an inlined dispatcher inside it would nest), compiled once for Python
    callers."""
    _PYTHON_SUPPORTS[cls] = njit(cache=True, error_model="numpy")(fn)

    @overload(support_of, inline="always")
    def _support_of(data, mx, my, mz, hint):  # numba types in, the implementation out
        if isinstance(data, types.BaseNamedTuple) and data.instance_class is cls:
            return fn
        return None


class ShapeData(NamedTuple):
    """A packed shape for :func:`support_of`: parameters ``p`` (16,), ``core`` (segment only)."""

    p: np.ndarray
    core: bool


def shape_support(data, mx, my, mz, hint):  # (no annotations: numba matches them against the stub's)
    """Farthest point of the shape ``data.p`` (16,) (its segment if ``data.core``) in direction ``m``
    -> (x, y, z, hint) (registered for :func:`support_of`; ``hint`` is returned unchanged)."""
    p = data.p
    zx = p[P_R02]
    zy = p[P_R12]
    zz = p[P_R22]
    dz = mx * zx + my * zy + mz * zz
    hs = p[P_HALF]  # (no conditional expressions here: numba's IR inlining trips on their phi nodes)
    if dz < 0.0:
        hs = -hs
    x = p[P_CX] + hs * zx
    y = p[P_CY] + hs * zy
    z = p[P_CZ] + hs * zz
    if not data.core:
        l0 = p[P_R00] * mx + p[P_R10] * my + p[P_R20] * mz
        l1 = p[P_R01] * mx + p[P_R11] * my + p[P_R21] * mz
        a2 = p[P_A] * p[P_A]
        b2 = p[P_B] * p[P_B]
        c2 = p[P_C] * p[P_C]
        s0 = a2 * l0
        s1 = b2 * l1
        s2 = c2 * dz
        nrm = math.sqrt(s0 * l0 + s1 * l1 + s2 * dz)
        if nrm > 0.0:
            s0 /= nrm
            s1 /= nrm
            s2 /= nrm
            x += p[P_R00] * s0 + p[P_R01] * s1 + p[P_R02] * s2
            y += p[P_R10] * s0 + p[P_R11] * s1 + p[P_R12] * s2
            z += p[P_R20] * s0 + p[P_R21] * s1 + p[P_R22] * s2
    return x, y, z, hint


register_support(ShapeData, shape_support)


@njit(cache=True, error_model="numpy")
def support(p, core, mx, my, mz):
    """Farthest point of the shape ``p`` (16,) in direction ``m`` -> (x, y, z)."""
    x, y, z, _ = support_of(ShapeData(p, core), mx, my, mz, -1)
    return x, y, z


@njit(cache=True, error_model="numpy")
def support_value(p, core, mx, my, mz) -> float:
    """Support function h(m) = max over the shape of m·x."""
    x, y, z = support(p, core, mx, my, mz)
    return mx * x + my * y + mz * z


@njit(cache=True, error_model="numpy")
def shape_scale(p, core) -> float:
    """A length that bounds the shape's size: |center| excluded, half length + largest semi-axis."""
    if core:
        return p[P_HALF]
    return p[P_HALF] + max(p[P_A], max(p[P_B], p[P_C]))
