"""Certified-enclosing, least-volume shapes fitted to a robot's collision vertices.

:func:`fit` is the entry point (a :class:`~elcaps.body.BodyModel` for a robot);
:func:`fit_shape` fits one point set. Every fitted shape contains every input point (verified
with the shape's exact inside test); a link may get several shapes whose union covers its hull.
"""

from .fit import DEFAULT_MAX_OVERSHOOT, fit, fit_link
from .multi import fit_link_shapes
from .single import fit_kinds, fit_shape
from .verify import enclose, overshoot

__all__ = [
    "DEFAULT_MAX_OVERSHOOT",
    "enclose",
    "fit",
    "fit_kinds",
    "fit_link",
    "fit_link_shapes",
    "fit_shape",
    "overshoot",
]
