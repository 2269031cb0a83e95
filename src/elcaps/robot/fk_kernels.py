"""Compiled forward kinematics on flat placements (numba kernels).

A placement is stored as 12 floats: the rotation row-major (0:9) and the translation (9:12).
:func:`joint_placements_one` computes the world placements of compiled joints for one configuration
exactly as Pinocchio's ``forwardKinematics`` does (``oMi[j] = oMi[parent] * jointPlacement[j] * M_j(q)``);
the batch kernels run it over ``N`` configurations in parallel. The compiled arrays (parent, code,
``idx_q``, placement, axis) come from :func:`elcaps.robot.kinematics.compile_kinematics`; the joint type
codes below are their ``code`` values.
"""

from __future__ import annotations

import numba as nb
import numpy as np
import pinocchio as pin

from ..kernel_memory import NO_REFCOUNT
from .sincos import sincos

# Joint type codes of the compiled model.
RX, RY, RZ, REVOLUTE_UNALIGNED = 0, 1, 2, 3
RUBX, RUBY, RUBZ, REVOLUTE_UNBOUNDED_UNALIGNED = 4, 5, 6, 7
PX, PY, PZ, PRISMATIC_UNALIGNED = 8, 9, 10, 11
FREE_FLYER, SPHERICAL, TRANSLATION, PLANAR = 12, 13, 14, 15
MIMIC_REVOLUTE = 16  # rotation of |axis| * q about axis / |axis| (a mimic whose |scaling| != 1)

CHUNK = 256  # configurations per parallel work item
_U = nb.uint64  # unsigned row indices: no negative-index wraparound


def se3_to_flat(m: pin.SE3) -> np.ndarray:
    """A Pinocchio SE3 as the (12,) flat placement ``[R row-major, t]``."""
    out = np.empty(12)
    out[:9] = np.asarray(m.rotation).reshape(9)
    out[9:] = np.asarray(m.translation)
    return out


@nb.njit(cache=True, inline="always")
def _axis_rotation(ux, uy, uz, ca, sa):
    """Rotation of angle (cos ``ca``, sin ``sa``) about unit axis u, as Pinocchio's toRotationMatrix."""
    t = 1.0 - ca
    return (ca + t * ux * ux, t * ux * uy - sa * uz, t * ux * uz + sa * uy,
            t * ux * uy + sa * uz, ca + t * uy * uy, t * uy * uz - sa * ux,
            t * ux * uz - sa * uy, t * uy * uz + sa * ux, ca + t * uz * uz)


@nb.njit(cache=True, inline="always")
def _quat_rotation(x, y, z, w):
    """Eigen's ``Quaternion::toRotationMatrix`` (no normalisation, as Pinocchio)."""
    tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    return (1.0 - (tyy + tzz), txy - twz, txz + twy,
            txy + twz, 1.0 - (txx + tzz), tyz - twx,
            txz - twy, tyz + twx, 1.0 - (txx + tyy))


@nb.njit(cache=True, inline="always")
def _joint_motion(c, q, k, i, ux, uy, uz):
    """Joint motion ``M_j(q)`` as a rotation (9 floats, row-major) and a translation (3 floats)."""
    t0 = t1 = t2 = 0.0
    if c <= REVOLUTE_UNBOUNDED_UNALIGNED:
        if c <= REVOLUTE_UNALIGNED:
            sa, ca = sincos(q[k, i])
        else:
            ca = q[k, i]
            sa = q[k, i + 1]
        if c == RX or c == RUBX:
            r = (1.0, 0.0, 0.0, 0.0, ca, -sa, 0.0, sa, ca)
        elif c == RY or c == RUBY:
            r = (ca, 0.0, sa, 0.0, 1.0, 0.0, -sa, 0.0, ca)
        elif c == RZ or c == RUBZ:
            r = (ca, -sa, 0.0, sa, ca, 0.0, 0.0, 0.0, 1.0)
        else:
            r = _axis_rotation(ux, uy, uz, ca, sa)
    elif c <= PRISMATIC_UNALIGNED:
        r = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        t0, t1, t2 = ux * q[k, i], uy * q[k, i], uz * q[k, i]
    elif c == FREE_FLYER:
        t0, t1, t2 = q[k, i], q[k, i + 1], q[k, i + 2]
        r = _quat_rotation(q[k, i + 3], q[k, i + 4], q[k, i + 5], q[k, i + 6])
    elif c == SPHERICAL:
        r = _quat_rotation(q[k, i], q[k, i + 1], q[k, i + 2], q[k, i + 3])
    elif c == TRANSLATION:
        r = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        t0, t1, t2 = q[k, i], q[k, i + 1], q[k, i + 2]
    elif c == PLANAR:
        t0, t1 = q[k, i], q[k, i + 1]
        ca, sa = q[k, i + 2], q[k, i + 3]
        r = (ca, -sa, 0.0, sa, ca, 0.0, 0.0, 0.0, 1.0)
    else:  # MIMIC_REVOLUTE: angle |axis| * q about axis / |axis|
        n = np.sqrt(ux * ux + uy * uy + uz * uz)
        if n == 0.0:
            r = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        else:
            sa, ca = sincos(n * q[k, i])
            r = _axis_rotation(ux / n, uy / n, uz / n, ca, sa)
    return r, t0, t1, t2


