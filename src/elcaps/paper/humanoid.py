"""The paper's simulated humanoid (Section IV): dimensions, URDF, BodyModels and Table I.

Every dimension lives in ONE place, :data:`DIMENSIONS` (metres, with its source). The paper gives
five lengths (Table II) and the arm's joint ranges (Table III); everything else is chosen from
human anthropometry and says where it comes from. ``DIMENSIONS.md`` next to the URDF is rendered
from this dict by :func:`elcaps.paper.humanoid_files.dimensions_markdown`.

Frames (all links): x forward, y to the robot's left, z up. The root link ``body`` has its
origin midway between the hip joints. Each limb link's origin is at its proximal joint and the
segment points along −z at the zero configuration (arms hanging, legs straight).

The shipped files under ``robots/paper_humanoid/`` are written by
:func:`elcaps.paper.humanoid_files.write_robot_files` (``python benchmarks/paper_humanoid_files.py``):
the URDF with one STL mesh per link (the exact shapes, tessellated, so that a fitter can recover
them), and the two BodyModels with the exact analytic shapes (:func:`paper_humanoid_body`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..body import BodyModel, LinkShape
from ..errors import InvalidValueError
from ..geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Shape, Sphere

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


def resolved_dimensions(overrides: Mapping[str, float] | None) -> dict[str, float]:
    """Name -> metres: :data:`DIMENSIONS` with ``overrides`` replacing some (an unknown name raises)."""
    d = {k: v.value for k, v in DIMENSIONS.items()}
    for k, v in (overrides or {}).items():
        if k not in d:
            raise InvalidValueError("dimension", k, "one of " + ", ".join(DIMENSIONS))
        d[k] = float(v)
    return d


def check_torso_equations(d: Mapping[str, float]) -> None:
    """Raise :class:`InvalidValueError` unless the torso fits the girdle (eq. 1) and l ≥ 0 (eq. 2)."""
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
    d = resolved_dimensions(overrides)
    check_torso_equations(d)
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


def arm_joint_names(side: str = "right") -> list[str]:
    """The four arm joints of Table III, in the chain's order."""
    return [f"{side}_{k}" for k in ARM_JOINTS]


def model_path(torso: str = "elliptical") -> Path:
    """The shipped BodyModel file of the ``torso`` variant."""
    if torso not in TORSOS:
        raise InvalidValueError("torso", torso, "'elliptical' or 'circular'")
    from ..robot.files import shipped_robots_dir

    return shipped_robots_dir() / "paper_humanoid" / f"paper_humanoid_{torso}.json"


__all__ = [
    "DIMENSIONS", "JOINT_LIMITS_DEG", "SEGMENTS", "TORSOS", "Dimension", "arm_joint_names", "arm_pairs",
    "circular_body", "elliptical_body", "link_shapes", "model_path", "paper_humanoid_body", "table_one_pairs",
    "table_one_segments",
]
