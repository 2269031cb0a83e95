"""The four convex shapes of elcaps and their packed form for the compiled kernels.

Every shape is an ellipsoid of semi-axes (a, b, c), oriented by ``rotation`` (columns are the
local axes), swept along the segment from ``center - h·z`` to ``center + h·z`` where ``z`` is the
third column of ``rotation`` and ``h`` is half the cylinder length:

=====================  ============================  ==========
shape                  ellipsoid                     half length
=====================  ============================  ==========
sphere                 a = b = c = radius            0
capsule                a = b = c = radius            |p1 - p0|/2
ellipsoid              radii (a, b, c)               0
elliptical capsule     (a, b, c)                     length/2
=====================  ============================  ==========

The packed form is a ``kind`` code and a ``(16,)`` float64 vector
``[center(3), rotation row-major(9), a, b, c, half_length]``; :data:`PACKED_SIZE` is 16. Its slots
are named once here (``P_*``); compiled kernels read them as compile-time constants.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..errors import InvalidValueError

SPHERE, CAPSULE, ELLIPSOID, ELLIPTICAL_CAPSULE = 0, 1, 2, 3
KIND_NAMES = ("sphere", "capsule", "ellipsoid", "elliptical_capsule")
PACKED_SIZE = 16

# Slots of the packed (16,) form: center P_CX..P_CZ, rotation entry (r, c) at P_Rrc = P_ROT + 3 r + c
# (row-major), its third column (the shape's axis z) also named P_AXIS_X, P_AXIS_Y, P_AXIS_Z.
P_CENTER, P_ROT = 0, 3
P_CX, P_CY, P_CZ, P_R00, P_R01, P_R02, P_R10, P_R11, P_R12, P_R20, P_R21, P_R22 = range(12)
P_AXIS_X, P_AXIS_Y, P_AXIS_Z = P_R02, P_R12, P_R22
P_A, P_B, P_C = 12, 13, 14  # semi-axes
P_HALF = 15  # half the cylinder length
P_RADII = slice(P_A, P_C + 1)  # (Python only: a, b, c)
P_AXIS = [P_AXIS_X, P_AXIS_Y, P_AXIS_Z]  # (Python only: fancy index of z)


MAX_EXTENT = 1e4
"""Metres: the largest coordinate or size a shape accepts (robots are far smaller; beyond this the
kernels' squared terms lose all precision)."""
ROTATION_TOLERANCE = 1e-6
"""Largest accepted entry of |RᵀR − I| for a rotation (it is then re-orthonormalised exactly)."""


def _numbers(name: str, value: Any, shape: tuple[int, ...], what: str) -> np.ndarray:
    """``value`` as a float64 array of ``shape``: finite real numbers only (no strings, booleans)."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):  # ragged nesting
        raw = None
    if raw is None or raw.dtype.kind not in "iuf" or raw.shape != shape:
        raise InvalidValueError(name, value, what)
    arr = raw.astype(np.float64)
    if not np.all(np.isfinite(arr)) or np.abs(arr).max(initial=0.0) > MAX_EXTENT:
        raise InvalidValueError(name, value, f"{what}, finite and within ±{MAX_EXTENT:g} m")
    return arr


def _vec3(name: str, value: Any) -> np.ndarray:
    arr = _numbers(name, value, (3,), "3 numbers")
    arr.flags.writeable = False
    return arr


ORTHONORMAL_TO_ROUNDING = 8 * np.finfo(np.float64).eps  # |RᵀR − I| of a rotation kept as given (a few ulps)


def _rotation(value: Any) -> np.ndarray:
    arr = _numbers("rotation", value, (3, 3), "a 3x3 rotation matrix")
    error = np.abs(arr.T @ arr - np.eye(3)).max()
    if error > ROTATION_TOLERANCE or np.linalg.det(arr) < 0:
        raise InvalidValueError("rotation", value.tolist() if hasattr(value, "tolist") else value,
                                f"an orthonormal 3x3 matrix (|RᵀR − I| ≤ {ROTATION_TOLERANCE:g}) with determinant +1")
    if error > ORTHONORMAL_TO_ROUNDING:  # the kernels want an exact rotation; else the same bits on reload
        u, _, vt = np.linalg.svd(arr)
        arr = u @ vt
    arr.flags.writeable = False
    return arr


def _positive(name: str, value: Any, allow_zero: bool = False) -> float:
    if isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "iuf":
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidValueError(name, value, "a number")
    v = float(value)
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero) or v > MAX_EXTENT:
        raise InvalidValueError(name, value, "a finite number " + (">= 0" if allow_zero else "> 0")
                                + f" and at most {MAX_EXTENT:g} m")
    return v


def frame_from_axis(axis: np.ndarray) -> np.ndarray:
    """A rotation whose third column is the unit vector ``axis``: (3,) -> (3, 3), (M, 3) -> (M, 3, 3)."""
    z = np.asarray(axis, dtype=np.float64)
    if z.ndim == 2:
        n2 = np.linalg.norm(z, axis=1, keepdims=True)
        z = np.where(n2 == 0, np.array([0.0, 0.0, 1.0]), z / np.where(n2 == 0, 1.0, n2))
        helper = np.where(np.abs(z[:, :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
        x2 = np.cross(helper, z)
        x2 /= np.linalg.norm(x2, axis=1, keepdims=True)
        return np.ascontiguousarray(np.stack([x2, np.cross(z, x2), z], axis=2))
    n = np.linalg.norm(z)
    z = np.array([0.0, 0.0, 1.0]) if n == 0 else z / n
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


class Shape:
    """Common interface of the four shapes (immutable dataclasses)."""

    kind: ClassVar[str]
    code: ClassVar[int]

    # -- packed form --------------------------------------------------------------------------
    def _frame(self) -> tuple[np.ndarray, np.ndarray, tuple[float, float, float], float]:
        raise NotImplementedError

    def packed(self) -> tuple[int, np.ndarray]:
        """``(kind code, (16,) float64)`` for the compiled kernels."""
        center, rot, radii, half = self._frame()
        out = np.empty(PACKED_SIZE)
        out[P_CENTER:P_CENTER + 3] = center
        out[P_ROT:P_ROT + 9] = rot.reshape(9)
        out[P_RADII] = radii
        out[P_HALF] = half
        return self.code, out

    # -- geometry -----------------------------------------------------------------------------
    def contains(self, points: Any, tol: float = 0.0) -> bool | np.ndarray:
        """Whether each point of ``points`` (K, 3) (or (3,)) lies inside, ``tol`` metres allowed.

        Returns a bool array (K,) (or a bool for a single point).
        """
        pts = np.asarray(points, dtype=np.float64)
        single = pts.ndim == 1
        pts = np.atleast_2d(pts)
        inside = self.signed_distance_bound(pts) <= tol
        return bool(inside[0]) if single else inside

    def signed_distance_bound(self, points: np.ndarray) -> np.ndarray:
        """A value ≤ 0 exactly for points inside, for each point (K, 3) -> (K,).

        For spheres and capsules it is the exact signed distance; for the ellipsoidal shapes it is
        the exact distance outside-ward scaled by the smallest semi-axis (``(ρ - 1)·min(a, b, c)``
        with ρ the normalised radius), which is zero on the surface and a lower bound of the
        distance outside.
        """
        center, rot, (a, b, c), half = self._frame()
        y = (np.asarray(points, dtype=np.float64) - center) @ rot
        y[:, 2] -= np.clip(y[:, 2], -half, half)
        rho = np.sqrt((y[:, 0] / a) ** 2 + (y[:, 1] / b) ** 2 + (y[:, 2] / c) ** 2)
        return (rho - 1.0) * min(a, b, c)

    def support(self, direction: Any) -> np.ndarray:
        """The farthest point of the shape along ``direction`` (3,) -> (3,)."""
        d = np.asarray(direction, dtype=np.float64)
        center, rot, radii, half = self._frame()
        local = rot.T @ d
        scaled = np.asarray(radii) * local
        n = np.linalg.norm(scaled)
        ell = np.zeros(3) if n == 0 else np.asarray(radii) * scaled / n
        ell[2] += half * (1.0 if local[2] >= 0 else -1.0)
        return center + rot @ ell

    @property
    def volume(self) -> float:
        """Volume in m³."""
        _, _, (a, b, c), half = self._frame()
        return math.pi * a * b * 2 * half + 4.0 / 3.0 * math.pi * a * b * c

    def transformed(self, rotation: Any, translation: Any) -> Shape:
        """The shape moved by ``x -> rotation @ x + translation`` (3, 3), (3,)."""
        raise NotImplementedError

    def inflated(self, margin: float) -> Shape:
        """The shape grown by ``margin`` metres (an enclosing shape of the same kind)."""
        raise NotImplementedError

    def to_dict(self) -> dict[str, Any]:
        raise NotImplementedError


@dataclass(frozen=True, eq=False)
class Sphere(Shape):
    """A ball: ``center`` (3,), ``radius``."""

    center: np.ndarray
    radius: float
    kind: ClassVar[str] = "sphere"
    code: ClassVar[int] = SPHERE

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec3("center", self.center))
        object.__setattr__(self, "radius", _positive("radius", self.radius, allow_zero=True))

    def _frame(self):
        r = self.radius
        return self.center, np.eye(3), (r, r, r), 0.0

    def signed_distance_bound(self, points):
        return np.linalg.norm(np.asarray(points, dtype=np.float64) - self.center, axis=1) - self.radius

    def transformed(self, rotation, translation):
        return Sphere(np.asarray(rotation) @ self.center + translation, self.radius)

    def inflated(self, margin):
        return Sphere(self.center, self.radius + margin)

    def to_dict(self):
        return {"shape": "sphere", "center": self.center.tolist(), "radius": self.radius}


@dataclass(frozen=True, eq=False)
class Capsule(Shape):
    """A circular capsule: segment ``p0``–``p1`` (3,) each, swept by a ball of ``radius``."""

    p0: np.ndarray
    p1: np.ndarray
    radius: float
    kind: ClassVar[str] = "capsule"
    code: ClassVar[int] = CAPSULE

    def __post_init__(self) -> None:
        object.__setattr__(self, "p0", _vec3("p0", self.p0))
        object.__setattr__(self, "p1", _vec3("p1", self.p1))
        object.__setattr__(self, "radius", _positive("radius", self.radius, allow_zero=True))

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.p1 - self.p0))

    def _frame(self):
        r = self.radius
        return (self.p0 + self.p1) / 2, frame_from_axis(self.p1 - self.p0), (r, r, r), self.length / 2

    def signed_distance_bound(self, points):
        pts = np.asarray(points, dtype=np.float64)
        d = self.p1 - self.p0
        dd = float(d @ d)
        t = np.zeros(len(pts)) if dd == 0 else np.clip((pts - self.p0) @ d / dd, 0.0, 1.0)
        return np.linalg.norm(pts - (self.p0 + t[:, None] * d), axis=1) - self.radius

    def transformed(self, rotation, translation):
        rot = np.asarray(rotation)
        return Capsule(rot @ self.p0 + translation, rot @ self.p1 + translation, self.radius)

    def inflated(self, margin):
        return Capsule(self.p0, self.p1, self.radius + margin)

    def to_dict(self):
        return {"shape": "capsule", "p0": self.p0.tolist(), "p1": self.p1.tolist(), "radius": self.radius}


@dataclass(frozen=True, eq=False)
class Ellipsoid(Shape):
    """An ellipsoid: ``center`` (3,), ``rotation`` (3, 3) (columns = axes), ``radii`` (3,)."""

    center: np.ndarray
    rotation: np.ndarray
    radii: np.ndarray
    kind: ClassVar[str] = "ellipsoid"
    code: ClassVar[int] = ELLIPSOID

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec3("center", self.center))
        object.__setattr__(self, "rotation", _rotation(self.rotation))
        radii = _vec3("radii", self.radii)
        for r in radii:
            _positive("radii", r)
        object.__setattr__(self, "radii", radii)

    def _frame(self):
        return self.center, self.rotation, tuple(float(r) for r in self.radii), 0.0

    def transformed(self, rotation, translation):
        rot = np.asarray(rotation)
        return Ellipsoid(rot @ self.center + translation, rot @ self.rotation, self.radii)

    def inflated(self, margin):
        return Ellipsoid(self.center, self.rotation, self.radii + margin)

    def to_dict(self):
        return {"shape": "ellipsoid", "center": self.center.tolist(),
                "rotation": self.rotation.tolist(), "radii": self.radii.tolist()}


@dataclass(frozen=True, eq=False)
class EllipticalCapsule(Shape):
    """The paper's elliptical capsule: an elliptical cylinder (semi-axes ``a`` along x, ``b``
    along y, ``length`` along z of ``rotation``) capped by half-ellipsoids of semi-axes (a, b, c).
    """

    center: np.ndarray
    rotation: np.ndarray
    a: float
    b: float
    c: float
    length: float
    kind: ClassVar[str] = "elliptical_capsule"
    code: ClassVar[int] = ELLIPTICAL_CAPSULE

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec3("center", self.center))
        object.__setattr__(self, "rotation", _rotation(self.rotation))
        for name in ("a", "b", "c"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        object.__setattr__(self, "length", _positive("length", self.length, allow_zero=True))

    def _frame(self):
        return self.center, self.rotation, (self.a, self.b, self.c), self.length / 2

    def transformed(self, rotation, translation):
        rot = np.asarray(rotation)
        return EllipticalCapsule(rot @ self.center + translation, rot @ self.rotation,
                                 self.a, self.b, self.c, self.length)

    def inflated(self, margin):
        return EllipticalCapsule(self.center, self.rotation, self.a + margin, self.b + margin,
                                 self.c + margin, self.length)

    def to_dict(self):
        return {"shape": "elliptical_capsule", "center": self.center.tolist(),
                "rotation": self.rotation.tolist(), "a": self.a, "b": self.b, "c": self.c,
                "length": self.length}


_CLASSES: dict[str, type[Shape]] = {
    "sphere": Sphere, "capsule": Capsule, "ellipsoid": Ellipsoid, "elliptical_capsule": EllipticalCapsule,
}
_FIELDS = {
    "sphere": ("center", "radius"),
    "capsule": ("p0", "p1", "radius"),
    "ellipsoid": ("center", "rotation", "radii"),
    "elliptical_capsule": ("center", "rotation", "a", "b", "c", "length"),
}


def shape_from_dict(d: dict[str, Any]) -> Shape:
    """Build a shape from its ``to_dict()`` form (extra keys such as ``link`` are ignored)."""
    if not isinstance(d, dict):
        raise InvalidValueError("shape", d, "a dict with a 'shape' key")
    kind = d.get("shape")
    if not isinstance(kind, str) or kind not in _CLASSES:
        raise InvalidValueError("shape", kind, "one of " + ", ".join(_CLASSES))
    missing = [k for k in _FIELDS[kind] if k not in d]
    if missing:
        raise InvalidValueError(f"{kind} keys", sorted(d), "also " + ", ".join(missing))
    for key in _FIELDS[kind]:
        _json_numbers(key, d[key])
        if key in ("radius", "radii") and np.any(np.asarray(d[key]) == 0):
            raise InvalidValueError(key, d[key], "sizes > 0 (a zero-size shape in a model file is a mistake)")
    return _CLASSES[kind](**{k: d[k] for k in _FIELDS[kind]})


def _json_numbers(name: str, value: Any) -> None:
    """Raise unless every leaf of ``value`` (a number or nested lists) is a real number, not a bool."""
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, (list, tuple)):
            stack.extend(v)
        elif isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise InvalidValueError(name, value, "numbers only" if v is not value else "a number",
                                    shown=repr(value) if v is value else f"{value!r} (holds {v!r})")


def shape_from_packed(code: int, params: np.ndarray) -> Shape:
    """Inverse of :meth:`Shape.packed`: kind code and (16,) vector -> shape."""
    p = np.asarray(params, dtype=np.float64)
    center, rot, (a, b, c), half = (p[P_CENTER:P_CENTER + 3], p[P_ROT:P_ROT + 9].reshape(3, 3), p[P_RADII],
                                     p[P_HALF])
    if code == SPHERE:
        return Sphere(center, a)
    if code == CAPSULE:
        return Capsule(center - half * rot[:, 2], center + half * rot[:, 2], a)
    if code == ELLIPSOID:
        return Ellipsoid(center, rot, np.array((a, b, c)))
    if code == ELLIPTICAL_CAPSULE:
        return EllipticalCapsule(center, rot, a, b, c, 2 * half)
    raise InvalidValueError("kind code", code, "0, 1, 2 or 3")


__all__ = [
    "CAPSULE", "ELLIPSOID", "ELLIPTICAL_CAPSULE", "KIND_NAMES", "PACKED_SIZE", "P_A", "P_AXIS", "P_AXIS_X",
    "P_AXIS_Y", "P_AXIS_Z", "P_B", "P_C", "P_CENTER", "P_HALF", "P_RADII", "P_ROT", "SPHERE",
    "Capsule", "Ellipsoid", "EllipticalCapsule", "Shape", "Sphere", "frame_from_axis",
    "shape_from_dict", "shape_from_packed",
]