@nb.njit(cache=True, inline="always")
def joint_placement(q, k, j, parent, code, idx_q, placement, axis, out):
    """World placement ``out[j]`` of joint ``j`` for configuration ``q[k]``, from its parent's row of
    ``out`` (computed already; the world for a root joint). The body of :func:`joint_placements_one`."""
    c = code[j]
    if c == RX or c == RY or c == RZ:
        # aligned revolute: the joint rotation mixes two columns of the placement rotation
        x = q[k, _U(idx_q[j])]
        sa, ca = sincos(x)  # (branch free, about 8 ns against 19 for np.sin and np.cos: robot/sincos.py)
        p0, p1, p2 = placement[j, 0], placement[j, 1], placement[j, 2]
        p3, p4, p5 = placement[j, 3], placement[j, 4], placement[j, 5]
        p6, p7, p8 = placement[j, 6], placement[j, 7], placement[j, 8]
        if c == RX:
            l0, l1, l2 = p0, ca * p1 + sa * p2, ca * p2 - sa * p1
            l3, l4, l5 = p3, ca * p4 + sa * p5, ca * p5 - sa * p4
            l6, l7, l8 = p6, ca * p7 + sa * p8, ca * p8 - sa * p7
        elif c == RY:
            l0, l1, l2 = ca * p0 - sa * p2, p1, sa * p0 + ca * p2
            l3, l4, l5 = ca * p3 - sa * p5, p4, sa * p3 + ca * p5
            l6, l7, l8 = ca * p6 - sa * p8, p7, sa * p6 + ca * p8
        else:
            l0, l1, l2 = ca * p0 + sa * p1, ca * p1 - sa * p0, p2
            l3, l4, l5 = ca * p3 + sa * p4, ca * p4 - sa * p3, p5
            l6, l7, l8 = ca * p6 + sa * p7, ca * p7 - sa * p6, p8
        l9, l10, l11 = placement[j, 9], placement[j, 10], placement[j, 11]
    else:
        r, t0, t1, t2 = _joint_motion(c, q, k, idx_q[j], axis[j, 0], axis[j, 1], axis[j, 2])
        # local = placement * M_j
        l0 = placement[j, 0] * r[0] + placement[j, 1] * r[3] + placement[j, 2] * r[6]
        l1 = placement[j, 0] * r[1] + placement[j, 1] * r[4] + placement[j, 2] * r[7]
        l2 = placement[j, 0] * r[2] + placement[j, 1] * r[5] + placement[j, 2] * r[8]
        l3 = placement[j, 3] * r[0] + placement[j, 4] * r[3] + placement[j, 5] * r[6]
        l4 = placement[j, 3] * r[1] + placement[j, 4] * r[4] + placement[j, 5] * r[7]
        l5 = placement[j, 3] * r[2] + placement[j, 4] * r[5] + placement[j, 5] * r[8]
        l6 = placement[j, 6] * r[0] + placement[j, 7] * r[3] + placement[j, 8] * r[6]
        l7 = placement[j, 6] * r[1] + placement[j, 7] * r[4] + placement[j, 8] * r[7]
        l8 = placement[j, 6] * r[2] + placement[j, 7] * r[5] + placement[j, 8] * r[8]
        l9 = placement[j, 9] + placement[j, 0] * t0 + placement[j, 1] * t1 + placement[j, 2] * t2
        l10 = placement[j, 10] + placement[j, 3] * t0 + placement[j, 4] * t1 + placement[j, 5] * t2
        l11 = placement[j, 11] + placement[j, 6] * t0 + placement[j, 7] * t1 + placement[j, 8] * t2
    p = parent[j]
    if p < 0:
        out[j, 0], out[j, 1], out[j, 2], out[j, 3], out[j, 4], out[j, 5] = l0, l1, l2, l3, l4, l5
        out[j, 6], out[j, 7], out[j, 8], out[j, 9], out[j, 10], out[j, 11] = l6, l7, l8, l9, l10, l11
    else:
        pu = _U(p)  # (unsigned: no negative-index wraparound)
        m0, m1, m2, m3, m4, m5 = out[pu, 0], out[pu, 1], out[pu, 2], out[pu, 3], out[pu, 4], out[pu, 5]
        m6, m7, m8, m9, m10, m11 = out[pu, 6], out[pu, 7], out[pu, 8], out[pu, 9], out[pu, 10], out[pu, 11]
        # (every product is computed before the first store: a store to ``out`` could alias the loads)
        o0 = m0 * l0 + m1 * l3 + m2 * l6
        o1 = m0 * l1 + m1 * l4 + m2 * l7
        o2 = m0 * l2 + m1 * l5 + m2 * l8
        o3 = m3 * l0 + m4 * l3 + m5 * l6
        o4 = m3 * l1 + m4 * l4 + m5 * l7
        o5 = m3 * l2 + m4 * l5 + m5 * l8
        o6 = m6 * l0 + m7 * l3 + m8 * l6
        o7 = m6 * l1 + m7 * l4 + m8 * l7
        o8 = m6 * l2 + m7 * l5 + m8 * l8
        o9 = m9 + m0 * l9 + m1 * l10 + m2 * l11
        o10 = m10 + m3 * l9 + m4 * l10 + m5 * l11
        o11 = m11 + m6 * l9 + m7 * l10 + m8 * l11
        out[j, 0], out[j, 1], out[j, 2], out[j, 3], out[j, 4], out[j, 5] = o0, o1, o2, o3, o4, o5
        out[j, 6], out[j, 7], out[j, 8], out[j, 9], out[j, 10], out[j, 11] = o6, o7, o8, o9, o10, o11


