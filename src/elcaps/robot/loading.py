"""What :func:`elcaps.robot.model.load_robot` reads from the files: the URDF's models and vertices, the SRDF.

:func:`read_urdf` builds Pinocchio's model and collision model (mimic joints as ``load_robot``
documents) and each link's collision vertices in the link frame; :func:`load_srdf` checks an SRDF
against a built robot and loads its reference configurations.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..errors import MalformedURDFError, NoCollisionGeometryError
from .files import parse_urdf_tree
from .primitives import geometry_vertices
from .srdf import SRDFNameWarning, warn_once

if TYPE_CHECKING:
    from .model import Robot

_MOVING = ("revolute", "continuous", "prismatic")


class MimicJointWarning(UserWarning):
    """A URDF ``<mimic>`` joint loaded otherwise than Pinocchio's ``mimic=True`` would (see load_robot)."""


def read_urdf(urdf: Path, free_flyer: bool, package_dirs: list[str], mimic: bool) -> dict[str, Any]:
    """Parse ``urdf`` (a checked file) with ``package_dirs`` searched for ``package://`` URIs.

    Returns the fields of :class:`elcaps.robot.model.Robot` a URDF fills, as keyword arguments:
    ``model``, ``collision_model``, ``links`` (with collision geometry, URDF order), ``link_parent``,
    ``link_joint_type``, ``frame_ids``, ``_vertices`` (link -> (K, 3) read-only vertices in the link
    frame) and ``_geometries`` (link -> indices in ``collision_model.geometryObjects``).
    Raises :class:`MalformedURDFError` when Pinocchio cannot build it and
    :class:`NoCollisionGeometryError` when no link has collision geometry.
    """
    link_parent, joint_type = parse_urdf_tree(urdf, package_dirs)
    try:
        root_joint = [pin.JointModelFreeFlyer()] if free_flyer else []
        # relative mesh paths are resolved against the URDF's folder, as the URDF spec intends
        model, collision = _build_models(urdf, root_joint, [str(urdf.parent), *package_dirs], mimic)
    except (RuntimeError, ValueError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise MalformedURDFError(str(urdf), reason) from None
    vertices: dict[str, list[np.ndarray]] = {}
    geometries: dict[str, list[int]] = {}
    frame_ids: dict[str, int] = {}
    for gid, geom in enumerate(collision.geometryObjects):
        frame = model.frames[geom.parentFrame]
        link = frame.name
        frame_ids[link] = geom.parentFrame
        # geometry placement is relative to the parent joint; express the vertices in the link frame
        link_from_geom = frame.placement.inverse() * geom.placement
        local = geometry_vertices(geom.geometry)
        verts = local @ link_from_geom.rotation.T + link_from_geom.translation
        vertices.setdefault(link, []).append(verts)
        geometries.setdefault(link, []).append(gid)
    links = [link for link in link_parent if link in vertices]
    if not links:
        raise NoCollisionGeometryError(str(urdf), _count_visual_links(urdf))
    merged = {}
    for link in links:
        arr = np.ascontiguousarray(np.vstack(vertices[link]))
        arr.flags.writeable = False
        merged[link] = arr
    return {"model": model, "collision_model": collision, "links": links, "link_parent": link_parent,
            "link_joint_type": joint_type, "frame_ids": frame_ids, "_vertices": merged, "_geometries": geometries}


def load_srdf(robot: Robot, srdf_path: Path) -> None:
    """Check the SRDF against the robot (may raise), warn once if unsafe, load its reference states."""
    from .structure import srdf_checks

    rejected: Exception | None = None
    try:  # first: the unsafe-pair check looks at the reference postures (structure.reference_contacts)
        pin.loadReferenceConfigurations(robot.model, str(srdf_path), False)
    except (RuntimeError, ValueError) as exc:
        rejected = exc
    srdf_checks(robot, srdf_path, stacklevel=4)  # MalformedSRDFError for a broken or foreign file
    if rejected is not None:
        reason = str(rejected).splitlines()[0] if str(rejected) else type(rejected).__name__
        warn_once(srdf_path, f"{srdf_path}: Pinocchio rejected its group states ({reason}); no reference "
                  f"configurations loaded, its disabled pairs are still used", SRDFNameWarning, stacklevel=3)


def _build_models(urdf: Path, root_joint: list, package_dirs: list[str], mimic: bool
                  ) -> tuple[pin.Model, pin.GeometryModel]:
    """Pinocchio model and collision model of ``urdf``, mimic joints as :func:`load_robot` documents."""
    if mimic:
        frozen = _fixed_mimics(urdf)
        if frozen:
            warnings.warn(f"{urdf.name}: fixed joints carry a <mimic> of a moving joint; the URDF declares them "
                          f"fixed, so their links do not follow the primary (Pinocchio 4.1 cannot build them as "
                          f"mimics here): {', '.join(frozen)}", MimicJointWarning, stacklevel=4)
    try:
        model = pin.buildModelFromUrdf(str(urdf), *root_joint, mimic=mimic)
    except (RuntimeError, ValueError) as exc:
        if not mimic or "mimic" not in str(exc).lower():
            raise
        model = pin.buildModelFromUrdf(str(urdf), *root_joint)
        warnings.warn(f"{urdf.name}: Pinocchio cannot build its mimic joints ({str(exc).splitlines()[0]}); "
                      f"they are loaded as independent joints with their own coordinates: "
                      f"{', '.join(_mimic_joint_names(urdf))}", MimicJointWarning, stacklevel=4)
    collision = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION, package_dirs=package_dirs)
    return model, collision


def _fixed_mimics(urdf: Path) -> list[str]:
    """Names of the fixed joints of ``urdf`` that carry a ``<mimic>`` of a moving joint."""
    joints = ET.parse(urdf).getroot().findall("joint")  # parse_urdf_tree has already checked the XML
    kinds = {j.get("name"): j.get("type") for j in joints}
    out = []
    for j in joints:
        mimic = j.find("mimic")
        if j.get("type") == "fixed" and mimic is not None and kinds.get(mimic.get("joint")) in _MOVING:
            out.append(j.get("name", ""))
    return out


def _mimic_joint_names(urdf: Path) -> list[str]:
    """Names of the joints of ``urdf`` that carry a ``<mimic>``."""
    return [j.get("name", "") for j in ET.parse(urdf).getroot().findall("joint") if j.find("mimic") is not None]


def _count_visual_links(urdf: Path) -> int:
    """How many links of ``urdf`` have ``<visual>`` elements (for the no-collision message)."""
    try:
        return sum(1 for link in ET.parse(urdf).getroot().findall("link") if link.find("visual") is not None)
    except ET.ParseError:
        return 0
