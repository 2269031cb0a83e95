"""A Pinocchio ``GeometryModel`` of the fitted shapes with the active pairs (coal primitives).

Spheres, capsules and ellipsoids become ``coal.Sphere``, ``coal.Capsule`` and ``coal.Ellipsoid``
exactly. coal has no elliptical capsule: it becomes the ``coal.Convex`` hull of its enclosing mesh
(:mod:`elcaps.export.tessellation`), which contains the shape and lies within
:func:`~elcaps.export.tessellation.enclosing_tolerance` of it, so coal's distance of a pair is at most
elcaps' and at least elcaps' minus the two shapes' tolerances.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..body import BodyModel
from ..errors import InvalidValueError
from ..geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Shape, Sphere, frame_from_axis
from ..robot.primitives import coal_convex
from .tessellation import DEFAULT_SUBDIVISIONS, enclosing_mesh

if TYPE_CHECKING:
    from ..robot.model import Robot


def coal_shape(shape: Shape, subdivisions: int = DEFAULT_SUBDIVISIONS):
    """``(coal geometry, placement in the link frame (pin.SE3), tolerance m)`` of ``shape``.

    The tolerance is 0 for the exact primitives.
    """
    import coal

    if isinstance(shape, Sphere):
        return coal.Sphere(shape.radius), pin.SE3(np.eye(3), shape.center), 0.0
    if isinstance(shape, Capsule):
        return (coal.Capsule(shape.radius, shape.length),
                pin.SE3(frame_from_axis(shape.p1 - shape.p0), (shape.p0 + shape.p1) / 2), 0.0)
    if isinstance(shape, Ellipsoid):
        return coal.Ellipsoid(*shape.radii), pin.SE3(shape.rotation, shape.center), 0.0
    if isinstance(shape, EllipticalCapsule):
        verts, _, tol = enclosing_mesh(shape, subdivisions)
        return coal_convex(verts), pin.SE3(shape.rotation, shape.center), tol
    raise InvalidValueError("shape", type(shape).__name__, "sphere, capsule, ellipsoid or elliptical capsule")


def to_geometry_model(robot: Robot, body: BodyModel, subdivisions: int = DEFAULT_SUBDIVISIONS) -> pin.GeometryModel:
    """The body's shapes as a ``pin.GeometryModel`` for ``robot.model``, with the active pairs.

    Geometry objects are named ``<link>_<k>`` (the k-th shape of the link, in the body's order) and
    attached to the link's frame; there is one collision pair per shape pair of each active link
    pair of ``body.pairs``. Plug it into ``pin.computeDistances`` / ``computeCollisions``, pink's
    ``SelfCollisionBarrier`` or crocoddyl.
    """
    body.check_links(robot.links)
    model = robot.model
    gm = pin.GeometryModel()
    ids: dict[str, list[int]] = {}
    for ls in body.shapes:
        fid = robot.frame_ids[ls.link]
        frame = model.frames[fid]
        geom, placement, _ = coal_shape(ls.shape, subdivisions)
        k = len(ids.get(ls.link, []))
        obj = pin.GeometryObject(f"{ls.link}_{k}", int(frame.parentJoint), int(fid), frame.placement * placement, geom)
        ids.setdefault(ls.link, []).append(gm.addGeometryObject(obj))
    for a, b in body.pairs:
        for i in ids[a]:
            for j in ids[b]:
                gm.addCollisionPair(pin.CollisionPair(i, j))
    return gm


def shape_tolerances(body: BodyModel, subdivisions: int = DEFAULT_SUBDIVISIONS) -> list[float]:
    """Metres, per shape of ``body``: how far its exported form may reach beyond it (0 when exact)."""
    from .tessellation import enclosing_tolerance

    return [enclosing_tolerance(ls.shape, subdivisions) if isinstance(ls.shape, (Ellipsoid, EllipticalCapsule))
            else 0.0 for ls in body.shapes]
