"""Minimum-volume enclosing ellipsoid (Khachiyan's algorithm with Todd–Yildirim away steps).

The ellipsoid ``{x : (x - c)ᵀ A (x - c) ≤ 1}`` is computed on the convex hull's vertices to a
relative tolerance, then scaled by the largest normalised radius of the input points so that it
encloses all of them exactly (the minimum-volume ellipsoid is affine-invariant, so the scaled
one is within the tolerance of optimal).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..geometry.shapes import Ellipsoid
from .prepare import PointSet


def mvee(points: np.ndarray, tol: float = 1e-5, max_iter: int = 100000) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_mvee` on ``points`` as a C-contiguous float64 array, ``tol`` float, ``max_iter`` int:
    one compiled specialisation whatever the caller passes (each one costs seconds to compile)."""
    return _mvee(np.ascontiguousarray(points, dtype=np.float64), float(tol), int(max_iter))


@njit(cache=True)
def _mvee(points: np.ndarray, tol: float, max_iter: int) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-volume enclosing ellipsoid of full-dimensional ``points`` (K, d).

    Khachiyan's barycentric iteration with Todd–Yildirim away steps and rank-one updates of the
    lifted moment matrix's inverse. Stops when every ``m_i ≤ (1 + tol)(d + 1)`` and every
    support point has ``m_i ≥ (1 - tol)(d + 1)``, which makes the ellipsoid scaled to contain
    the points at most ``(1 + tol)^(d/2)`` times larger than the optimum.

    Returns (center (d,), shape matrix A (d, d)) with the ellipsoid ``(x-c)ᵀ A (x-c) ≤ 1``
    (the points are inside up to the tolerance; scale it to certify).
    """
    k, d = points.shape
    n = d + 1
    q = np.ones((k, n))
    q[:, :d] = points
    u = np.full(k, 1.0 / k)
    xi = np.linalg.inv((q * u[:, None]).T @ q)
    m = np.empty(k)
    qx = q @ xi
    for i in range(k):
        m[i] = qx[i] @ q[i]
    for it in range(max_iter):
        jp = np.argmax(m)
        jm = -1
        mmin = np.inf
        for i in range(k):
            if u[i] > 0.0 and m[i] < mmin:
                mmin = m[i]
                jm = i
        up = m[jp] - n
        down = n - mmin
        if up <= tol * n and down <= tol * n:
            break
        if up >= down:
            j = jp
            kappa = m[jp]
            step = (kappa - n) / (n * (kappa - 1.0))
        else:
            j = jm
            kappa = mmin
            lim = -u[j] / (1.0 - u[j]) if u[j] < 1.0 else -1.0
            step = (kappa - n) / (n * (kappa - 1.0)) if kappa > 1.0 + 1e-12 else lim
            if step < lim:
                step = lim
        u *= 1.0 - step
        u[j] += step
        if u[j] < 1e-300:
            u[j] = 0.0
        if it % 200 == 199:  # refresh against drift
            xi = np.linalg.inv((q * u[:, None]).T @ q)
            qx = q @ xi
            for i in range(k):
                m[i] = qx[i] @ q[i]
            continue
        # X' = (1 - s) X + s q_j q_jᵀ  ->  Sherman–Morrison for X'^-1 and m'
        g = np.zeros(n)
        for r in range(n):
            for t in range(n):
                g[r] += xi[r, t] * q[j, t]
        denom = (1.0 - step) + step * kappa
        xi = (xi - (step / denom) * np.outer(g, g)) / (1.0 - step)
        qg = q @ g
        for i in range(k):
            m[i] = (m[i] - step * qg[i] * qg[i] / denom) / (1.0 - step)
    c = points.T @ u
    cov = (points * u[:, None]).T @ points - np.outer(c, c)
    a = np.linalg.inv(cov) / d
    return c, a


def ellipsoid_frame(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shape matrix A (3, 3) -> (rotation (3, 3) with det +1, radii (3,))."""
    w, v = np.linalg.eigh(0.5 * (a + a.T))
    w = np.maximum(w, 1e-300)
    if np.linalg.det(v) < 0:
        v[:, 0] = -v[:, 0]
    return v, 1.0 / np.sqrt(w)


def ellipsoid_search(ps: PointSet, tol: float = 1e-4) -> Ellipsoid:
    """Minimum-volume ellipsoid of a prepared point set (world frame), scaled to reach every input point."""
    c, a = mvee(ps.hull, tol)
    rot, radii = ellipsoid_frame(a)
    center = ps.to_world(c)
    radii = np.maximum(radii * ps.scale, ps.tiny)
    y = (ps.points - center) @ rot / radii
    rho = float(np.sqrt(np.max(np.sum(y * y, axis=1))))
    if rho > 0:
        radii = radii * rho
    return Ellipsoid(center, rot, np.maximum(radii, ps.tiny))


