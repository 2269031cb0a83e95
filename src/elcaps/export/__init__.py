"""Exports of a fitted model: URDF (yourdfpy), MJCF (MuJoCo), a Pinocchio ``GeometryModel``.

See ``docs/export.md``. The ellipsoidal shapes that a format has no primitive for become convex
meshes that enclose them within a stated tolerance (:mod:`elcaps.export.tessellation`).
"""

from __future__ import annotations

from .geometry_model import coal_shape, shape_tolerances, to_geometry_model
from .tessellation import DEFAULT_SUBDIVISIONS, enclosing_mesh, enclosing_tolerance

__all__ = ["DEFAULT_SUBDIVISIONS", "coal_shape", "enclosing_mesh", "enclosing_tolerance", "export_mjcf",
           "export_urdf", "shape_tolerances", "to_geometry_model"]


def export_urdf(*args, **kwargs):
    """See :func:`elcaps.export.urdf.export_urdf`."""
    from .urdf import export_urdf as run

    return run(*args, **kwargs)


def export_mjcf(*args, **kwargs):
    """See :func:`elcaps.export.mjcf.export_mjcf`."""
    from .mjcf import export_mjcf as run

    return run(*args, **kwargs)
