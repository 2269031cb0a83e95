"""Batched forward kinematics compiled from a Pinocchio model.

:func:`compile_kinematics` flattens the joints that some frames depend on into arrays (parent,
placement, type code, ``idx_q``, axis); :func:`joint_placements_one` (numba) computes their world
placements for one configuration exactly as Pinocchio's ``forwardKinematics`` does
(``oMi[j] = oMi[parent] * jointPlacement[j] * M_j(q)``, :mod:`elcaps.robot.fk_kernels`), and
:class:`Kinematics` runs it over ``N`` configurations in parallel.

A placement is stored as 12 floats: the rotation row-major (0:9) and the translation (9:12).

Supported joints (Pinocchio short names): RX, RY, RZ, RevoluteUnaligned, RUBX, RUBY, RUBZ,
RevoluteUnboundedUnaligned (continuous: ``q = (cos, sin)``), PX, PY, PZ, PrismaticUnaligned,
FreeFlyer (``q = (x, y, z, qx, qy, qz, qw)``), Spherical (``q = (qx, qy, qz, qw)``), Translation,
Planar (``q = (x, y, cos, sin)``). URDF fixed joints are not joints in Pinocchio: they become frames,
whose placement relative to their parent joint is applied by :meth:`Kinematics.frame_placements`.

Mimic joints are compiled by :mod:`elcaps.robot.mimic`; the numba kernels live in
:mod:`elcaps.robot.fk_kernels` (their names are re-exported here for the checker's kernels).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import UnsupportedJointError
from .fk_kernels import (
    CHUNK,
    FREE_FLYER,
    MIMIC_REVOLUTE,
    PLANAR,
    PRISMATIC_UNALIGNED,
    PX,
    PY,
    PZ,
    REVOLUTE_UNALIGNED,
    REVOLUTE_UNBOUNDED_UNALIGNED,
    RUBX,
    RUBY,
    RUBZ,
    RX,
    RY,
    RZ,
    SPHERICAL,
    TRANSLATION,
    _frame_placements_batch,
    _joint_placements_batch,
    compose,
    joint_placements_one,
    se3_to_flat,
)
from .mimic import mimic_joint

__all__ = [
    "CHUNK", "FREE_FLYER", "JOINT_CODES", "MIMIC_REVOLUTE", "PLANAR", "PRISMATIC_UNALIGNED", "PX", "PY", "PZ",
    "REVOLUTE_UNALIGNED", "REVOLUTE_UNBOUNDED_UNALIGNED", "RUBX", "RUBY", "RUBZ", "RX", "RY", "RZ", "SPHERICAL",
    "TRANSLATION", "Kinematics", "compile_kinematics", "compose", "joint_placements_one", "se3_to_flat",
]

JOINT_CODES: dict[str, int] = {
    "JointModelRX": RX, "JointModelRY": RY, "JointModelRZ": RZ,
    "JointModelRevoluteUnaligned": REVOLUTE_UNALIGNED,
    "JointModelRUBX": RUBX, "JointModelRUBY": RUBY, "JointModelRUBZ": RUBZ,
    "JointModelRevoluteUnboundedUnaligned": REVOLUTE_UNBOUNDED_UNALIGNED,
    "JointModelPX": PX, "JointModelPY": PY, "JointModelPZ": PZ,
    "JointModelPrismaticUnaligned": PRISMATIC_UNALIGNED,
    "JointModelFreeFlyer": FREE_FLYER, "JointModelSpherical": SPHERICAL,
    "JointModelTranslation": TRANSLATION, "JointModelPlanar": PLANAR,
}
_AXES = {RX: (1.0, 0.0, 0.0), RY: (0.0, 1.0, 0.0), RZ: (0.0, 0.0, 1.0),
         RUBX: (1.0, 0.0, 0.0), RUBY: (0.0, 1.0, 0.0), RUBZ: (0.0, 0.0, 1.0),
         PX: (1.0, 0.0, 0.0), PY: (0.0, 1.0, 0.0), PZ: (0.0, 0.0, 1.0)}


@dataclass(frozen=True, eq=False)
class Kinematics:
    """The joints some frames depend on, compiled into flat arrays.

    Attributes
    ----------
    joint_ids : (J,) int64
        Pinocchio joint index of each compiled joint, parents before children.
    parent : (J,) int64
        Index in the compiled arrays of each joint's parent (-1: the universe).
    code : (J,) int64
        Joint type code.
    idx_q : (J,) int64
        First index of the joint in the configuration vector.
    placement : (J, 12) float64
        Placement of the joint in its parent joint's frame (Pinocchio's ``jointPlacements``).
    axis : (J, 3) float64
        Joint axis (revolute / prismatic joints). For a mimic joint, ``scaling`` times the unit
        axis (its ``idx_q`` is the primary's; the mimic's offset is folded into ``placement``).
    nq : int
        Length of a configuration vector.
    """

    joint_ids: np.ndarray
    parent: np.ndarray
    code: np.ndarray
    idx_q: np.ndarray
    placement: np.ndarray
    axis: np.ndarray
    nq: int

    @property
    def njoints(self) -> int:
        return len(self.joint_ids)

    def index_of(self, joint_id: int) -> int:
        """Compiled index of Pinocchio joint ``joint_id`` (-1 for the universe)."""
        if joint_id == 0:
            return -1
        return int(np.flatnonzero(self.joint_ids == joint_id)[0])

    def joint_placements(self, q: np.ndarray) -> np.ndarray:
        """World placements of the compiled joints.

        Parameters
        ----------
        q : (N, nq) float64 configurations (already validated).

        Returns
        -------
        (N, J, 12) flat placements ``[R row-major, t]``.
        """
        q = np.ascontiguousarray(q, dtype=np.float64)
        out = np.empty((q.shape[0], self.njoints, 12))
        _joint_placements_batch(q, self.parent, self.code, self.idx_q, self.placement, self.axis, out)
        return out

    def frame_placements(self, model: pin.Model, q: np.ndarray, frame_ids: Sequence[int]) -> np.ndarray:
        """World placements of Pinocchio frames ``frame_ids`` (F,) for ``q`` (N, nq) -> (N, F, 12).

        Equal to ``forwardKinematics`` + ``updateFramePlacements`` (``data.oMf``).
        """
        q = np.ascontiguousarray(q, dtype=np.float64)
        fj = np.array([self.index_of(model.frames[f].parentJoint) for f in frame_ids], dtype=np.int64)
        fp = np.array([se3_to_flat(model.frames[f].placement) for f in frame_ids]).reshape(-1, 12)
        out = np.empty((q.shape[0], len(fj), 12))
        _frame_placements_batch(q, self.parent, self.code, self.idx_q, self.placement, self.axis, fj, fp, out)
        return out


def _joint_axis(model: pin.Model, j: int, linear: bool) -> np.ndarray:
    """The unit axis of a one-dof unaligned joint, read from its motion subspace ``S`` (6,)
    (not every joint binding exposes ``axis``)."""
    joint = model.joints[j]
    jdata = joint.createData()
    joint.calc(jdata, pin.neutral(model))
    s = np.asarray(jdata.S, dtype=np.float64).reshape(6)
    return s[:3].copy() if linear else s[3:].copy()


def compile_kinematics(model: pin.Model, joint_ids: Sequence[int] | None = None) -> Kinematics:
    """Compile the joints of ``model`` that ``joint_ids`` (and their ancestors) need.

    Parameters
    ----------
    model : pinocchio.Model
    joint_ids : Pinocchio joint indices whose placements are wanted (default: all joints).

    Raises
    ------
    UnsupportedJointError
        If a needed joint has a type the compiled kinematics does not handle.
    """
    wanted = range(1, model.njoints) if joint_ids is None else joint_ids
    needed: set[int] = set()
    for j in wanted:
        j = int(j)
        while j > 0 and j not in needed:
            needed.add(j)
            j = model.parents[j]
    order = sorted(needed)  # Pinocchio orders parents before children
    index = {j: i for i, j in enumerate(order)}
    nj = len(order)
    parent = np.full(nj, -1, dtype=np.int64)
    code = np.zeros(nj, dtype=np.int64)
    idx_q = np.zeros(nj, dtype=np.int64)
    placement = np.zeros((nj, 12))
    axis = np.zeros((nj, 3))
    for i, j in enumerate(order):
        joint = model.joints[j]
        kind = joint.shortname()
        if kind == "JointModelMimic":
            p = model.parents[j]
            parent[i] = index[p] if p > 0 else -1
            code[i], idx_q[i], placement[i], axis[i] = mimic_joint(model, j)
            continue
        if kind not in JOINT_CODES:
            raise UnsupportedJointError(model.names[j], kind, JOINT_CODES)
        c = JOINT_CODES[kind]
        code[i] = c
        idx_q[i] = joint.idx_q
        p = model.parents[j]
        parent[i] = index[p] if p > 0 else -1
        placement[i] = se3_to_flat(model.jointPlacements[j])
        if c in _AXES:
            axis[i] = _AXES[c]
        elif c in (REVOLUTE_UNALIGNED, REVOLUTE_UNBOUNDED_UNALIGNED, PRISMATIC_UNALIGNED):
            axis[i] = _joint_axis(model, j, c == PRISMATIC_UNALIGNED)
    return Kinematics(np.array(order, dtype=np.int64), parent, code, idx_q, placement, axis, int(model.nq))
