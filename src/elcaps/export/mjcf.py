"""An MJCF (MuJoCo) model of the robot's kinematic tree carrying the fitted shapes.

One ``<body>`` per Pinocchio joint (named after the link it moves), with ``hinge``, ``slide`` or
``freejoint`` joints named as in the URDF, the link inertias, and per shape a native geom: a
``sphere``, a ``capsule`` (``fromto``), an ``ellipsoid``; an elliptical capsule becomes a ``mesh``
geom of its enclosing convex mesh (:mod:`elcaps.export.tessellation`; MuJoCo collides the convex
hull of a mesh). ``filterparent`` is disabled so that parent–child pairs are tested like any other,
and every body pair that holds a pair the model does not check gets a ``<contact><exclude>``; the
active link pairs of such a body pair (and of links sharing a body) are listed as explicit
``<contact><pair>``. MuJoCo then tests exactly the model's active pairs.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .._io import atomic_write_text
from ..body import BodyModel
from ..errors import InvalidValueError
from ..geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Sphere
from ..robot.fk_kernels import FREE_FLYER, PRISMATIC_UNALIGNED, REVOLUTE_UNBOUNDED_UNALIGNED, RUBX
from ..robot.kinematics import compile_kinematics
from .tessellation import DEFAULT_SUBDIVISIONS, enclosing_mesh

MIN_FROMTO = 1e-9  # metres: a shorter capsule is written as the sphere that encloses it

if TYPE_CHECKING:
    from ..robot.model import Robot

WORLD = "world"


def _fmt(v) -> str:
    return " ".join(f"{float(x):.17g}" for x in np.ravel(v))


def _quat_wxyz(rot: np.ndarray) -> np.ndarray:
    x, y, z, w = pin.Quaternion(np.asarray(rot)).coeffs()
    return np.array([w, x, y, z])


def _body_names(model: pin.Model) -> dict[int, str]:
    """Pinocchio joint id -> the name of the link it moves (the joint's name if none)."""
    names: dict[int, str] = {}
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint not in names and f.parentJoint > 0:
            names[int(f.parentJoint)] = f.name
    return {j: names.get(j, model.names[j]) for j in range(1, model.njoints)}


def mjcf_text(robot: Robot, body: BodyModel, subdivisions: int = DEFAULT_SUBDIVISIONS) -> str:
    """The MJCF document (a string) of ``robot`` with ``body``'s shapes and active pairs."""
    body.check_links(robot.links)
    model = robot.model
    kin = compile_kinematics(model)
    kin_of = {int(j): i for i, j in enumerate(kin.joint_ids)}
    names = _body_names(model)
    children: dict[int, list[int]] = {}
    for i, p in enumerate(kin.parent):
        children.setdefault(int(p), []).append(i)

    geoms: dict[int, list[str]] = {}   # kin index (-1 world) -> geom xml
    assets: list[str] = []
    link_body: dict[str, int] = {}
    link_geoms: dict[str, list[str]] = {}
    for ls in body.shapes:
        frame = model.frames[robot.frame_ids[ls.link]]
        jid = int(frame.parentJoint)
        b = kin_of[jid] if jid > 0 else -1
        link_body[ls.link] = b
        k = len(link_geoms.get(ls.link, []))
        gname = f"{ls.link}_{k}"
        link_geoms.setdefault(ls.link, []).append(gname)
        s = ls.shape.transformed(frame.placement.rotation, frame.placement.translation)
        head = f'name="{gname}" group="{ls.shape.code}"'
        if isinstance(s, Sphere):
            xml = f'<geom {head} type="sphere" size="{s.radius:.17g}" pos="{_fmt(s.center)}"/>'
        elif isinstance(s, Capsule):
            if s.length < MIN_FROMTO:  # MuJoCo refuses nearly coincident fromto points: the enclosing sphere
                mid = 0.5 * (np.asarray(s.p0) + np.asarray(s.p1))
                xml = f'<geom {head} type="sphere" size="{s.radius + 0.5 * s.length:.17g}" pos="{_fmt(mid)}"/>'
            else:
                xml = f'<geom {head} type="capsule" size="{s.radius:.17g}" fromto="{_fmt(s.p0)} {_fmt(s.p1)}"/>'
        elif isinstance(s, Ellipsoid):
            xml = (f'<geom {head} type="ellipsoid" size="{_fmt(s.radii)}" pos="{_fmt(s.center)}" '
                   f'quat="{_fmt(_quat_wxyz(s.rotation))}"/>')
        elif isinstance(s, EllipticalCapsule):
            verts, _, _ = enclosing_mesh(s, subdivisions)
            assets.append(f'<mesh name="{gname}" vertex="{_fmt(verts)}"/>')
            xml = (f'<geom {head} type="mesh" mesh="{gname}" pos="{_fmt(s.center)}" '
                   f'quat="{_fmt(_quat_wxyz(s.rotation))}"/>')
        else:  # pragma: no cover - the four kinds are handled above
            raise InvalidValueError("shape", type(s).__name__, "one of the four kinds")
        geoms.setdefault(b, []).append(xml)

    def bname(b: int) -> str:
        return WORLD if b < 0 else names[int(kin.joint_ids[b])]

    # which body pairs hold an unchecked link pair; the active pairs that then need <pair>
    active = {frozenset(p) for p in body.pairs}
    links = body.links
    mixed: set[frozenset[int]] = set()
    for i, a in enumerate(links):
        for c in links[i + 1:]:
            ba, bc = link_body[a], link_body[c]
            if ba != bc and frozenset((a, c)) not in active:
                mixed.add(frozenset((ba, bc)))
    excludes = [f'<exclude body1="{bname(min(p))}" body2="{bname(max(p))}"/>' for p in sorted(mixed, key=sorted)]
    explicit = []
    for a, c in body.pairs:
        ba, bc = link_body[a], link_body[c]
        if ba == bc or frozenset((ba, bc)) in mixed:
            explicit += [f'<pair geom1="{g}" geom2="{h}"/>' for g in link_geoms[a] for h in link_geoms[c]]

    def joint_xml(i: int) -> str:
        jid = int(kin.joint_ids[i])
        code, name = int(kin.code[i]), model.names[jid]
        if code == FREE_FLYER:
            return f'<freejoint name="{name}"/>'
        iq = int(kin.idx_q[i])
        lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
        bounded = not RUBX <= code <= REVOLUTE_UNBOUNDED_UNALIGNED and max(abs(lo), abs(hi)) < 1e300 and hi > lo
        limits = f'limited="true" range="{lo:.17g} {hi:.17g}"' if bounded else 'limited="false"'
        if code <= REVOLUTE_UNBOUNDED_UNALIGNED:
            return f'<joint name="{name}" type="hinge" axis="{_fmt(kin.axis[i])}" {limits}/>'
        if code <= PRISMATIC_UNALIGNED:
            return f'<joint name="{name}" type="slide" axis="{_fmt(kin.axis[i])}" {limits}/>'
        raise InvalidValueError(f"joint {name!r} type", model.joints[jid].shortname(),
                                "revolute, continuous, prismatic or free-flyer for MJCF")

    def inertial_xml(i: int) -> str:
        inertia = model.inertias[int(kin.joint_ids[i])]
        mass = max(float(inertia.mass), 1e-6)
        I = np.asarray(inertia.inertia)
        if mass == 1e-6 or np.linalg.eigvalsh(I).min() <= 1e-12:
            I = np.eye(3) * 1e-9
        full = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
        return f'<inertial pos="{_fmt(inertia.lever)}" mass="{mass:.17g}" fullinertia="{_fmt(full)}"/>'

    def body_xml(i: int) -> str:
        pl = kin.placement[i]
        inner = "".join([inertial_xml(i), joint_xml(i), *geoms.get(i, []), *(body_xml(c) for c in children.get(i, []))])
        return (f'<body name="{bname(i)}" pos="{_fmt(pl[9:])}" quat="{_fmt(_quat_wxyz(pl[:9].reshape(3, 3)))}">'
                f"{inner}</body>\n")

    world = "".join([*(g + "\n" for g in geoms.get(-1, [])), *(body_xml(c) for c in children.get(-1, []))])
    asset = f"<asset>{''.join(assets)}</asset>\n" if assets else ""
    contact = "".join(excludes + explicit)
    return (f'<mujoco model="{robot.name}">\n<compiler angle="radian" autolimits="false"/>\n'
            '<option gravity="0 0 0"><flag filterparent="disable"/></option>\n'
            f"{asset}<worldbody>\n{world}</worldbody>\n<contact>{contact}</contact>\n</mujoco>\n")


def export_mjcf(robot: Robot, body: BodyModel, path: str | os.PathLike,
                subdivisions: int = DEFAULT_SUBDIVISIONS) -> Path:
    """Write :func:`mjcf_text` to ``path`` atomically (meshes are inline: one self-contained file)."""
    return atomic_write_text(path, mjcf_text(robot, body, subdivisions))


def qpos_converter(robot: Robot, mj_model) -> Callable[[np.ndarray], np.ndarray]:
    """``qpos_of(q (N, nq)) -> (N, mj_model.nq)``: Pinocchio configurations as MuJoCo's qpos.

    Free-flyer quaternions go from (x, y, z, w) to (w, x, y, z); continuous joints' (cos, sin)
    become the angle.
    """
    model = robot.model
    kin = compile_kinematics(model)
    columns = []
    for i, jid in enumerate(kin.joint_ids):
        adr = int(mj_model.joint(model.names[int(jid)]).qposadr[0])
        columns.append((adr, int(kin.code[i]), int(kin.idx_q[i])))

    def qpos_of(q: np.ndarray) -> np.ndarray:
        q = np.atleast_2d(q)
        out = np.zeros((len(q), mj_model.nq))
        for adr, code, i in columns:
            if code == FREE_FLYER:
                out[:, adr:adr + 3] = q[:, i:i + 3]
                out[:, adr + 3] = q[:, i + 6]
                out[:, adr + 4:adr + 7] = q[:, i + 3:i + 6]
            elif RUBX <= code <= REVOLUTE_UNBOUNDED_UNALIGNED:
                out[:, adr] = np.arctan2(q[:, i + 1], q[:, i])
            else:
                out[:, adr] = q[:, i]
        return out

    return qpos_of

