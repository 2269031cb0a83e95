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

from ..shapes import P_A, P_B, P_C, P_HALF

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
    zx = p[5]
    zy = p[8]
    zz = p[11]
    dz = mx * zx + my * zy + mz * zz
    hs = p[P_HALF]  # (no conditional expressions here: numba's IR inlining trips on their phi nodes)
    if dz < 0.0:
        hs = -hs
    x = p[0] + hs * zx
    y = p[1] + hs * zy
    z = p[2] + hs * zz
    if not data.core:
        l0 = p[3] * mx + p[6] * my + p[9] * mz
        l1 = p[4] * mx + p[7] * my + p[10] * mz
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
            x += p[3] * s0 + p[4] * s1 + p[5] * s2
            y += p[6] * s0 + p[7] * s1 + p[8] * s2
            z += p[9] * s0 + p[10] * s1 + p[11] * s2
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
