"""Auditing a list of switched-off pairs on the meshes in a fresh sample (:func:`audit_pairs`)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InvalidValueError
from ..robot.structure import (
    Pair,
    direct_adjacent_pairs,
    in_contact_by_design,
    link_index,
    ordered_pair,
    reference_contacts,
    sort_pairs,
)
from .sampling import check_sampling_args, link_pair, mesh_collisions, upper_bound

if TYPE_CHECKING:
    from ..robot.model import Robot

#: Seed of :func:`audit_pairs`' fresh sample (not :func:`generate_pairs`' default seed 0).
AUDIT_SEED = 1


@dataclass(frozen=True)
class PairAudit:
    """How often each switched-off pair collides on the meshes in a fresh sample.

    Attributes
    ----------
    robot : str
    source : str
        Where the pair list came from (an SRDF path, "generated", "given").
    samples, seed : int
    reasons : dict[(a, b), str]
        Every audited (switched-off) pair -> its reason ("" when none given), ``robot.links`` order.
    collisions : dict[(a, b), int]
        Samples in which the pair's meshes collide.
    adjacent : list[(a, b)]
        The audited pairs that are direct parent–child pairs (MoveIt's rule keeps them off).
    posture : list[(a, b)]
        The audited pairs whose meshes collide at the robot's own reference posture (SRDF group
        states, :func:`elcaps.robot.structure.reference_contacts`): in contact by design.
    """

    robot: str
    source: str
    samples: int
    seed: int
    reasons: dict[Pair, str]
    collisions: dict[Pair, int]
    adjacent: list[Pair] = field(default_factory=list)
    posture: list[Pair] = field(default_factory=list)

    def _by_design(self, pair: Pair) -> bool:
        return pair in set(self.posture) or in_contact_by_design(self.collisions[pair], self.samples)

    def rate(self, pair: Pair) -> float:
        return self.collisions[pair] / self.samples if self.samples else 0.0

    @property
    def unsafe(self) -> list[Pair]:
        """Switched-off pairs that collide in some samples, direct adjacency and contact by design aside.

        Contact by design: colliding at the robot's reference posture, or in at least 99.9 % of the
        samples (:data:`elcaps.robot.structure.BY_DESIGN_FRACTION`). A collision of an unsafe pair is
        one that a checker using the list misses.
        """
        adj = set(self.adjacent)
        return [p for p, k in self.collisions.items() if k > 0 and p not in adj and not self._by_design(p)]

    @property
    def in_contact(self) -> list[Pair]:
        """Switched-off pairs (direct adjacency aside) in contact by design (reference posture, or ≥ 99.9 %)."""
        adj = set(self.adjacent)
        return [p for p, k in self.collisions.items() if k > 0 and p not in adj and self._by_design(p)]

    @property
    def adjacent_colliding(self) -> list[Pair]:
        """Direct parent–child pairs that collide in some but not all samples (reported, kept off)."""
        return [p for p in self.adjacent if 0 < self.collisions[p] < self.samples]

    @property
    def safe(self) -> bool:
        return not self.unsafe

    def to_dict(self) -> dict[str, Any]:
        def row(p: Pair) -> dict[str, Any]:
            k = self.collisions[p]
            return {"pair": list(p), "reason": self.reasons[p], "collisions": k, "rate": self.rate(p),
                    "collision_upper95": upper_bound(k, self.samples)}

        return {
            "robot": self.robot, "source": self.source, "samples": self.samples, "seed": self.seed,
            "audited": len(self.reasons), "safe": self.safe,
            "unsafe": [row(p) for p in sorted(self.unsafe, key=lambda p: -self.collisions[p])],
            "in_contact": [row(p) for p in self.in_contact],
            "adjacent": len(self.adjacent),
            "adjacent_colliding": [row(p) for p in self.adjacent_colliding],
            "never_collision_upper95": upper_bound(0, self.samples),
            "pairs": [row(p) for p in self.reasons],
        }

    def lines(self) -> list[str]:
        """A few lines of text: the unsafe pairs with their rates first."""
        n = self.samples
        out = [f"{self.robot}: audit of {len(self.reasons)} switched-off pairs ({self.source}) on the meshes, "
               f"{n} fresh configurations (seed {self.seed})"]
        bad = sorted(self.unsafe, key=lambda p: -self.collisions[p])
        if bad:
            out.append(f"UNSAFE: {len(bad)} switched-off pairs collide on the meshes (their collisions are missed):")
            for p in bad:
                k = self.collisions[p]
                out.append(f"  {p[0]} – {p[1]} ({self.reasons[p] or 'no reason'}): {k} of {n} "
                           f"({100 * k / n:.2f} %)")
        else:
            out.append(f"no switched-off pair collides on the meshes (95 % upper bound of each rate "
                       f"{100 * upper_bound(0, n):.3f} %) apart from those below")
        out.append(f"in contact by design (at the robot's reference posture, or in ≥ 99.9 % of samples): "
                   f"{len(self.in_contact)}")
        adj = self.adjacent_colliding
        out.append(f"direct parent–child pairs (off by MoveIt's rule): {len(self.adjacent)}, of which "
                   f"{len(adj)} collide in some samples"
                   + (": " + ", ".join(f"{a}–{b} {100 * self.rate((a, b)):.1f} %" for a, b in adj[:8])
                      + (" …" if len(adj) > 8 else "") if adj else ""))
        return out


def audit_pairs(robot: Robot, disabled: Mapping[Any, str] | Iterable[Sequence[str]], samples: int = 20_000,
                seed: int = AUDIT_SEED, progress: bool = False, source: str = "given") -> PairAudit:
    """Check every switched-off pair on the meshes (coal) in ``samples`` fresh random configurations.

    Parameters
    ----------
    robot : the robot.
    disabled : {(a, b): reason} (e.g. :func:`srdf_disabled_pairs` or ``PairMatrix.disabled``) or
        pairs; pairs naming links without collision geometry are left out.
    samples : N configurations, ``robot.random_configurations(N, seed)``.
    seed : their seed (default :data:`AUDIT_SEED`, another sample than :func:`generate_pairs`').

    Returns
    -------
    PairAudit
        ``.unsafe`` names the pairs that collide in some samples (direct adjacency aside).
    """
    check_sampling_args(samples, seed, "meshes", 1.0)
    if samples < 1:
        raise InvalidValueError("samples", samples, "at least 1")
    items = disabled.items() if isinstance(disabled, Mapping) else ((p, "") for p in disabled)
    idx = link_index(robot)
    reasons: dict[Pair, str] = {}
    for p, r in items:
        a, b = link_pair(p)
        if a in idx and b in idx and a != b:
            reasons.setdefault(ordered_pair(robot, a, b), str(r or ""))
    reasons = {p: reasons[p] for p in sort_pairs(robot, reasons)}
    pairs = list(reasons)
    hits = mesh_collisions(robot, pairs, robot.random_configurations(int(samples), seed=int(seed)),
                           progress=progress, desc=f"{robot.name} audit (meshes)") if pairs else np.zeros((0, 0))
    counts = {p: int(c) for p, c in zip(pairs, hits.sum(axis=0), strict=True)} if pairs else {}
    direct = set(direct_adjacent_pairs(robot))
    posture = reference_contacts(robot, [p for p in pairs if p not in direct])
    result = PairAudit(robot=robot.name, source=source, samples=int(samples), seed=int(seed), reasons=reasons,
                       collisions=counts, adjacent=[p for p in pairs if p in direct],
                       posture=[p for p in pairs if p in posture])
    return result
