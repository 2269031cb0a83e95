"""Batched interpolation along Pinocchio's Lie groups: ``pin.integrate(model, q0, t * v)`` for many rows.

Scalar joints add ``t * v``; continuous (revolute-unbounded) joints rotate their (cos, sin) pair;
free-flyer and spherical joints compose their quaternion with ``exp(t * omega)`` (and the free
flyer's translation with the ``SE(3)`` exponential). A model with any other joint type falls back to
``pin.integrate`` row by row. Used by :mod:`elcaps.check.motion`; tested against ``pin.interpolate``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


class InterpolationPlan:
    """How to interpolate the configurations of one model, joint group by joint group."""

    def __init__(self, model: pin.Model) -> None:
        scalar_q, scalar_v, cont_q, cont_v, free_q, free_v, sph_q, sph_v, other = [], [], [], [], [], [], [], [], []
        for j in model.joints[1:]:
            name = j.shortname()
            iq, iv = j.idx_q, j.idx_v
            if j.nq == 1 and j.nv == 1:
                scalar_q.append(iq)
                scalar_v.append(iv)
            elif name == "JointModelFreeFlyer":
                free_q.append(iq)
                free_v.append(iv)
            elif name == "JointModelSpherical":
                sph_q.append(iq)
                sph_v.append(iv)
            elif name.startswith("JointModelRevoluteUnbounded") or name.startswith("JointModelRUB"):
                cont_q.append(iq)
                cont_v.append(iv)
            else:
                other.append(j.id)
        self.model = model
        self.scalar = (np.array(scalar_q, dtype=np.int64), np.array(scalar_v, dtype=np.int64))
        self.continuous = (np.array(cont_q, dtype=np.int64), np.array(cont_v, dtype=np.int64))
        self.free = list(zip(free_q, free_v, strict=True))
        self.spherical = list(zip(sph_q, sph_v, strict=True))
        self.generic = bool(other)  # some joint type without a vectorised rule: pin.integrate per row


def interpolate(model: pin.Model, q0: np.ndarray, v: np.ndarray, t: np.ndarray,
                plan: InterpolationPlan | None = None) -> np.ndarray:
    """Batched ``pin.integrate(model, q0[i], t[i] * v[i])``, i.e. ``pin.interpolate`` along ``v``.

    Parameters
    ----------
    model : the Pinocchio model.
    q0 : (K, nq) start configurations.
    v : (K, nv) tangents ``pin.difference(model, q0, q1)``.
    t : (K,) fractions.

    Returns
    -------
    (K, nq) float64 configurations.
    """
    plan = plan or InterpolationPlan(model)
    q0 = np.asarray(q0, dtype=np.float64)
    tv = np.asarray(v, dtype=np.float64) * np.asarray(t, dtype=np.float64)[:, None]
    if plan.generic:
        return np.array([pin.integrate(model, a, b) for a, b in zip(q0, tv, strict=True)]).reshape(q0.shape)
    out = q0.copy()
    iq, iv = plan.scalar
    out[:, iq] += tv[:, iv]
    iq, iv = plan.continuous
    if len(iq):
        c, s = q0[:, iq], q0[:, iq + 1]
        w = tv[:, iv]
        cw, sw = np.cos(w), np.sin(w)
        nc, ns = c * cw - s * sw, s * cw + c * sw
        norm = np.hypot(nc, ns)
        out[:, iq], out[:, iq + 1] = nc / norm, ns / norm
    for iq, iv in plan.free:
        quat0 = q0[:, iq + 3:iq + 7]
        lin, ang = tv[:, iv:iv + 3], tv[:, iv + 3:iv + 6]
        rot0 = _quat_matrix(quat0)
        out[:, iq:iq + 3] = q0[:, iq:iq + 3] + np.einsum("kij,kj->ki", rot0, _exp_translation(lin, ang))
        out[:, iq + 3:iq + 7] = _quat_compose(quat0, ang)
    for iq, iv in plan.spherical:
        out[:, iq:iq + 4] = _quat_compose(q0[:, iq:iq + 4], tv[:, iv:iv + 3])
    return out


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    """(K, 4) unit quaternions (x, y, z, w) → (K, 3, 3) rotation matrices."""
    x, y, z, w = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=1)


def _quat_compose(quat0: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """(K, 4) ``quat0 ⊗ exp(omega)``, normalised, signed like Pinocchio (positive dot with quat0)."""
    theta = np.linalg.norm(omega, axis=1)
    half = 0.5 * theta
    small = theta < 1e-8
    k = np.where(small, 0.5 - theta ** 2 / 48.0, np.sin(half) / np.where(small, 1.0, theta))
    bx, by, bz = (omega * k[:, None]).T
    bw = np.cos(half)
    ax, ay, az, aw = quat0.T
    res = np.stack([aw * bx + ax * bw + ay * bz - az * by,
                    aw * by - ax * bz + ay * bw + az * bx,
                    aw * bz + ax * by - ay * bx + az * bw,
                    aw * bw - ax * bx - ay * by - az * bz], axis=-1)
    sign = np.where((res * quat0).sum(axis=1) < 0, -1.0, 1.0)
    return res * (sign / np.linalg.norm(res, axis=1))[:, None]


def _exp_translation(lin: np.ndarray, ang: np.ndarray) -> np.ndarray:
    """(K, 3) translation of ``exp6((lin, ang))``: ``V(ang) lin``."""
    theta2 = (ang ** 2).sum(axis=1)
    theta = np.sqrt(theta2)
    small = theta < 1e-5
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 0.5 - theta2 / 24.0, (1 - np.cos(theta)) / safe ** 2)
    b = np.where(small, 1.0 / 6.0 - theta2 / 120.0, (theta - np.sin(theta)) / safe ** 3)
    wxl = np.cross(ang, lin)
    return lin + a[:, None] * wxl + b[:, None] * np.cross(ang, wxl)


__all__ = ["InterpolationPlan", "interpolate"]
