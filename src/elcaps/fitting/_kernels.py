"""Compiled kernels of the fitter: capsule / elliptical-capsule volume objectives and Nelder–Mead.

All kernels work on *normalised* point sets (centred, largest extent about 1), so fixed
tolerances are relative ones. Points are ``(K, 3)`` float64 arrays.

Objectives
----------
Both objectives take a base frame ``R0`` (3, 3), a base centre ``c0`` (3,) and a parameter vector
``x``; the first three (elliptical capsule) or two (capsule) entries of ``x`` are a rotation vector
applied to ``R0``, the next two an in-plane offset of the axis. For a fixed frame and offset the
remaining dimensions are solved exactly or by a one-dimensional search:

* capsule: radius ``r ≥ ρ_max`` (ρ = distance to the axis); the segment end points are the
  tightest caps ``e1 = max(z_i - sqrt(r² - ρ_i²))``, ``e0 = min(z_i + sqrt(r² - ρ_i²))`` and the
  volume ``π r² max(0, e1 - e0) + 4/3 π r³`` is minimised over ``r`` (grid, then golden section);
* elliptical capsule: ``x[5:7]`` are log semi-axes (a, b), scaled up until every point's
  normalised in-plane radius is ≤ 1; then the cap height ``c`` and the length are chosen jointly:
  ``V(c) = π a b (max(0, e1(c) - e0(c)) + 4/3 c)`` is convex in ``c`` (golden section).

The kernels are scalar loops over C-contiguous float64 arrays (no ``np.linalg``, no ``@``, no
array expressions): numba compiles such code in a fraction of the time array expressions take,
and one argument layout means one specialisation each (docs/cold_start.md).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

KIND_CAPSULE = 1
KIND_ELLIPTICAL = 3
_GOLD = 0.6180339887498949
_TINY = 1e-9
_R_GRID = 8  # capsule radius: coarse grid points, then golden-section steps
_R_GOLDEN = 18
PENALTY = 100.0  # volume units per unit of half-space violation (normalised coordinates)
_C_GOLDEN = 28  # elliptical capsule cap height: golden-section steps on [0, 2 span]


@njit(cache=True, nogil=True)
def rotvec_matrix(rx: float, ry: float, rz: float) -> np.ndarray:
    """Rodrigues: rotation vector (3 floats) -> (3, 3) rotation matrix."""
    th = math.sqrt(rx * rx + ry * ry + rz * rz)
    out = np.eye(3)
    if th < 1e-15:
        out[0, 1] = -rz
        out[0, 2] = ry
        out[1, 0] = rz
        out[1, 2] = -rx
        out[2, 0] = -ry
        out[2, 1] = rx
        return out
    kx, ky, kz = rx / th, ry / th, rz / th
    s, c = math.sin(th), math.cos(th)
    v = 1.0 - c
    out[0, 0] = c + kx * kx * v
    out[0, 1] = kx * ky * v - kz * s
    out[0, 2] = kx * kz * v + ky * s
    out[1, 0] = ky * kx * v + kz * s
    out[1, 1] = c + ky * ky * v
    out[1, 2] = ky * kz * v - kx * s
    out[2, 0] = kz * kx * v - ky * s
    out[2, 1] = kz * ky * v + kx * s
    out[2, 2] = c + kz * kz * v
    return out


@njit(cache=True, nogil=True)
def rotated(rot0: np.ndarray, rx: float, ry: float, rz: float) -> np.ndarray:
    """``rot0 @ rotvec_matrix(rx, ry, rz)`` (3, 3)."""
    r = rotvec_matrix(rx, ry, rz)
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = rot0[i, 0] * r[0, j] + rot0[i, 1] * r[1, j] + rot0[i, 2] * r[2, j]
    return out


@njit(cache=True, nogil=True)
def _offset_origin(c0: np.ndarray, rot: np.ndarray, ox: float, oy: float) -> np.ndarray:
    """``c0 + rot[:, 0] * ox + rot[:, 1] * oy`` (3,)."""
    out = np.empty(3)
    for i in range(3):
        out[i] = c0[i] + rot[i, 0] * ox + rot[i, 1] * oy
    return out


@njit(cache=True, nogil=True)
def local_coordinates(points: np.ndarray, rot: np.ndarray, center: np.ndarray) -> np.ndarray:
    """(K, 3) coordinates of ``points`` in the frame (``rot`` columns, origin ``center``)."""
    k = points.shape[0]
    out = np.empty((k, 3))
    for i in range(k):
        dx = points[i, 0] - center[0]
        dy = points[i, 1] - center[1]
        dz = points[i, 2] - center[2]
        for j in range(3):
            out[i, j] = dx * rot[0, j] + dy * rot[1, j] + dz * rot[2, j]
    return out


# -- half-spaces -----------------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def local_planes(planes: np.ndarray, rot: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """Half-spaces ``n·x ≤ o`` (P, 4) expressed in the frame (``rot``, ``origin``): rows
    ``(l_x, l_y, l_z, m)`` with ``l = rotᵀ n`` and ``m = o - n·origin`` (so ``l·y ≤ m``)."""
    out = np.empty((planes.shape[0], 4))
    for k in range(planes.shape[0]):
        n0, n1, n2 = planes[k, 0], planes[k, 1], planes[k, 2]
        for j in range(3):
            out[k, j] = rot[0, j] * n0 + rot[1, j] * n1 + rot[2, j] * n2
        out[k, 3] = planes[k, 3] - (n0 * origin[0] + n1 * origin[1] + n2 * origin[2])
    return out


@njit(cache=True, nogil=True)
def _swept_violation(pl: np.ndarray, a: float, b: float, c: float, e0: float, e1: float) -> float:
    """Violation of local half-spaces ``pl`` (P, 4) by the ellipsoid (a, b, c) swept along z from
    ``e0`` to ``e1`` (centred at the mid point when ``e0 > e1``)."""
    total = 0.0
    if e0 > e1:
        e0 = e1 = 0.5 * (e0 + e1)
    for k in range(pl.shape[0]):
        lx, ly, lz, m = pl[k, 0], pl[k, 1], pl[k, 2], pl[k, 3]
        h = math.sqrt((a * lx) ** 2 + (b * ly) ** 2 + (c * lz) ** 2) + (lz * e1 if lz >= 0.0 else lz * e0)
        if h > m:
            total += h - m
    return total


# -- capsule ---------------------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def _capsule_caps(z: np.ndarray, rho2: np.ndarray, r: float) -> tuple[float, float]:
    """Tightest segment end points (e0, e1) along z for radius ``r``."""
    e0 = np.inf
    e1 = -np.inf
    r2 = r * r
    for i in range(z.shape[0]):
        s = r2 - rho2[i]
        s = math.sqrt(s) if s > 0.0 else 0.0
        lo = z[i] + s
        hi = z[i] - s
        if lo < e0:
            e0 = lo
        if hi > e1:
            e1 = hi
    return e0, e1


@njit(cache=True, nogil=True)
def _capsule_cost(z: np.ndarray, rho2: np.ndarray, r: float, pl: np.ndarray) -> tuple[float, float]:
    """(penalised cost, volume) of the capsule of radius ``r`` about the local z axis."""
    e0, e1 = _capsule_caps(z, rho2, r)
    length = e1 - e0 if e1 > e0 else 0.0
    v = math.pi * r * r * length + 4.0 / 3.0 * math.pi * r * r * r
    if pl.shape[0] == 0:
        return v, v
    return v + PENALTY * _swept_violation(pl, r, r, r, e0, e1), v


@njit(cache=True, nogil=True)
def capsule_given_axis(z: np.ndarray, rho2: np.ndarray, pl: np.ndarray) -> tuple[float, float, float, float, float]:
    """Least-cost capsule for a fixed axis line: ``z`` (K,) axial, ``rho2`` (K,) squared radial,
    ``pl`` (P, 4) local half-spaces (:func:`local_planes`, may be empty).

    Returns (cost, volume, radius, e0, e1), the segment from ``e0`` to ``e1`` (``e0 == e1`` allowed).
    """
    m = 0.0
    zmin = np.inf
    zmax = -np.inf
    for i in range(z.shape[0]):
        m = max(m, rho2[i])
        zmin = min(zmin, z[i])
        zmax = max(zmax, z[i])
    rmin = math.sqrt(m)
    half = 0.5 * (zmax - zmin)
    rmax = math.sqrt(rmin * rmin + half * half)
    if rmax - rmin < 1e-12:
        r = max(rmin, _TINY)
    else:
        # coarse grid (the volume need not be unimodal in r), then golden section around the best
        n = _R_GRID
        best_i = 0
        best_f = np.inf
        for i in range(n + 1):
            f = _capsule_cost(z, rho2, rmin + (rmax - rmin) * i / n, pl)[0]
            if f < best_f:
                best_f = f
                best_i = i
        lo = rmin + (rmax - rmin) * max(best_i - 1, 0) / n
        hi = rmin + (rmax - rmin) * min(best_i + 1, n) / n
        x1 = hi - _GOLD * (hi - lo)
        x2 = lo + _GOLD * (hi - lo)
        f1 = _capsule_cost(z, rho2, x1, pl)[0]
        f2 = _capsule_cost(z, rho2, x2, pl)[0]
        for _ in range(_R_GOLDEN):
            if f1 < f2:
                hi = x2
                x2 = x1
                f2 = f1
                x1 = hi - _GOLD * (hi - lo)
                f1 = _capsule_cost(z, rho2, x1, pl)[0]
            else:
                lo = x1
                x1 = x2
                f1 = f2
                x2 = lo + _GOLD * (hi - lo)
                f2 = _capsule_cost(z, rho2, x2, pl)[0]
        r = x1 if f1 < f2 else x2
        if best_f < min(f1, f2):
            r = rmin + (rmax - rmin) * best_i / n
        r = max(r, _TINY)
    f, v = _capsule_cost(z, rho2, r, pl)
    e0, e1 = _capsule_caps(z, rho2, r)
    if e0 > e1:
        e0 = e1 = 0.5 * (e0 + e1)
    return f, v, r, e0, e1


@njit(cache=True, nogil=True)
def capsule_solve(points: np.ndarray, rot0: np.ndarray, c0: np.ndarray, x: np.ndarray,
                  planes: np.ndarray) -> np.ndarray:
    """Capsule for parameters ``x = (rx, ry, ox, oy)``, half-spaces ``planes`` (P, 4).

    Returns (8,) ``[cost, volume, radius, e0, e1, ox, oy, violation]``; the axis is ``R[:, 2]``
    with ``R = R0 @ rotvec(rx, ry, 0)`` and the segment is ``c0 + R @ (ox, oy, e)`` for ``e``
    in ``[e0, e1]``.
    """
    rot = rotated(rot0, x[0], x[1], 0.0)
    y = local_coordinates(points, rot, c0)
    k = y.shape[0]
    z = np.empty(k)
    rho2 = np.empty(k)
    for i in range(k):
        dx = y[i, 0] - x[2]
        dy = y[i, 1] - x[3]
        rho2[i] = dx * dx + dy * dy
        z[i] = y[i, 2]
    pl = local_planes(planes, rot, _offset_origin(c0, rot, x[2], x[3]))
    f, v, r, e0, e1 = capsule_given_axis(z, rho2, pl)
    out = np.zeros(8)
    out[0] = f
    out[1] = v
    out[2] = r
    out[3] = e0
    out[4] = e1
    out[5] = x[2]
    out[6] = x[3]
    out[7] = (f - v) / PENALTY
    return out


# -- elliptical capsule ----------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def _ecaps_caps(z: np.ndarray, s: np.ndarray, c: float) -> tuple[float, float]:
    e0 = np.inf
    e1 = -np.inf
    for i in range(z.shape[0]):
        lo = z[i] + c * s[i]
        hi = z[i] - c * s[i]
        if lo < e0:
            e0 = lo
        if hi > e1:
            e1 = hi
    return e0, e1


@njit(cache=True, nogil=True)
def _ecaps_cost(z: np.ndarray, s: np.ndarray, c: float, a: float, b: float, pl: np.ndarray) -> tuple[float, float]:
    """(penalised cost, volume) for cap height ``c``."""
    e0, e1 = _ecaps_caps(z, s, c)
    length = e1 - e0 if e1 > e0 else 0.0
    v = math.pi * a * b * (length + 4.0 / 3.0 * c)
    if pl.shape[0] == 0:
        return v, v
    return v + PENALTY * _swept_violation(pl, a, b, c, e0, e1), v


@njit(cache=True, nogil=True)
def ecaps_given_section(z: np.ndarray, s: np.ndarray, a: float, b: float,
                        pl: np.ndarray) -> tuple[float, float, float, float, float]:
    """Best cap height for a fixed cross-section: ``s_i = sqrt(1 - ρ_i²)`` (K,), ``z`` (K,).

    Returns (cost, volume, c, e0, e1). Volume and violation are convex in ``c`` (golden section).
    """
    zmin = np.inf
    zmax = -np.inf
    for i in range(z.shape[0]):
        zmin = min(zmin, z[i])
        zmax = max(zmax, z[i])
    span = zmax - zmin
    lo = _TINY
    hi = 2.0 * span + 1e-6
    x1 = hi - _GOLD * (hi - lo)
    x2 = lo + _GOLD * (hi - lo)
    f1 = _ecaps_cost(z, s, x1, a, b, pl)[0]
    f2 = _ecaps_cost(z, s, x2, a, b, pl)[0]
    for _ in range(_C_GOLDEN):
        if f1 < f2:
            hi = x2
            x2 = x1
            f2 = f1
            x1 = hi - _GOLD * (hi - lo)
            f1 = _ecaps_cost(z, s, x1, a, b, pl)[0]
        else:
            lo = x1
            x1 = x2
            f1 = f2
            x2 = lo + _GOLD * (hi - lo)
            f2 = _ecaps_cost(z, s, x2, a, b, pl)[0]
    c = x1 if f1 < f2 else x2
    f, v = _ecaps_cost(z, s, c, a, b, pl)
    e0, e1 = _ecaps_caps(z, s, c)
    if e0 > e1:
        e0 = e1 = 0.5 * (e0 + e1)
    return f, v, c, e0, e1


@njit(cache=True, nogil=True)
def ecaps_solve(points: np.ndarray, rot0: np.ndarray, c0: np.ndarray, x: np.ndarray,
                planes: np.ndarray) -> np.ndarray:
    """Elliptical capsule for ``x = (rx, ry, rz, ox, oy, log a, log b)``, half-spaces ``planes`` (P, 4).

    Returns (10,) ``[cost, volume, a, b, c, e0, e1, ox, oy, violation]``; frame
    ``R = R0 @ rotvec(x[0:3])``, the segment ``c0 + R @ (ox, oy, e)`` for ``e`` in ``[e0, e1]``.
    """
    rot = rotated(rot0, x[0], x[1], x[2])
    y = local_coordinates(points, rot, c0)
    a = math.exp(x[5])
    b = math.exp(x[6])
    k = y.shape[0]
    rho2 = np.empty(k)
    m = 0.0
    for i in range(k):
        u = (y[i, 0] - x[3]) / a
        w = (y[i, 1] - x[4]) / b
        rho2[i] = u * u + w * w
        if rho2[i] > m:
            m = rho2[i]
    scale = math.sqrt(m) if m > 1.0 else 1.0
    a *= scale
    b *= scale
    z = np.empty(k)
    s = np.empty(k)
    inv = 1.0 / (scale * scale)
    for i in range(k):
        t = 1.0 - rho2[i] * inv
        s[i] = math.sqrt(t) if t > 0.0 else 0.0
        z[i] = y[i, 2]
    pl = local_planes(planes, rot, _offset_origin(c0, rot, x[3], x[4]))
    f, v, c, e0, e1 = ecaps_given_section(z, s, a, b, pl)
    out = np.empty(10)
    out[0] = f
    out[1] = v
    out[2] = a
    out[3] = b
    out[4] = c
    out[5] = e0
    out[6] = e1
    out[7] = x[3]
    out[8] = x[4]
    out[9] = (f - v) / PENALTY
    return out


# -- Nelder–Mead -----------------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def _objective(kind: int, points: np.ndarray, rot0: np.ndarray, c0: np.ndarray, x: np.ndarray,
               planes: np.ndarray) -> float:
    if kind == KIND_CAPSULE:
        return capsule_solve(points, rot0, c0, x, planes)[0]
    return ecaps_solve(points, rot0, c0, x, planes)[0]


@njit(cache=True, nogil=True)
def copy_into(dst: np.ndarray, src: np.ndarray) -> None:
    """``dst[:] = src`` for (n,) arrays, as a loop (a slice assignment compiles a formatted
    shape-mismatch error, slow to compile)."""
    for j in range(dst.shape[0]):
        dst[j] = src[j]


@njit(cache=True, nogil=True)
def _affine(out: np.ndarray, a: np.ndarray, t: float, b: np.ndarray) -> None:
    """``out[:] = a + t * (b - a)`` ((n,) arrays)."""
    for j in range(out.shape[0]):
        out[j] = a[j] + t * (b[j] - a[j])


@njit(cache=True, nogil=True)
def nelder_mead(kind: int, points: np.ndarray, rot0: np.ndarray, c0: np.ndarray, x0: np.ndarray,
                step: np.ndarray, max_eval: int, ftol: float, planes: np.ndarray) -> tuple[np.ndarray, float, int]:
    """Minimise the ``kind`` objective from ``x0`` (n,) with initial simplex steps ``step`` (n,).

    ``planes`` (P, 4) are half-spaces ``n·x ≤ o`` the shape should stay in (a penalty
    ``PENALTY · violation`` is added to the volume). Standard coefficients (1, 2, 1/2, 1/2);
    stops when the simplex's values agree to ``ftol`` (relative) or after ``max_eval``
    evaluations. Returns the best point, its value and the number of evaluations used.
    """
    n = x0.shape[0]
    simplex = np.empty((n + 1, n))
    values = np.empty(n + 1)
    centroid = np.empty(n)
    xr = np.empty(n)
    xe = np.empty(n)
    xc = np.empty(n)
    row = np.empty(n)
    for i in range(n + 1):
        for j in range(n):
            simplex[i, j] = x0[j]
        if i > 0:
            simplex[i, i - 1] += step[i - 1]
        values[i] = _objective(kind, points, rot0, c0, simplex[i], planes)
    evals = n + 1
    while evals < max_eval:
        for i in range(1, n + 1):  # stable insertion sort of the vertices by value
            v = values[i]
            for j in range(n):
                row[j] = simplex[i, j]
            k = i - 1
            while k >= 0 and values[k] > v:
                values[k + 1] = values[k]
                for j in range(n):
                    simplex[k + 1, j] = simplex[k, j]
                k -= 1
            values[k + 1] = v
            for j in range(n):
                simplex[k + 1, j] = row[j]
        if values[n] - values[0] <= ftol * abs(values[0]) + 1e-300:
            break
        for j in range(n):
            centroid[j] = 0.0
        for i in range(n):
            for j in range(n):
                centroid[j] += simplex[i, j]
        for j in range(n):
            centroid[j] /= n
        worst = simplex[n]
        _affine(xr, centroid, -1.0, worst)
        fr = _objective(kind, points, rot0, c0, xr, planes)
        evals += 1
        if fr < values[0]:
            _affine(xe, centroid, -2.0, worst)
            fe = _objective(kind, points, rot0, c0, xe, planes)
            evals += 1
            if fe < fr:
                copy_into(worst, xe)
                values[n] = fe
            else:
                copy_into(worst, xr)
                values[n] = fr
        elif fr < values[n - 1]:
            copy_into(worst, xr)
            values[n] = fr
        else:
            _affine(xc, centroid, 0.5, xr if fr < values[n] else worst)
            fc = _objective(kind, points, rot0, c0, xc, planes)
            evals += 1
            if fc < fr and fc < values[n]:
                copy_into(worst, xc)
                values[n] = fc
            else:
                for i in range(1, n + 1):
                    _affine(simplex[i], simplex[0], 0.5, simplex[i])
                    values[i] = _objective(kind, points, rot0, c0, simplex[i], planes)
                evals += n
    best = 0
    for i in range(1, n + 1):
        if values[i] < values[best]:
            best = i
    return simplex[best].copy(), values[best], evals


# -- direction grids (plain numpy: called from Python only) -----------------------------------------
def fibonacci_directions(n: int, hemisphere: bool) -> np.ndarray:
    """(n, 3) nearly uniform unit vectors on the sphere (or the upper hemisphere z ≥ 0)."""
    i = np.arange(n, dtype=np.float64)
    z = 1.0 - (i + 0.5) / n if hemisphere else 1.0 - 2.0 * (i + 0.5) / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    return np.ascontiguousarray(np.column_stack([r * np.cos(phi), r * np.sin(phi), z]))
