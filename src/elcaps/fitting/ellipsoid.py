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


@njit(cache=True, nogil=True)
def _inv_small(a: np.ndarray) -> np.ndarray:
    """Inverse of a small (n, n) matrix (Gauss–Jordan with partial pivoting; a zero pivot is
    replaced by 1e-300 so that a singular matrix gives huge, not undefined, entries)."""
    n = a.shape[0]
    m = a.copy()
    out = np.eye(n)
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(m[r, col]) > abs(m[piv, col]):
                piv = r
        if piv != col:
            for t in range(n):
                m[col, t], m[piv, t] = m[piv, t], m[col, t]
                out[col, t], out[piv, t] = out[piv, t], out[col, t]
        p = m[col, col]
        if abs(p) < 1e-300:
            p = 1e-300
        for t in range(n):
            m[col, t] /= p
            out[col, t] /= p
        for r in range(n):
            if r != col:
                f = m[r, col]
                if f != 0.0:
                    for t in range(n):
                        m[r, t] -= f * m[col, t]
                        out[r, t] -= f * out[col, t]
    return out


@njit(cache=True, nogil=True)
def _lifted_inverse(q: np.ndarray, u: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``X⁻¹`` for the lifted moment matrix ``X = Σ u_i q_i q_iᵀ`` of ``q`` (K, n), weights ``u``
    (K,); fills ``m`` (K,) with ``m_i = q_iᵀ X⁻¹ q_i``. Returns ``X⁻¹`` (n, n)."""
    k, n = q.shape
    x = np.zeros((n, n))
    for i in range(k):
        for r in range(n):
            w = u[i] * q[i, r]
            for t in range(n):
                x[r, t] += w * q[i, t]
    xi = _inv_small(x)
    for i in range(k):
        s = 0.0
        for r in range(n):
            g = 0.0
            for t in range(n):
                g += q[i, t] * xi[t, r]
            s += g * q[i, r]
        m[i] = s
    return xi


@njit(cache=True, nogil=True)
def _mvee(points: np.ndarray, tol: float, max_iter: int) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-volume enclosing ellipsoid of full-dimensional ``points`` (K, d).

    Khachiyan's barycentric iteration with Todd–Yildirim away steps and rank-one updates of the
    lifted moment matrix's inverse. Stops when every ``m_i ≤ (1 + tol)(d + 1)`` and every
    support point has ``m_i ≥ (1 - tol)(d + 1)``, which makes the ellipsoid scaled to contain
    the points at most ``(1 + tol)^(d/2)`` times larger than the optimum.

    Returns (center (d,), shape matrix A (d, d)) with the ellipsoid ``(x-c)ᵀ A (x-c) ≤ 1``
    (the points are inside up to the tolerance; scale it to certify). Scalar loops only (fast to
    compile; the matrices are at most 4 × 4).
    """
    k, d = points.shape
    n = d + 1
    q = np.ones((k, n))
    for i in range(k):
        for t in range(d):
            q[i, t] = points[i, t]
    u = np.full(k, 1.0 / k)
    m = np.empty(k)
    g = np.empty(n)
    xi = _lifted_inverse(q, u, m)
    for it in range(max_iter):
        jp: int = 0
        jm: int = -1
        mmin = np.inf
        for i in range(k):
            if m[i] > m[jp]:
                jp = i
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
        for i in range(k):
            u[i] *= 1.0 - step
        u[j] += step
        if u[j] < 1e-300:
            u[j] = 0.0
        if it % 200 == 199:  # refresh against drift
            xi = _lifted_inverse(q, u, m)
            continue
        # X' = (1 - s) X + s q_j q_jᵀ  ->  Sherman–Morrison for X'^-1 and m'
        for r in range(n):
            g[r] = 0.0
            for t in range(n):
                g[r] += xi[r, t] * q[j, t]
        denom = (1.0 - step) + step * kappa
        f = step / denom
        for r in range(n):
            for t in range(n):
                xi[r, t] = (xi[r, t] - f * (g[r] * g[t])) / (1.0 - step)
        for i in range(k):
            qg = 0.0
            for t in range(n):
                qg += q[i, t] * g[t]
            m[i] = (m[i] - step * qg * qg / denom) / (1.0 - step)
    c = np.zeros(d)
    for i in range(k):
        for t in range(d):
            c[t] += points[i, t] * u[i]
    cov = np.zeros((d, d))
    for i in range(k):
        for r in range(d):
            w = points[i, r] * u[i]
            for t in range(d):
                cov[r, t] += w * points[i, t]
    for r in range(d):
        for t in range(d):
            cov[r, t] -= c[r] * c[t]
    a = _inv_small(cov)
    for r in range(d):
        for t in range(d):
            a[r, t] /= d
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


