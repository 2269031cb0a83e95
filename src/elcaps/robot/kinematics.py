"""Batched forward kinematics compiled from a Pinocchio model.

:func:`compile_kinematics` flattens the joints that some frames depend on into arrays (parent,
placement, type code, ``idx_q``, axis); :func:`joint_placements_one` (numba) computes their world
placements for one configuration exactly as Pinocchio's ``forwardKinematics`` does
(``oMi[j] = oMi[parent] * jointPlacement[j] * M_j(q)``), and :class:`Kinematics` runs it over
``N`` configurations in parallel.

A placement is stored as 12 floats: the rotation row-major (0:9) and the translation (9:12).

Supported joints (Pinocchio short names): RX, RY, RZ, RevoluteUnaligned, RUBX, RUBY, RUBZ,
RevoluteUnboundedUnaligned (continuous: ``q = (cos, sin)``), PX, PY, PZ, PrismaticUnaligned,
FreeFlyer (``q = (x, y, z, qx, qy, qz, qw)``), Spherical (``q = (qx, qy, qz, qw)``), Translation,
Planar (``q = (x, y, cos, sin)``). URDF fixed joints are not joints in Pinocchio: they become frames,
whose placement relative to their parent joint is applied by :meth:`Kinematics.frame_placements`.

Mimic joints (``JointModelMimic``, URDF ``<mimic>`` loaded with ``mimic=True``) have no coordinate
of their own: ``q_secondary = scaling * q[idx_q of the primary] + offset``. A revolute or prismatic
secondary is compiled as ``placement * M(offset)`` (folded into ``placement``) followed by a
rotation / translation of ``scaling * q_primary`` about / along ``axis``; see :func:`_mimic_joint`.
Every compiled mimic joint is checked against Pinocchio's own ``calc`` at several values of the
primary; any other mimic (or a primary that is not a one-coordinate joint) raises
:class:`UnsupportedJointError`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numba as nb
import numpy as np
import pinocchio as pin

from ..errors import UnsupportedJointError

# Joint type codes of the compiled model.
RX, RY, RZ, REVOLUTE_UNALIGNED = 0, 1, 2, 3
RUBX, RUBY, RUBZ, REVOLUTE_UNBOUNDED_UNALIGNED = 4, 5, 6, 7
PX, PY, PZ, PRISMATIC_UNALIGNED = 8, 9, 10, 11
FREE_FLYER, SPHERICAL, TRANSLATION, PLANAR = 12, 13, 14, 15
MIMIC_REVOLUTE = 16  # rotation of |axis| * q about axis / |axis| (a mimic whose |scaling| != 1)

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

CHUNK = 256  # configurations per parallel work item


def se3_to_flat(m: pin.SE3) -> np.ndarray:
    """A Pinocchio SE3 as the (12,) flat placement ``[R row-major, t]``."""
    out = np.empty(12)
    out[:9] = np.asarray(m.rotation).reshape(9)
    out[9:] = np.asarray(m.translation)
    return out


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


_MIMIC_PROBES = (-1.3, -0.4, 0.25, 0.9, 2.1)  # values of the primary at which a compiled mimic is verified
_MIMIC_TOLERANCE = 1e-13


def _mimic_joint(model: pin.Model, j: int) -> tuple[int, int, np.ndarray, np.ndarray]:
    """Compile mimic joint ``j``: (code, idx_q, placement (12,), axis (3,)).

    ``M(t)`` is the mimic's motion when its primary is at ``t`` (Pinocchio's ``calc``). A revolute
    secondary satisfies ``M(t) = M(0) * Rot(u, s t)``, a prismatic one ``M(t) = M(0) * Trans(s t u)``;
    ``M(0)`` is folded into the placement and ``s u`` read from ``M(0)^-1 M(t)``. The result is
    verified against ``calc`` at :data:`_MIMIC_PROBES`; a mismatch raises UnsupportedJointError.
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
    if np.abs(rel.rotation - np.eye(3)).max() <= _MIMIC_TOLERANCE:  # prismatic
        c, ax = PRISMATIC_UNALIGNED, rel.translation / t
    else:  # revolute: v = s u, so Rot(u, s q) = Rot(v / |v|, |v| q)
        v = pin.log3(rel.rotation) / t
        c = REVOLUTE_UNALIGNED if abs(scaling) == 1.0 else MIMIC_REVOLUTE
        size = 1.0 if c == REVOLUTE_UNALIGNED else abs(scaling)
        ax = _snap_axis(v / np.linalg.norm(v) * size, size)
    place = se3_to_flat(model.jointPlacements[j] * m0)
    axis = np.asarray(ax, dtype=np.float64).reshape(1, 3)
    for tp in _MIMIC_PROBES:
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
            code[i], idx_q[i], placement[i], axis[i] = _mimic_joint(model, j)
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


# -- compiled kernels ------------------------------------------------------------------------------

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
            ca = np.cos(q[k, i])
            sa = np.sin(q[k, i])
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
            r = _axis_rotation(ux / n, uy / n, uz / n, np.cos(n * q[k, i]), np.sin(n * q[k, i]))
    return r, t0, t1, t2


@nb.njit(cache=True)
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
        c = code[j]
        if c == RX or c == RY or c == RZ:
            # aligned revolute: the joint rotation mixes two columns of the placement rotation
            ca = np.cos(q[k, idx_q[j]])
            sa = np.sin(q[k, idx_q[j]])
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
            m0, m1, m2, m3, m4, m5 = out[p, 0], out[p, 1], out[p, 2], out[p, 3], out[p, 4], out[p, 5]
            m6, m7, m8, m9, m10, m11 = out[p, 6], out[p, 7], out[p, 8], out[p, 9], out[p, 10], out[p, 11]
            out[j, 0] = m0 * l0 + m1 * l3 + m2 * l6
            out[j, 1] = m0 * l1 + m1 * l4 + m2 * l7
            out[j, 2] = m0 * l2 + m1 * l5 + m2 * l8
            out[j, 3] = m3 * l0 + m4 * l3 + m5 * l6
            out[j, 4] = m3 * l1 + m4 * l4 + m5 * l7
            out[j, 5] = m3 * l2 + m4 * l5 + m5 * l8
            out[j, 6] = m6 * l0 + m7 * l3 + m8 * l6
            out[j, 7] = m6 * l1 + m7 * l4 + m8 * l7
            out[j, 8] = m6 * l2 + m7 * l5 + m8 * l8
            out[j, 9] = m9 + m0 * l9 + m1 * l10 + m2 * l11
            out[j, 10] = m10 + m3 * l9 + m4 * l10 + m5 * l11
            out[j, 11] = m11 + m6 * l9 + m7 * l10 + m8 * l11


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
