"""One enclosing shape per point set: each kind, or the least-volume kind of a set of kinds."""

from __future__ import annotations

from collections.abc import Iterable
from typing import cast

import numpy as np

from ..errors import InvalidValueError
from ..geometry.shapes import KIND_NAMES, Capsule, Ellipsoid, Shape
from .capsule import capsule_search
from .ellipsoid import ellipsoid_search
from .elliptical_capsule import ecaps_search
from .prepare import prepare_points
from .sphere import sphere_search
from .verify import enclose

KINDS = KIND_NAMES  # ("sphere", "capsule", "ellipsoid", "elliptical_capsule")


def check_kind(kind: object) -> str:
    """Validate a shape kind name."""
    if kind not in KINDS:
        raise InvalidValueError("shape kind", kind, "one of " + ", ".join(KINDS))
    return str(kind)


def fit_kinds(points: np.ndarray, kinds: Iterable[str], planes: np.ndarray | None = None,
              capsule_start: bool = True) -> dict[str, Shape]:
    """The least-volume enclosing shape of each kind of ``kinds`` for ``points`` (K, 3).

    Every returned shape contains every point (verified). The circular capsule and the
    ellipsoid are computed whenever an elliptical capsule is asked for (they are its warm starts).
    ``planes`` (P, 4) are half-spaces ``n·x ≤ o`` the capsules should stay in where they can
    (spheres and ellipsoids ignore them). ``capsule_start=False`` skips the capsule search when
    only the elliptical capsule needs it (a warm start, about half the time).
    """
    wanted = [check_kind(k) for k in kinds]
    ps = prepare_points(points)
    out: dict[str, Shape] = {}
    if "sphere" in wanted:
        out["sphere"] = enclose(sphere_search(ps), ps.points)
    cap = ell = None
    if "capsule" in wanted or ("elliptical_capsule" in wanted and capsule_start):
        cap = enclose(capsule_search(ps, planes), ps.points)
        if "capsule" in wanted:
            out["capsule"] = cap
    if "ellipsoid" in wanted or "elliptical_capsule" in wanted:
        ell = enclose(ellipsoid_search(ps), ps.points)
        if "ellipsoid" in wanted:
            out["ellipsoid"] = ell
    if "elliptical_capsule" in wanted:
        found = ecaps_search(ps, cast(Capsule | None, cap), cast(Ellipsoid | None, ell), planes)
        out["elliptical_capsule"] = enclose(found, ps.points)
    return out


def fit_shape(points: np.ndarray, kind: str = "auto") -> Shape:
    """The least-volume enclosing shape of ``kind`` (or, for ``"auto"``, of any kind) for ``points`` (K, 3)."""
    kinds = KINDS if kind == "auto" else (check_kind(kind),)
    shapes = fit_kinds(points, kinds)
    return min(shapes.values(), key=lambda s: s.volume)
