"""The robot's URDF with each link's collision elements replaced by its fitted shapes (yourdfpy).

Visual elements, joints and everything else yourdfpy reads are kept. Per shape kind:

- sphere: a ``<sphere>``;
- capsule: a ``<cylinder>`` plus a ``<sphere>`` at each end (their union is the capsule exactly;
  neither Pinocchio's URDF parser nor yourdfpy reads ``<capsule>``), or with ``capsule_tags=True``
  one ``<capsule radius length>`` for parsers that accept it;
- ellipsoid and elliptical capsule: a convex OBJ mesh that encloses the shape and lies within
  :func:`~elcaps.export.tessellation.enclosing_tolerance` of it (0.455 % of the largest semi-axis
  at the default 3 subdivisions), written in a folder ``<stem>_meshes/`` next to the URDF.

A link that carries no shape gets no collision element (elcaps does not check it either).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .._io import atomic_write_text
from ..body import BodyModel
from ..errors import InvalidValueError
from ..geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Shape, Sphere, frame_from_axis
from .tessellation import DEFAULT_SUBDIVISIONS, enclosing_mesh, obj_text

if TYPE_CHECKING:
    from ..robot.model import Robot

_CAPSULE_TAG = "__elcaps_capsule__"


@dataclass
class UrdfExport:
    """What :func:`export_urdf` wrote.

    Attributes
    ----------
    urdf : Path
    meshes : list[Path]
        The enclosing meshes, in the order of the body's shapes that needed one.
    tolerance : dict[str, float]
        Mesh file name -> metres: the mesh lies within this of its shape (and encloses it).
    """

    urdf: Path
    meshes: list[Path] = field(default_factory=list)
    tolerance: dict[str, float] = field(default_factory=dict)


def _pose(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = rotation
    m[:3, 3] = translation
    return m


def collision_elements(shape: Shape, name: str, mesh_uri: str | None = None, capsule_tags: bool = False) -> list:
    """yourdfpy ``Collision`` elements, in the link frame, whose union is ``shape`` (or its enclosing
    mesh ``mesh_uri`` for the ellipsoidal kinds)."""
    import yourdfpy as yd

    if isinstance(shape, Sphere):
        return [yd.Collision(name, _pose(np.eye(3), shape.center), yd.Geometry(sphere=yd.Sphere(shape.radius)))]
    if isinstance(shape, Capsule):
        ends = [yd.Collision(f"{name}_end{k}", _pose(np.eye(3), p), yd.Geometry(sphere=yd.Sphere(shape.radius)))
                for k, p in enumerate((shape.p0, shape.p1))]
        if shape.length == 0:
            return ends[:1]
        mid, rot = (shape.p0 + shape.p1) / 2, frame_from_axis(shape.p1 - shape.p0)
        cyl = yd.Geometry(cylinder=yd.Cylinder(shape.radius, shape.length))
        if capsule_tags:
            return [yd.Collision(f"{_CAPSULE_TAG}{name}", _pose(rot, mid), cyl)]
        return [yd.Collision(name, _pose(rot, mid), cyl), *ends]
    if isinstance(shape, (Ellipsoid, EllipticalCapsule)):
        if mesh_uri is None:
            raise InvalidValueError("mesh_uri", None, "a mesh file name for an ellipsoidal shape")
        return [yd.Collision(name, _pose(shape.rotation, shape.center), yd.Geometry(mesh=yd.Mesh(mesh_uri)))]
    raise InvalidValueError("shape", type(shape).__name__, "sphere, capsule, ellipsoid or elliptical capsule")


def urdf_with_shapes(urdf_path: str | os.PathLike, body: BodyModel, mesh_folder: str,
                     capsule_tags: bool = False, subdivisions: int = DEFAULT_SUBDIVISIONS
                     ) -> tuple[str, dict[str, tuple[str, float]]]:
    """``(URDF text, {mesh file name: (OBJ text, tolerance m)})``; mesh URIs are ``mesh_folder/name``."""
    import yourdfpy as yd
    from lxml import etree

    urdf = yd.URDF.load(str(urdf_path), build_scene_graph=False, build_collision_scene_graph=False,
                        load_meshes=False, load_collision_meshes=False,
                        filename_handler=yd.filename_handler_null)
    names = {link.name for link in urdf.robot.links}
    for link in body.links:
        if link not in names:
            raise InvalidValueError("model link", link, f"a link of {Path(urdf_path).name}")
    meshes: dict[str, tuple[str, float]] = {}
    per_link: dict[str, list] = {}
    count: dict[str, int] = {}
    for ls in body.shapes:
        k = count.get(ls.link, 0)
        count[ls.link] = k + 1
        name = f"elcaps_{ls.link}_{k}"
        uri = None
        if isinstance(ls.shape, (Ellipsoid, EllipticalCapsule)):
            file = f"{ls.link}_{k}.obj"
            verts, faces, tol = enclosing_mesh(ls.shape, subdivisions)
            meshes[file] = (obj_text(verts, faces), tol)
            uri = f"{mesh_folder}/{file}"
        per_link.setdefault(ls.link, []).extend(collision_elements(ls.shape, name, uri, capsule_tags))
    for link in urdf.robot.links:
        link.collisions = per_link.get(link.name, [])
    tree = urdf.write_xml()
    if capsule_tags:
        for col in tree.getroot().iter("collision"):
            if col.get("name", "").startswith(_CAPSULE_TAG):
                col.set("name", col.get("name")[len(_CAPSULE_TAG):])
                cyl = col.find("geometry/cylinder")
                cyl.tag = "capsule"
    text = etree.tostring(tree, xml_declaration=True, pretty_print=True, encoding="utf-8").decode()
    return text, meshes


def export_urdf(robot: Robot, body: BodyModel, path: str | os.PathLike, capsule_tags: bool = False,
                subdivisions: int = DEFAULT_SUBDIVISIONS) -> UrdfExport:
    """Write ``robot``'s URDF with the collision elements replaced by ``body``'s shapes.

    Parameters
    ----------
    robot : elcaps.robot.Robot (its ``urdf_path`` is read).
    body : the fitted model (its links must be the robot's).
    path : the URDF to write; the meshes go to ``<stem>_meshes/`` beside it.
    capsule_tags : write ``<capsule>`` instead of cylinder + two spheres.
    subdivisions : icosphere subdivisions of the enclosing meshes (1 to 5).

    Every file is written atomically (meshes first, the URDF last).
    """
    body.check_links(robot.links)
    target = Path(path)
    folder_name = f"{target.stem}_meshes"
    text, meshes = urdf_with_shapes(robot.urdf_path, body, folder_name, capsule_tags, subdivisions)
    result = UrdfExport(target)
    if meshes:
        folder = target.parent / folder_name
        folder.mkdir(exist_ok=True)
        for file, (obj, tol) in meshes.items():
            result.meshes.append(atomic_write_text(folder / file, obj))
            result.tolerance[file] = tol
    result.urdf = atomic_write_text(target, text)
    return result