@nb.njit(cache=True, **NO_REFCOUNT)
def joint_placements_one(q, k, parent, code, idx_q, placement, axis, out, select=None, want=True):
    """World placements of the compiled joints for configuration ``q[k]`` (no allocation).

    Parameters
    ----------
    q : (N, nq) configurations; k : the row to use.
    parent, code, idx_q : (J,) int64; placement : (J, 12); axis : (J, 3)  (see :class:`Kinematics`).
    out : (J, 12) written with ``[R row-major, t]`` per joint.
    select : optional (J,) bool: only the joints with ``select[j] == want`` are computed (their
        parents must be computed already or selected too). An empty array selects every joint, like
        None (callers that pass an array in both cases share one compiled specialisation).

    Rows are indexed, never sliced, so that the hot loop creates no array views.
    """
    for j in range(parent.shape[0]):
        if select is not None:
            if select.shape[0] > 0 and select[j] != want:
                continue
        joint_placement(q, k, j, parent, code, idx_q, placement, axis, out)


@nb.njit(cache=True, inline="always")
def compose(m, p, out):
    """``out = m * p`` for flat placements (12,) (rotation row-major, translation)."""
    for a in range(3):
        for b in range(3):
            out[3 * a + b] = m[3 * a] * p[b] + m[3 * a + 1] * p[3 + b] + m[3 * a + 2] * p[6 + b]
        out[9 + a] = m[9 + a] + m[3 * a] * p[9] + m[3 * a + 1] * p[10] + m[3 * a + 2] * p[11]


@nb.njit(cache=True, parallel=True)
def _joint_placements_batch(q, parent, code, idx_q, placement, axis, out):
    n = q.shape[0]
    nchunks = (n + CHUNK - 1) // CHUNK
    for c in nb.prange(nchunks):
        for k in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            joint_placements_one(q, k, parent, code, idx_q, placement, axis, out[k])


@nb.njit(cache=True, parallel=True)
def _frame_placements_batch(q, parent, code, idx_q, placement, axis, fjoint, fplace, out):
    n = q.shape[0]
    nchunks = (n + CHUNK - 1) // CHUNK
    ident = np.zeros(12)
    ident[0] = ident[4] = ident[8] = 1.0
    for c in nb.prange(nchunks):
        oMi = np.empty((parent.shape[0], 12))
        for k in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            joint_placements_one(q, k, parent, code, idx_q, placement, axis, oMi)
            for f in range(fjoint.shape[0]):
                j = fjoint[f]
                if j < 0:
                    compose(ident, fplace[f], out[k, f])
                else:
                    compose(oMi[j], fplace[f], out[k, f])
