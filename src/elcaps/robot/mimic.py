"""Mimic joints compiled onto the joint codes of :mod:`elcaps.robot.fk_kernels`.

A mimic joint (``JointModelMimic``, URDF ``<mimic>`` loaded with ``mimic=True``) has no coordinate
of its own: ``q_secondary = scaling * q[idx_q of the primary] + offset``. A revolute or prismatic
secondary is compiled as ``placement * M(offset)`` (folded into ``placement``) followed by a
rotation / translation of ``scaling * q_primary`` about / along ``axis``. Every compiled mimic joint
is checked against Pinocchio's own ``calc`` at several values of the primary; any other mimic (or a
primary that is not a one-coordinate joint) raises :class:`UnsupportedJointError`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import UnsupportedJointError
from .fk_kernels import MIMIC_REVOLUTE, PRISMATIC_UNALIGNED, REVOLUTE_UNALIGNED, joint_placements_one, se3_to_flat

MIMIC_PROBES = (-1.3, -0.4, 0.25, 0.9, 2.1)  # values of the primary at which a compiled mimic is verified
MIMIC_TOLERANCE = 1e-13


def mimic_joint(model: pin.Model, j: int) -> tuple[int, int, np.ndarray, np.ndarray]:
    """Compile mimic joint ``j``: (code, idx_q, placement (12,), axis (3,)).

    ``M(t)`` is the mimic's motion when its primary is at ``t`` (Pinocchio's ``calc``). A revolute
    secondary satisfies ``M(t) = M(0) * Rot(u, s t)``, a prismatic one ``M(t) = M(0) * Trans(s t u)``;
    ``M(0)`` is folded into the placement and ``s u`` read from ``M(0)^-1 M(t)``. The result is
    verified against ``calc`` at :data:`MIMIC_PROBES`; a mismatch raises UnsupportedJointError.
    """
    joint = model.joints[j]
    mimic = joint.extract()
    name = model.names[j]
    primaries = [int(b) for a, b in zip(model.mimicking_joints, model.mimicked_joints, strict=True) if int(a) == j]
    if len(primaries) != 1 or model.joints[primaries[0]].nq != 1:
        raise UnsupportedJointError(name, "JointModelMimic of a joint with other than one coordinate",
                                    ["mimic of a one-coordinate revolute or prismatic joint"])
    scaling, i = float(mimic.scaling), int(joint.idx_q)
    jdata = joint.createData()

    def motion(t: float) -> pin.SE3:
        q = pin.neutral(model)
        q[i] = t
        joint.calc(jdata, q)
        return pin.SE3(jdata.M)

    m0 = motion(0.0)
    t = 0.5 / max(1.0, abs(scaling))  # |scaling * t| <= 0.5 rad: log3 is unambiguous
    rel = m0.inverse() * motion(t)
    if np.abs(rel.rotation - np.eye(3)).max() <= MIMIC_TOLERANCE:  # prismatic
        c, ax = PRISMATIC_UNALIGNED, rel.translation / t
    else:  # revolute: v = s u, so Rot(u, s q) = Rot(v / |v|, |v| q)
        v = pin.log3(rel.rotation) / t
        c = REVOLUTE_UNALIGNED if abs(scaling) == 1.0 else MIMIC_REVOLUTE
        size = 1.0 if c == REVOLUTE_UNALIGNED else abs(scaling)
        ax = _snap_axis(v / np.linalg.norm(v) * size, size)
    place = se3_to_flat(model.jointPlacements[j] * m0)
    axis = np.asarray(ax, dtype=np.float64).reshape(1, 3)
    for tp in MIMIC_PROBES:
        out = np.empty((1, 12))
        q = np.zeros((1, model.nq))
        q[0, i] = tp
        joint_placements_one(q, 0, np.array([-1], dtype=np.int64), np.array([c], dtype=np.int64),
                             np.array([i], dtype=np.int64), place.reshape(1, 12), axis, out)
        want = se3_to_flat(model.jointPlacements[j] * motion(tp))
        if np.abs(out[0] - want).max() > 1e-12:
            raise UnsupportedJointError(name, "JointModelMimic whose motion is not a revolute or prismatic "
                                        "joint's", ["mimic of a one-coordinate revolute or prismatic joint"])
    return c, i, place, np.asarray(ax, dtype=np.float64)


def _snap_axis(ax: np.ndarray, size: float) -> np.ndarray:
    """``ax`` (3,) of norm ``size``, made exact when it is within 1e-14 of a coordinate axis."""
    tiny = np.abs(ax) <= 1e-14 * size
    if tiny.sum() == 2:
        return np.where(tiny, 0.0, np.sign(ax) * size)
    return ax
