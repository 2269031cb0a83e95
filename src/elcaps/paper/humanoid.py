"""The paper's simulated humanoid (Section IV): dimensions, URDF, BodyModels and Table I.

Every dimension lives in ONE place, :data:`DIMENSIONS` (metres, with its source). The paper gives
five lengths (Table II) and the arm's joint ranges (Table III); everything else is chosen from
human anthropometry and says where it comes from. ``DIMENSIONS.md`` next to the URDF is rendered
from this dict by :func:`dimensions_markdown`.

Frames (all links): x forward, y to the robot's left, z up. The root link ``body`` has its
origin midway between the hip joints. Each limb link's origin is at its proximal joint and the
segment points along −z at the zero configuration (arms hanging, legs straight).

The shipped files under ``robots/paper_humanoid/`` are written by :func:`write_robot_files`
(``python benchmarks/paper_humanoid_files.py``): the URDF with one STL mesh per link (the exact shapes,
tessellated, so that a fitter can recover them), and the two BodyModels with the exact analytic
shapes (:func:`paper_humanoid_body`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from ..body import BodyModel, LinkShape
from ..errors import InvalidValueError
from ..geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Shape, Sphere
from ..robot.files import PAIRS_FILE

ROBOT_NAME = "paper-humanoid"
URDF_NAME = "paper_humanoid.urdf"
URDF_REF = "paper_humanoid/paper_humanoid.urdf"
TORSOS = ("elliptical", "circular")


@dataclass(frozen=True)
class Dimension:
    """One dimension of the humanoid: ``value`` in metres and where it comes from."""

    value: float
    source: str


# Drillis & Contini (1966) segment lengths as fractions of stature H, as tabulated in
# D. A. Winter, "Biomechanics and Motor Control of Human Movement", 4th ed. (2009), Fig. 4.1.
_DC = {
    "upper_arm": 0.186, "forearm": 0.146, "thigh": 0.245, "leg": 0.246,
    "shoulder_height": 0.818, "chest_height": 0.720, "hip_height": 0.530, "chin_height": 0.870,
    "hip_width": 0.191,
}
# Stature that makes the Drillis & Contini arm (upper arm + forearm) equal the paper's 365 + 270 mm.
_H = (0.365 + 0.270) / (_DC["upper_arm"] + _DC["forearm"])
_ANSUR = ("ANSUR II (Gordon et al. 2014, NATICK/TR-15/007) male mean, rounded to 10 mm; "
          "radius = circumference / 2π")


def _circ(mm: float) -> float:
    return mm / 1000.0 / (2 * math.pi)


DIMENSIONS: dict[str, Dimension] = {
    # -- from the paper, Table II ------------------------------------------------------------
    "upper_arm_length": Dimension(0.365, "paper, Table II"),
    "lower_arm_length": Dimension(0.270, "paper, Table II"),
    "shoulder_girdle_length": Dimension(0.465, "paper, Table II (glenohumeral joints at ±L_SG/2)"),
    "body_depth": Dimension(0.190, "paper, Table II (torso b = depth/2 = 95 mm)"),
    "body_width": Dimension(0.445, "paper, Table II (torso a = width/2 = 222.5 mm = L_SG/2 − 10, eq. 1)"),
    # -- chosen: stature and lengths (Drillis & Contini proportions) -------------------------
    "stature": Dimension(
        _H, "derived: H = (365 + 270 mm) / (0.186 + 0.146), the stature whose Drillis & Contini "
            "upper arm + forearm equals the paper's arm (Winter 2009, Fig. 4.1)"),
    "torso_length": Dimension(
        (_DC["shoulder_height"] - _DC["hip_height"]) * _H,
        "L_T = (0.818 − 0.530)·H, shoulder height − hip height (Drillis & Contini); eq. 2 gives l = L_T − 2c"),
    "torso_cap_height": Dimension(
        (_DC["shoulder_height"] - _DC["chest_height"]) * _H,
        "c = (0.818 − 0.720)·H, shoulder height − chest height (Drillis & Contini): the torso is full "
        "width from the chest down and rounds off towards the shoulders"),
    "thigh_length": Dimension(_DC["thigh"] * _H, "0.245·H, hip to knee (Drillis & Contini)"),
    "lower_leg_length": Dimension(_DC["leg"] * _H, "0.246·H, knee to ankle (Drillis & Contini)"),
    "neck_top_height": Dimension(
        (_DC["chin_height"] - _DC["hip_height"]) * _H,
        "chin height above the hip joints, (0.870 − 0.530)·H (Drillis & Contini); informational"),
    # -- chosen: radii (ANSUR II circumferences) ---------------------------------------------
    "upper_arm_radius": Dimension(_circ(360.0), f"biceps circumference flexed ≈ 360 mm, {_ANSUR}"),
    "lower_arm_radius": Dimension(_circ(300.0), f"forearm circumference flexed ≈ 300 mm, {_ANSUR}"),
    "thigh_radius": Dimension(_circ(620.0), f"thigh circumference ≈ 620 mm, {_ANSUR}"),
    "lower_leg_radius": Dimension(_circ(390.0), f"calf circumference ≈ 390 mm, {_ANSUR}"),
    "neck_radius": Dimension(_circ(400.0), f"neck circumference ≈ 400 mm, {_ANSUR}"),
    "head_radius": Dimension(_circ(570.0), f"head circumference ≈ 570 mm, {_ANSUR} (the paper's head is a sphere)"),
    # -- chosen: placements ----------------------------------------------------------------------
    "shoulder_height_offset": Dimension(
        0.0, "glenohumeral joints at the top of the torso (z = L_T): Drillis & Contini put the "
             "shoulder joint at shoulder height 0.818·H, the torso's upper end"),
    "shoulder_forward_offset": Dimension(
        0.0, "glenohumeral joints in the torso's frontal plane (choice; the paper gives none)"),
    "shoulder_girdle_depth": Dimension(
        0.095, "semi-axis along x = torso b (choice: the girdle is flush with the chest)"),
    "shoulder_girdle_height": Dimension(
        _circ(360.0), "semi-axis along z = upper-arm radius (choice: the girdle's tips are as thick "
                      "as the arm that hangs from them)"),
    "head_center_height": Dimension(
        (1.0 - _DC["hip_height"]) * _H - _circ(570.0),
        "top of the head at stature H: (1 − 0.530)·H − head radius above the hip joints"),
    "hip_half_spacing": Dimension(
        _circ(620.0) + 0.010,
        "thigh radius + 10 mm, so the thighs are 20 mm apart at rest (the 10 mm rule of eq. 1 applied to "
        "the legs; the Drillis & Contini hip width 0.191·H = 365 mm would put the thighs into each other)"),
}

# Joint ranges in degrees: the arm from Table III, the legs typical human ranges of motion
# (American Academy of Orthopaedic Surgeons, "Joint Motion: Method of Measuring and Recording", 1965).
JOINT_LIMITS_DEG: dict[str, tuple[float, float, str]] = {
    "gh_adduction": (-40.0, 180.0, "paper, Table III"),
    "gh_flexion": (-60.0, 180.0, "paper, Table III"),
    "gh_rotation": (-90.0, 90.0, "paper, Table III"),
    "elbow_flexion": (0.0, 150.0, "paper, Table III"),
    "hip_flexion": (-30.0, 120.0, "AAOS typical range of motion"),
    "hip_adduction": (-45.0, 30.0, "AAOS typical range of motion"),
    "hip_rotation": (-45.0, 45.0, "AAOS typical range of motion"),
    "knee_flexion": (0.0, 135.0, "AAOS typical range of motion"),
}
ARM_JOINTS = ("gh_adduction", "gh_flexion", "gh_rotation", "elbow_flexion")
LEG_JOINTS = ("hip_flexion", "hip_adduction", "hip_rotation", "knee_flexion")

# Segments of Table I and the URDF links they are made of.
SEGMENTS: dict[str, tuple[str, ...]] = {
    "UA_r": ("right_upper_arm",), "LA_r": ("right_lower_arm",),
    "UA_l": ("left_upper_arm",), "LA_l": ("left_lower_arm",),
    "B": ("body", "shoulder_girdle"), "H,N": ("head", "neck"),
    "T_r": ("right_thigh",), "L_r": ("right_lower_leg",),
    "T_l": ("left_thigh",), "L_l": ("left_lower_leg",),
}
# Table I, read row by row (lower triangle; "•" likely, "○" unlikely, blank: not possible).
_TABLE_ONE_ROWS: dict[str, str] = {
    "UA_r": "",
    "LA_r": " ",
    "UA_l": "••",
    "LA_l": "•• ",
    "B": "••••",
    "H,N": "•••• ",
    "T_r": "••••○○",
    "L_r": "•○•○○○ ",
    "T_l": "••••○○••",
    "L_l": "•○•○○○•• ",
}
_ORDER = tuple(SEGMENTS)


def table_one_segments(likely_only: bool = True) -> list[tuple[str, str, str]]:
    """Table I as segment pairs ``(row, column, mark)`` with mark ``"likely"`` or ``"unlikely"``."""
    out = []
    for row, marks in _TABLE_ONE_ROWS.items():
        for col, mark in zip(_ORDER, marks, strict=False):
            if mark == "•" or (mark == "○" and not likely_only):
                out.append((row, col, "likely" if mark == "•" else "unlikely"))
    return out


# Each upper arm is jointed to the shoulder girdle (the glenohumeral joint sits on its tip), so
# they touch at every configuration: the paper's rule for connected segments leaves them out.
_CONNECTED = {frozenset(p) for p in (("right_upper_arm", "shoulder_girdle"), ("left_upper_arm", "shoulder_girdle"))}


def table_one_pairs(likely_only: bool = True) -> list[tuple[str, str]]:
    """Table I of the paper as URDF link pairs of the paper humanoid.

    Parameters
    ----------
    likely_only : only the "•" (likely) entries; False adds the "○" (unlikely) ones.

    Returns
    -------
    list of (link_a, link_b), in the table's order. Segment B is ``body`` and ``shoulder_girdle``,
    segment H, N is ``head`` and ``neck``; the upper arm–shoulder girdle pairs are left out
    (connected segments).
    """
    pairs: list[tuple[str, str]] = []
    for row, col, _ in table_one_segments(likely_only):
        for a in SEGMENTS[col]:
            for b in SEGMENTS[row]:
                if frozenset((a, b)) not in _CONNECTED:
                    pairs.append((a, b))
    return pairs


def arm_pairs(side: str = "right", likely_only: bool = True) -> list[tuple[str, str]]:
    """The Table I pairs that involve the ``side`` arm's upper or lower arm (the workspace's pairs)."""
    if side not in ("right", "left"):
        raise InvalidValueError("side", side, "'right' or 'left'")
    arm = {f"{side}_upper_arm", f"{side}_lower_arm"}
    return [p for p in table_one_pairs(likely_only) if arm & set(p)]


# -- geometry ------------------------------------------------------------------------------
_Z = np.array([0.0, 0.0, 1.0])
# Torso / girdle axes: a (width) along y, b (depth) along −x, length along z: a proper rotation.
_WIDTH_Y = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def _dims(overrides: Mapping[str, float] | None) -> dict[str, float]:
    d = {k: v.value for k, v in DIMENSIONS.items()}
    for k, v in (overrides or {}).items():
        if k not in d:
            raise InvalidValueError("dimension", k, "one of " + ", ".join(DIMENSIONS))
        d[k] = float(v)
    return d


def _check_eq1(d: Mapping[str, float]) -> None:
    a, lsg = d["body_width"] / 2, d["shoulder_girdle_length"]
    if a > lsg / 2 - 0.010 + 1e-12:
        raise InvalidValueError("body_width", d["body_width"],
                                f"a = width/2 ≤ L_SG/2 − 10 mm = {lsg / 2 - 0.010} (eq. 1)")
    if 2 * d["torso_cap_height"] > d["torso_length"]:
        raise InvalidValueError("torso_cap_height", d["torso_cap_height"], "≤ torso_length / 2 (eq. 2, l ≥ 0)")


def link_shapes(torso: str = "elliptical", overrides: Mapping[str, float] | None = None) -> list[LinkShape]:
    """The exact shapes of every link, in each link's frame.

    Parameters
    ----------
    torso : ``"elliptical"`` (the paper's elliptical capsule a, b, c, l) or ``"circular"`` (a
        circular capsule of radius a with the same centre, axis and total height L_T).
    overrides : dimension name -> value (metres), replacing entries of :data:`DIMENSIONS`.
    """
    if torso not in TORSOS:
        raise InvalidValueError("torso", torso, "'elliptical' or 'circular'")
    d = _dims(overrides)
    _check_eq1(d)
    a, b = d["body_width"] / 2, d["body_depth"] / 2
    lt, c = d["torso_length"], d["torso_cap_height"]
    center = np.array([0.0, 0.0, lt / 2])
    if torso == "elliptical":
        body: Shape = EllipticalCapsule(center, _WIDTH_Y, a, b, c, lt - 2 * c)
    else:
        half = max(lt / 2 - a, 0.0)
        body = Capsule(center - half * _Z, center + half * _Z, a)
    ua, la = d["upper_arm_length"], d["lower_arm_length"]
    th, ll = d["thigh_length"], d["lower_leg_length"]
    neck_len = d["head_center_height"] - (lt + d["shoulder_height_offset"])
    o = np.zeros(3)
    shapes = [
        LinkShape("body", body),
        LinkShape("shoulder_girdle", Ellipsoid(o, _WIDTH_Y, np.array(_girdle_radii(d)))),
        LinkShape("neck", Capsule(o, neck_len * _Z, d["neck_radius"])),
        LinkShape("head", Sphere(o, d["head_radius"])),
    ]
    for side in ("right", "left"):
        shapes += [
            LinkShape(f"{side}_upper_arm", Capsule(o, -ua * _Z, d["upper_arm_radius"])),
            LinkShape(f"{side}_lower_arm", Capsule(o, -la * _Z, d["lower_arm_radius"])),
            LinkShape(f"{side}_thigh", Capsule(o, -th * _Z, d["thigh_radius"])),
            LinkShape(f"{side}_lower_leg", Capsule(o, -ll * _Z, d["lower_leg_radius"])),
        ]
    return shapes


def _girdle_radii(d: Mapping[str, float]) -> tuple[float, float, float]:
    # (a along the girdle's first axis = y, b along −x, c along z), matching _WIDTH_Y's columns.
    return (d["shoulder_girdle_length"] / 2, d["shoulder_girdle_depth"], d["shoulder_girdle_height"])


def paper_humanoid_body(torso: str = "elliptical", overrides: Mapping[str, float] | None = None,
                        likely_only: bool = True) -> BodyModel:
    """The paper humanoid's BodyModel with the exact analytic shapes and the Table I pairs.

    Parameters
    ----------
    torso : ``"elliptical"`` or ``"circular"`` (see :func:`link_shapes`).
    overrides : dimension name -> metres, replacing :data:`DIMENSIONS` entries.
    likely_only : pairs of Table I: only the likely ones (default), or also the unlikely ones.
    """
    shapes = link_shapes(torso, overrides)
    return BodyModel(
        robot=ROBOT_NAME, urdf=URDF_REF, shapes=shapes, pairs=table_one_pairs(likely_only),
        fit={"method": "analytic: elcaps.paper.humanoid dimensions (not fitted)", "margin": 0.0},
        extra={"paper_humanoid": {"torso": torso, "pairs": "Table I, " + ("likely" if likely_only else "all"),
                                  "overrides": dict(overrides or {})}},
    )


def elliptical_body(overrides: Mapping[str, float] | None = None) -> BodyModel:
    """The paper humanoid with the elliptical-capsule torso (the paper's model)."""
    return paper_humanoid_body("elliptical", overrides)


def circular_body(overrides: Mapping[str, float] | None = None) -> BodyModel:
    """The paper humanoid with a circular-capsule torso of radius a (the paper's comparison case)."""
    return paper_humanoid_body("circular", overrides)


# -- URDF ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Joint:
    name: str
    kind: str  # "revolute" or "fixed"
    parent: str
    child: str
    xyz: tuple[float, float, float]
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    limits_deg: tuple[float, float] | None = None


def _joints(d: Mapping[str, float]) -> list[_Joint]:
    lt = d["torso_length"]
    sh_z = lt + d["shoulder_height_offset"]
    sh_x = d["shoulder_forward_offset"]
    sh_y = d["shoulder_girdle_length"] / 2
    joints = [
        _Joint("shoulder_girdle_joint", "fixed", "body", "shoulder_girdle", (sh_x, 0.0, sh_z)),
        _Joint("neck_joint", "fixed", "shoulder_girdle", "neck", (-sh_x, 0.0, 0.0)),
        _Joint("head_joint", "fixed", "neck", "head", (0.0, 0.0, d["head_center_height"] - sh_z)),
    ]
    lim = {k: (lo, hi) for k, (lo, hi, _) in JOINT_LIMITS_DEG.items()}
    for side, s in (("right", -1.0), ("left", 1.0)):
        # arm: abduction (positive raises the arm sideways), flexion (positive raises it forward),
        # rotation about the upper arm (positive: internal), elbow flexion (positive: forearm forward)
        arm = [
            ("gh_adduction", "shoulder_girdle", f"{side}_shoulder_1", (0.0, s * sh_y, 0.0), (s, 0.0, 0.0)),
            ("gh_flexion", f"{side}_shoulder_1", f"{side}_shoulder_2", (0.0, 0.0, 0.0), (0.0, -1.0, 0.0)),
            ("gh_rotation", f"{side}_shoulder_2", f"{side}_upper_arm", (0.0, 0.0, 0.0), (0.0, 0.0, -s)),
            ("elbow_flexion", f"{side}_upper_arm", f"{side}_lower_arm", (0.0, 0.0, -d["upper_arm_length"]),
             (0.0, -1.0, 0.0)),
        ]
        leg = [
            ("hip_flexion", "body", f"{side}_hip_1", (0.0, s * d["hip_half_spacing"], 0.0), (0.0, -1.0, 0.0)),
            ("hip_adduction", f"{side}_hip_1", f"{side}_hip_2", (0.0, 0.0, 0.0), (-s, 0.0, 0.0)),
            ("hip_rotation", f"{side}_hip_2", f"{side}_thigh", (0.0, 0.0, 0.0), (0.0, 0.0, -s)),
            ("knee_flexion", f"{side}_thigh", f"{side}_lower_leg", (0.0, 0.0, -d["thigh_length"]), (0.0, 1.0, 0.0)),
        ]
        for key, parent, child, xyz, axis in arm + leg:
            joints.append(_Joint(f"{side}_{key}", "revolute", parent, child, xyz, axis, lim[key]))
        joints.append(_Joint(f"{side}_wrist_joint", "fixed", f"{side}_lower_arm", f"{side}_wrist",
                             (0.0, 0.0, -d["lower_arm_length"])))
        joints.append(_Joint(f"{side}_ankle_joint", "fixed", f"{side}_lower_leg", f"{side}_ankle",
                             (0.0, 0.0, -d["lower_leg_length"])))
    return joints


def arm_joint_names(side: str = "right") -> list[str]:
    """The four arm joints of Table III, in the chain's order."""
    return [f"{side}_{k}" for k in ARM_JOINTS]


def shape_mesh(shape: Shape, subdivisions: int = 3):
    """A trimesh of ``shape`` (vertices on its surface), in the frame the shape is given in."""
    import trimesh

    center, rot, radii, half = shape._frame()
    a, b, c = radii
    if half > 0:
        mesh = trimesh.creation.capsule(height=2 * half / c, radius=1.0, count=[32, 32])
    else:
        mesh = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    verts = np.asarray(mesh.vertices) * np.array([a, b, c])
    verts = verts @ np.asarray(rot).T + center
    return trimesh.Trimesh(verts, mesh.faces, process=False)


def _fmt(v: float) -> str:
    return f"{v:.9g}"


def urdf_text(overrides: Mapping[str, float] | None = None, torso: str = "elliptical",
              mesh_dir: str = "meshes") -> str:
    """The URDF of the humanoid: revolute arm and leg joints, one collision mesh per link."""
    d = _dims(overrides)
    _check_eq1(d)
    shapes = {s.link: s.shape for s in link_shapes(torso, overrides)}
    lines = ['<?xml version="1.0"?>',
             '<!-- Generated by elcaps.paper.humanoid (python benchmarks/paper_humanoid_files.py); '
             'see DIMENSIONS.md -->',
             f'<robot name={quoteattr(ROBOT_NAME)}>']
    links = ["body", "shoulder_girdle", "neck", "head"]
    for side in ("right", "left"):
        links += [f"{side}_shoulder_1", f"{side}_shoulder_2", f"{side}_upper_arm", f"{side}_lower_arm",
                  f"{side}_wrist", f"{side}_hip_1", f"{side}_hip_2", f"{side}_thigh", f"{side}_lower_leg",
                  f"{side}_ankle"]
    for link in links:
        if link in shapes:
            mesh = shape_mesh(shapes[link])
            mass = float(mesh.volume) * 1000.0  # density of water, about the human body's
            com = np.asarray(mesh.center_mass)
            inertia = np.asarray(mesh.moment_inertia) * 1000.0
            uri = f"{mesh_dir}/{link}.stl"
            geom = f'<geometry><mesh filename="{uri}"/></geometry>'
            lines += [
                f'  <link name="{link}">',
                f'    <inertial><origin xyz="{" ".join(_fmt(v) for v in com)}" rpy="0 0 0"/>'
                f'<mass value="{_fmt(mass)}"/><inertia ixx="{_fmt(inertia[0, 0])}" ixy="{_fmt(inertia[0, 1])}" '
                f'ixz="{_fmt(inertia[0, 2])}" iyy="{_fmt(inertia[1, 1])}" iyz="{_fmt(inertia[1, 2])}" '
                f'izz="{_fmt(inertia[2, 2])}"/></inertial>',
                f'    <visual><origin xyz="0 0 0" rpy="0 0 0"/>{geom}</visual>',
                f'    <collision><origin xyz="0 0 0" rpy="0 0 0"/>{geom}</collision>',
                '  </link>',
            ]
        else:
            lines += [f'  <link name="{link}">',
                      '    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.01"/>'
                      '<inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>',
                      '  </link>']
    for j in _joints(d):
        lines += [f'  <joint name="{j.name}" type="{j.kind}">',
                  f'    <parent link="{j.parent}"/><child link="{j.child}"/>',
                  f'    <origin xyz="{" ".join(_fmt(v) for v in j.xyz)}" rpy="0 0 0"/>']
        if j.kind == "revolute" and j.limits_deg is not None:
            lo, hi = j.limits_deg
            lines += [f'    <axis xyz="{" ".join(_fmt(v) for v in j.axis)}"/>',
                      f'    <limit lower="{math.radians(lo)!r}" upper="{math.radians(hi)!r}" '
                      'effort="100" velocity="3"/>']
        lines.append('  </joint>')
    lines.append('</robot>')
    return "\n".join(lines) + "\n"


def write_robot_files(directory: str | os.PathLike, overrides: Mapping[str, float] | None = None,
                      torso: str = "elliptical") -> Path:
    """Write the URDF, its STL meshes, both BodyModels, DIMENSIONS.md and pairs.json into ``directory``.

    The meshes are the ``torso`` variant's shapes (the elliptical torso by default). Returns the
    URDF path.
    """
    out = Path(directory)
    (out / "meshes").mkdir(parents=True, exist_ok=True)
    for ls in link_shapes(torso, overrides):
        shape_mesh(ls.shape).export(out / "meshes" / f"{ls.link}.stl")
    urdf = out / URDF_NAME
    urdf.write_text(urdf_text(overrides, torso))
    for variant in TORSOS:
        paper_humanoid_body(variant, overrides).save(out / f"paper_humanoid_{variant}.json")
    (out / "DIMENSIONS.md").write_text(dimensions_markdown(overrides))
    pairs = {"comment": "the paper's Table I likely pairs (elcaps.paper.humanoid.table_one_pairs)",
             "pairs": [list(p) for p in table_one_pairs(likely_only=True)]}
    (out / PAIRS_FILE).write_text(json.dumps(pairs, indent=1) + "\n")
    return urdf


def model_path(torso: str = "elliptical") -> Path:
    """The shipped BodyModel file of the ``torso`` variant."""
    if torso not in TORSOS:
        raise InvalidValueError("torso", torso, "'elliptical' or 'circular'")
    from ..robot.files import shipped_robots_dir

    return shipped_robots_dir() / "paper_humanoid" / f"paper_humanoid_{torso}.json"


def dimensions_markdown(overrides: Mapping[str, float] | None = None) -> str:
    """DIMENSIONS.md: every dimension with its value and source, the joint ranges and Table I."""
    d = _dims(overrides)
    lines = ["# Paper humanoid: dimensions and their sources", "",
             "Generated from `DIMENSIONS` in `src/elcaps/paper/humanoid.py` "
             "(`python benchmarks/paper_humanoid_files.py`); "
             "edit the dict, not this file.", "",
             "Frames: x forward, y to the robot's left, z up; the root link `body` has its origin midway "
             "between the hip joints. Limb links start at their proximal joint and point along −z at q = 0.", "",
             "| dimension | value (mm) | source |", "|---|---:|---|"]
    for k, v in DIMENSIONS.items():
        val = d[k] * 1000
        lines.append(f"| `{k}` | {val:.1f} | {v.source} |")
    a, b = d["body_width"] / 2, d["body_depth"] / 2
    lt, c = d["torso_length"], d["torso_cap_height"]
    lines += ["", "Derived torso (elliptical capsule): "
              f"a = {a * 1000:.1f} mm, b = {b * 1000:.1f} mm, c = {c * 1000:.1f} mm, "
              f"l = L_T − 2c = {(lt - 2 * c) * 1000:.1f} mm (eq. 2). Eq. 1: a = {a * 1000:.1f} ≤ "
              f"L_SG/2 − 10 = {d['shoulder_girdle_length'] / 2 * 1000 - 10:.1f} mm.",
              f"Circular variant: radius a = {a * 1000:.1f} mm, same centre and axis, same total height "
              f"L_T = {lt * 1000:.1f} mm (cylinder {max(lt - 2 * a, 0) * 1000:.1f} mm).",
              "", "Joint spheres: the paper puts spheres at the joints; here each one is the end cap of the "
              "capsule next to it (same centre, the capsule's radius), so it is part of that capsule and not "
              "a separate shape.", "",
              "## Joint ranges (degrees)", "", "| joint (both sides) | min | max | source |", "|---|---:|---:|---|"]
    for k, (lo, hi, src) in JOINT_LIMITS_DEG.items():
        lines.append(f"| `{k}` | {lo:g} | {hi:g} | {src} |")
    lines += ["", "Sign conventions: `gh_adduction` > 0 raises the arm sideways (abduction, the paper's range "
              "−40…180°), `gh_flexion` > 0 raises it forward, `gh_rotation` > 0 is internal rotation, "
              "`elbow_flexion` > 0 brings the forearm forward. The chain is adduction → flexion → rotation → "
              "elbow, in Table III's order.", "",
              "## Table I as link pairs", "",
              "Segments: " + "; ".join(f"{k} = {', '.join(v)}" for k, v in SEGMENTS.items())
              + ". The upper arm–shoulder girdle pairs are left out (connected at the glenohumeral joint).", "",
              "| row | column | mark |", "|---|---|---|"]
    for row, col, mark in table_one_segments(likely_only=False):
        lines.append(f"| {row} | {col} | {mark} |")
    lines += ["", f"Likely pairs: {len(table_one_pairs(True))} link pairs; with the unlikely ones: "
              f"{len(table_one_pairs(False))}.", ""]
    return "\n".join(lines)


__all__ = [
    "DIMENSIONS", "JOINT_LIMITS_DEG", "SEGMENTS", "Dimension", "arm_joint_names", "arm_pairs", "circular_body",
    "dimensions_markdown", "elliptical_body", "link_shapes", "model_path", "paper_humanoid_body", "shape_mesh",
    "table_one_pairs", "table_one_segments", "urdf_text", "write_robot_files",
]
