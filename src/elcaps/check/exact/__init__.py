"""The exact tier: flagged link pairs decided on each geometry's convex hull or on the meshes.

See ``docs/exact.md``. :class:`ExactTier` is the entry point; :mod:`.hulls` packs the hulls and
:mod:`.kernels` holds the compiled GJK / EPA.
"""

from .hulls import Hulls, build_hulls, coal_convex, coal_hulls
from .tier import MODES, ExactTier

__all__ = ["MODES", "ExactTier", "Hulls", "build_hulls", "coal_convex", "coal_hulls"]
