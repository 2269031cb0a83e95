"""Python API of the narrow phase: ``distance(shape_a, shape_b, method)``.

Both methods call the same compiled kernels as the batched checker
(:func:`elcaps.geometry.narrowphase.kernels.signed_distance`, :func:`.kernels.paper_collide` /
:func:`.paper.paper_details`) on ``shape.packed()``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...errors import InvalidValueError
from ..shapes import CAPSULE, P_A, Shape
from .kernels import paper_defined, signed_distance, signed_distance_value
from .paper import P_SECTIONS, Q_SECTIONS, paper_details

METHODS = ("exact", "paper")


def _frozen(v) -> np.ndarray:
    arr = np.array(v, dtype=np.float64)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class Contact:
    """Exact signed distance between two shapes.

    Attributes
    ----------
    distance : float
        Positive separation, negative penetration depth (m).
    point_a, point_b : (3,) ndarray
        Witness points on the surfaces of A and B; ``point_b - point_a = distance * normal``.
    normal : (3,) ndarray
        Unit normal from A towards B: the derivative of ``distance`` with respect to a translation
        of B.
    """

    distance: float
    point_a: np.ndarray
    point_b: np.ndarray
    normal: np.ndarray


@dataclass(frozen=True, eq=False)
class PaperContact:
    """Result of the paper's test (Section III), ``method="paper"``.

    Attributes
    ----------
    collision : bool
        The paper's decision.
    distance : float
        The paper's distance estimate ``min(valid d_i) - d_m`` (m); not the exact distance.
    critical_points : dict
        ``"p_c"``, ``"p_t"``, ``"p_b"``: (3,) points on capsule P's axis, or None where not defined
        (parallel axes for ``p_c``, or P a sphere).
    distances : dict
        Every distance the scheme computed, before subtracting ``d_m``: ``"d_c"``, ``"d_t"``,
        ``"d_b"`` (critical points), ``"p0_cylinder"``, ``"p0_top"``, ``"p0_bottom"``, ``"p1_…"``
        (end points of P against Q's sections; for a sphere P: ``"s_…"``); NaN = not computed or
        the foot is off the cylinder section.
    d_m : float
        The minimum distance ``r_p + r_q`` (circular Q) or ``r_p`` (elliptical Q or ellipsoid).
    case : str
        Which sections collide, e.g. ``"P cylinder / Q top q0"`` (one of the nine of Fig. 3), or
        ``"none"``; ``"exact fallback"`` for pairs the paper does not define.
    step : int
        The step of the algorithm that decided (3, 5, 7, 8; 0 = sphere test; -1 = fallback).
    p_is : str
        ``"a"`` or ``"b"``: which argument played capsule P (the circular one).
    """

    collision: bool
    distance: float
    critical_points: dict = field(default_factory=dict)
    distances: dict = field(default_factory=dict)
    d_m: float = math.nan
    case: str = "none"
    step: int = -1
    p_is: str = "a"


def _check(shape_a: Shape, shape_b: Shape, method: str) -> None:
    for name, s in (("shape_a", shape_a), ("shape_b", shape_b)):
        if not isinstance(s, Shape):
            raise InvalidValueError(name, s, "an elcaps shape (Sphere, Capsule, Ellipsoid, EllipticalCapsule)")
    if method not in METHODS:
        raise InvalidValueError("method", method, "one of " + ", ".join(METHODS))


def distance(shape_a: Shape, shape_b: Shape, method: str = "exact") -> Contact | PaperContact:
    """Signed distance between two shapes given in one common frame.

    Parameters
    ----------
    shape_a, shape_b : Shape
        Any of Sphere, Capsule, Ellipsoid, EllipticalCapsule.
    method : {"exact", "paper"}
        ``"exact"`` (default): exact signed distance with witness points (:class:`Contact`).
        ``"paper"``: the paper's critical-point test as written (:class:`PaperContact`).

    Raises
    ------
    InvalidValueError
        For a non-shape argument or an unknown method.
    """
    _check(shape_a, shape_b, method)
    ka, pa = shape_a.packed()
    kb, pb = shape_b.packed()
    if method == "exact":
        wa = np.empty(3)
        wb = np.empty(3)
        n = np.empty(3)
        d = signed_distance(ka, pa, kb, pb, wa, wb, n)
        return Contact(float(d), _frozen(wa), _frozen(wb), _frozen(n))
    return _paper(ka, pa, kb, pb)


def _point(p) -> np.ndarray | None:
    return None if any(math.isnan(x) for x in p) else _frozen(p)


def _paper(ka: int, pa: np.ndarray, kb: int, pb: np.ndarray) -> PaperContact:
    if not paper_defined(ka, kb):
        d = float(signed_distance_value(ka, pa, kb, pb))
        return PaperContact(d < 0.0, d, {}, {}, math.nan, "exact fallback", -1, "a")
    swap = ka > kb
    kp, pp, kq, pq = (kb, pb, ka, pa) if swap else (ka, pa, kb, pb)
    r = paper_details(kp, pp, kq, pq)
    collision, dist, case, step, pc, pt, pbt, d_c, d_t, d_b, e0, e1 = r
    dm = pp[P_A] + pq[P_A] if kq == CAPSULE else pp[P_A]
    names = ("cylinder", "top", "bottom")
    if kp == 0:
        crit: dict = {"p_c": None, "p_t": None, "p_b": None}
        dists = {f"s_{names[k]}": float(e0[k]) for k in range(3)}
    else:
        crit = {"p_c": _point(pc), "p_t": _point(pt), "p_b": _point(pbt)}
        dists = {"d_c": float(d_c), "d_t": float(d_t), "d_b": float(d_b)}
        for j, e in enumerate((e0, e1)):
            for k in range(3):
                dists[f"p{j}_{names[k]}"] = float(e[k])
    label = "none" if case < 0 else f"P {P_SECTIONS[case // 3]} / Q {Q_SECTIONS[case % 3]}"
    return PaperContact(bool(collision), float(dist), crit, dists, float(dm), label, int(step),
                        "b" if swap else "a")


__all__ = ["METHODS", "Contact", "PaperContact", "distance"]
