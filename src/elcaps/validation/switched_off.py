"""Coal on the meshes of the pairs a model does not check (switched off), in pieces that add up.

A switched-off pair is *by design* when it is a direct parent–child pair, a rigid pair, in contact
at one of the robot's reference postures (all known before sampling: the *static* part), or when
it collides in at least 99.9 % of all the run's samples (known only once every configuration is
counted). A configuration is a *missed* collision when a pair that is not by design collides
there. So that a run cut into shards gives the same answer as one pass, each shard keeps its
per-pair counts and a compact summary of its configurations: the distinct *patterns* (static pair
colliding, a pair that cannot be by design colliding, which of the shard's candidates for the
99.9 % rule collide, and whether each fit's shapes collide) with how many configurations show
each. A pair is a candidate of a shard when it misses at most ``(1 − 0.999)·N`` of the shard's
configurations (N: the run's samples); any other pair cannot reach 99.9 % overall.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._progress import progress_bar
from ..robot.mesh_oracle import MeshOracle
from ..robot.model import Robot
from ..robot.structure import BY_DESIGN_FRACTION, in_contact_by_design
from .results import SwitchedOffPairs


@dataclass(frozen=True)
class OffPlan:
    """The switched-off pairs of a model and which of them are by design before sampling.

    Attributes
    ----------
    pairs : list[(a, b)]
        The D pairs of links with geometry not in the active list.
    static : (D,) bool
        Direct parent–child, rigid, or in contact at a reference posture.
    """

    pairs: list[tuple[str, str]]
    static: np.ndarray

    @property
    def width(self) -> int:
        """Columns of a pattern before the fits' bits: static hit, other hit, the D pair columns."""
        return 2 + len(self.pairs)


def off_plan(robot: Robot, active: list[tuple[str, str]]) -> OffPlan:
    """The pairs of ``robot`` not in ``active`` and their static by-design flags."""
    from ..robot.structure import all_pairs, direct_adjacent_pairs, reference_contacts, rigid_pairs

    on = {frozenset(p) for p in active}
    off = [p for p in all_pairs(robot) if frozenset(p) not in on]
    design = {frozenset(p) for p in direct_adjacent_pairs(robot)} | {frozenset(p) for p in rigid_pairs(robot)}
    design |= {frozenset(p) for p in reference_contacts(robot, off)}  # in contact at the robot's own posture
    return OffPlan(off, np.array([frozenset(p) in design for p in off], dtype=bool))


def off_patterns(plan: OffPlan, hit: np.ndarray, total: int, shape_any: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One shard's summary of the switched-off pairs' collisions.

    Parameters
    ----------
    plan : the switched-off pairs.
    hit : (n, D) bool, their meshes colliding at the shard's configurations.
    total : N, the run's number of configurations (for the 99.9 % rule).
    shape_any : (n, F) bool, each fit's shapes colliding somewhere (active pairs) per configuration.

    Returns
    -------
    (collisions (D,) int64, patterns (U, W) uint8 packed bits, counts (U,) int64)
    """
    n = len(hit)
    counts = hit.sum(axis=0).astype(np.int64)
    dynamic = ~plan.static
    candidate = dynamic & (n - counts <= (1.0 - BY_DESIGN_FRACTION) * total + 1.0)
    bits = np.zeros((n, plan.width + shape_any.shape[1]), dtype=bool)
    bits[:, 0] = hit[:, plan.static].any(axis=1)
    bits[:, 1] = hit[:, dynamic & ~candidate].any(axis=1)
    bits[:, 2:plan.width] = hit & candidate
    bits[:, plan.width:] = shape_any
    if n == 0:
        return counts, np.zeros((0, (bits.shape[1] + 7) // 8), dtype=np.uint8), np.zeros(0, dtype=np.int64)
    patterns, pattern_counts = np.unique(np.packbits(bits, axis=1), axis=0, return_counts=True)
    return counts, patterns, pattern_counts.astype(np.int64)


def classify(plan: OffPlan, collisions: np.ndarray, patterns: np.ndarray, pattern_counts: np.ndarray,
             samples: int, fits: int) -> tuple[SwitchedOffPairs, np.ndarray]:
    """The switched-off pairs' result from the merged shard summaries (:func:`off_patterns`).

    Returns
    -------
    (SwitchedOffPairs, called_free (F,) int)
        ``called_free[f]``: configurations with a missed collision that fit ``f``'s shapes call free.
    """
    every = np.array([in_contact_by_design(int(k), samples) for k in collisions], dtype=bool)
    by_design = plan.static | every
    bits = np.unpackbits(patterns, axis=1, count=plan.width + fits).astype(bool) if len(patterns) \
        else np.zeros((0, plan.width + fits), dtype=bool)
    cols = bits[:, 2:plan.width]
    rest = bits[:, 1] | cols[:, ~by_design].any(axis=1)
    design_any = bits[:, 0] | cols[:, every].any(axis=1)
    shape_any = bits[:, plan.width:]
    called_free = np.array([int(pattern_counts[rest & ~shape_any[:, f]].sum()) for f in range(fits)], dtype=np.int64)
    result = SwitchedOffPairs(pairs=list(plan.pairs), collisions=np.asarray(collisions, dtype=np.int64),
                              by_design=by_design, rest_configs=int(pattern_counts[rest].sum()),
                              by_design_configs=int(pattern_counts[design_any].sum()), samples=int(samples))
    return result, called_free


def switched_off_collisions(robot: Robot, active: list[tuple[str, str]], Q: np.ndarray,
                            progress: bool = False) -> tuple[SwitchedOffPairs, np.ndarray]:
    """Coal on the meshes of every pair not in ``active``, at ``Q`` (N, nq), in one pass.

    Returns
    -------
    (SwitchedOffPairs, (N,) bool)
        The counts, and per configuration whether a non-by-design switched-off pair collides.
    """
    plan = off_plan(robot, active)
    if plan.pairs and len(Q):
        with progress_bar(len(Q), "coal meshes: switched-off pairs", progress) as bar:
            hit = MeshOracle(robot, plan.pairs).collisions(Q, bar.update)
    else:
        hit = np.zeros((len(Q), len(plan.pairs)), dtype=bool)
    counts = hit.sum(axis=0)
    every = np.array([in_contact_by_design(int(k), len(Q)) for k in counts], dtype=bool)  # ≥ 99.9 % of samples
    by_design = plan.static | every
    rest = np.asarray(hit[:, ~by_design].any(axis=1))  # (N,) False where no pair is in the group
    design_any = np.asarray(hit[:, by_design].any(axis=1))
    result = SwitchedOffPairs(pairs=plan.pairs, collisions=counts.astype(np.int64), by_design=by_design,
                              rest_configs=int(rest.sum()), by_design_configs=int(design_any.sum()),
                              samples=len(Q))
    return result, rest


__all__ = ["OffPlan", "classify", "off_patterns", "off_plan", "switched_off_collisions"]
