"""Narrow phase: exact signed distances between elcaps shapes, and the paper's scheme.

``distance(shape_a, shape_b, method="exact")`` returns a :class:`Contact`; ``method="paper"``
returns a :class:`PaperContact`. The compiled kernels for the batched checker are in
:mod:`elcaps.geometry.narrowphase.kernels` (``signed_distance``, ``signed_distance_value``,
``paper_collide``).
"""

from .api import METHODS, Contact, PaperContact, distance

__all__ = ["METHODS", "Contact", "PaperContact", "distance"]
