"""The sampled collision matrix with MoveIt's reasons: which link pairs never or always collide.

The structural rules it starts from (adjacency, rigid pairs, the SRDF, :func:`default_pairs`) are
in :mod:`elcaps.robot.structure`. Every pair is a tuple ``(a, b)`` of two links of ``robot.links``
with ``a`` before ``b`` in that order, and pair lists are sorted by ``(index(a), index(b))``. Reasons
for a disabled pair use MoveIt's vocabulary (``Adjacent``, ``Default``, ``Always``, ``Never``, ``User``) plus one of
ours, ``Rigid``: both links hang on the same joint, so their relative pose never changes
(Pinocchio's ``addAllCollisionPairs`` skips these pairs too); a rigid pair that touches at the
neutral configuration is ``Default``, one that does not can never collide.

The package: :mod:`.sampling` (the two collision oracles, the Clopper-Pearson bound), :mod:`.matrix`
(:func:`generate_pairs`, :class:`PairMatrix`, :func:`compare_with_srdf`) and :mod:`.audit`
(:func:`audit_pairs`, :class:`PairAudit`). Every public name is importable from here.
"""

from .audit import AUDIT_SEED, PairAudit, audit_pairs
from .matrix import REASONS, SHAPES_WARNING, PairMatrix, compare_with_srdf, generate_pairs
from .sampling import ORACLES, collisions, mesh_collisions, shape_collisions, upper_bound

__all__ = [
    "AUDIT_SEED", "ORACLES", "REASONS", "SHAPES_WARNING", "PairAudit", "PairMatrix", "audit_pairs", "collisions",
    "compare_with_srdf", "generate_pairs", "mesh_collisions", "shape_collisions", "upper_bound",
]
