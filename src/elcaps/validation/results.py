"""The result types of a validation: :class:`FitValidation` (one fit), :class:`SwitchedOffPairs`
(coal on the pairs not checked) and :class:`ValidationResult` (all fits on the same configurations)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class FitValidation:
    """The validation of one fit (one BodyModel) on the shared configurations.

    Attributes
    ----------
    name : str
        The fit's name ("auto", "capsule", "model", …).
    pairs : list[tuple[str, str]]
        The P active pairs, in the order of the per-pair arrays.
    counts : (P, 4) int array
        Per pair: false negatives, false positives, true positives, true negatives.
    config_counts : (4,) int array
        The same per configuration (a configuration collides if any of its pairs does).
    vertices_total, vertices_outside : int
        Collision vertices of all links, and how many lie outside their link's shapes.
    links_outside : dict[str, int]
        Links with vertices outside their shapes, and how many.
    max_vertex_excess : float
        Largest ``signed_distance_bound`` of a vertex to its link's shapes (≤ 0 when enclosed).
    hull_gaps : (G,) float array
        ``shape distance − hull distance`` on the distance samples where the hulls are apart.
    distance_violations : int
        Distance samples with ``shape distance > max(hull distance, 0) + 1e-9`` (or above the mesh
        distance), i.e. enclosure broken in distance.
    mesh_gaps : (H,) float array
        ``shape distance − mesh distance`` on the mesh-distance samples where the meshes are apart.
    seconds : dict[str, float]
        Fitting (if done here) and checker time.
    free_configs, free_rejected : int
        Configurations free on the meshes (active pairs), and how many of them the shapes call colliding.
    free_rejection_pairs : list[dict]
        The pairs responsible, most first: ``pair``, ``jointly`` (free configurations this pair's
        shapes reject, possibly with others), ``alone`` (this pair the only one rejecting).
    switched_off : SwitchedOffPairs | None
        Collisions on the meshes of the pairs not in the active list (shared by all fits), None if not run.
    switched_off_called_free : int
        Configurations where a non-by-design switched-off pair collides and these shapes call the
        configuration free (the checker's answer is wrong there, not only the pair's).
    accept_disabled : bool
        The switched-off pairs' collisions were accepted (they do not fail the fit).
    exact : str | None
        The exact tier the ``exact_*`` fields were measured with (``"hulls"`` / ``"meshes"``), or None.
    exact_counts : (P, 4) int array | None
        Per pair (FN, FP, TP, TN) of the checker with the exact tier against coal on the meshes.
    exact_free_rejected : int
        Configurations free on the meshes that the checker with the exact tier calls colliding.
    exact_free_rejection_pairs : list[dict]
        The pairs responsible with the tier (as ``free_rejection_pairs``).
    exact_seconds : float
        Time of ``Checker(..., exact=exact).colliding_pairs`` on the samples.
    exact_coal_tolerance : int
        ``"hulls"``: samples where coal calls the meshes colliding and the hulls (which contain them)
        are apart by less than ``MESH_MARGIN`` (1e-5 m): coal's collision tolerance, not a miss;
        counted apart from :attr:`exact_false_negatives`.
    always_overlapping : list[dict]
        Active pairs whose shapes overlap in at least 99 % of the samples while their meshes never
        collide (``{"pair": [a, b], "overlap": share}``): the fit's worst pairs for free rejection
        (:func:`elcaps.validation.overlap_pairs.always_overlapping_pairs`).
    """

    name: str
    pairs: list[tuple[str, str]]
    counts: np.ndarray
    config_counts: np.ndarray
    vertices_total: int
    vertices_outside: int
    links_outside: dict[str, int]
    max_vertex_excess: float
    hull_gaps: np.ndarray
    distance_violations: int
    mesh_gaps: np.ndarray
    seconds: dict[str, float] = field(default_factory=dict)
    free_configs: int = 0
    free_rejected: int = 0
    free_rejection_pairs: list[dict[str, Any]] = field(default_factory=list)
    switched_off: SwitchedOffPairs | None = None
    switched_off_called_free: int = 0
    accept_disabled: bool = False
    exact: str | None = None
    exact_counts: np.ndarray | None = None
    exact_free_rejected: int = 0
    exact_free_rejection_pairs: list[dict[str, Any]] = field(default_factory=list)
    exact_seconds: float = 0.0
    exact_coal_tolerance: int = 0
    always_overlapping: list[dict[str, Any]] = field(default_factory=list)

    # -- totals ----------------------------------------------------------------------------------
    @property
    def false_negatives(self) -> int:
        return int(self.counts[:, 0].sum())

    @property
    def false_positives(self) -> int:
        return int(self.counts[:, 1].sum())

    @property
    def true_positives(self) -> int:
        return int(self.counts[:, 2].sum())

    @property
    def true_negatives(self) -> int:
        return int(self.counts[:, 3].sum())

    @property
    def false_positive_rate(self) -> float:
        """FP / (FP + TN) over (configuration, pair) samples: how often a free pair is flagged."""
        free = self.false_positives + self.true_negatives
        return self.false_positives / free if free else float("nan")

    @property
    def enclosure(self) -> float:
        """Fraction of collision vertices inside their link's shapes (1.0 = all)."""
        return 1.0 - self.vertices_outside / self.vertices_total if self.vertices_total else 1.0

    @property
    def gap_median(self) -> float:
        return float(np.median(self.hull_gaps)) if len(self.hull_gaps) else float("nan")

    @property
    def gap_p95(self) -> float:
        """95th percentile of the gap (the gap is ≤ 0, so this is its least-negative tail)."""
        return float(np.percentile(self.hull_gaps, 95)) if len(self.hull_gaps) else float("nan")

    @property
    def free_rejection(self) -> float:
        """Among configurations free on the meshes, the fraction the shapes call colliding (NaN if none free)."""
        return self.free_rejected / self.free_configs if self.free_configs else float("nan")

    @property
    def exact_free_rejection(self) -> float:
        """Free rejection with the exact tier (NaN without a tier or without free configurations)."""
        if self.exact is None or not self.free_configs:
            return float("nan")
        return self.exact_free_rejected / self.free_configs

    @property
    def exact_false_negatives(self) -> int:
        """(configuration, pair) samples colliding on the meshes that the tier calls free (0 without a tier),
        except coal's tolerance cases (:attr:`exact_coal_tolerance`)."""
        if self.exact_counts is None:
            return 0
        return int(self.exact_counts[:, 0].sum()) - self.exact_coal_tolerance

    @property
    def missed_switched_off(self) -> int:
        """Configurations where a switched-off pair that is not by design collides on the meshes."""
        return self.switched_off.rest_configs if self.switched_off is not None else 0

    @property
    def passed(self) -> bool:
        """No false negative, no collision through a switched-off pair (by-design pairs aside, unless
        ``accept_disabled``), every vertex enclosed, no distance above the hull distance."""
        return (self.false_negatives == 0 and self.vertices_outside == 0 and self.distance_violations == 0
                and self.exact_false_negatives == 0 and (self.accept_disabled or self.missed_switched_off == 0))

    def to_dict(self) -> dict[str, Any]:
        fn, fp, tp, tn = (int(v) for v in self.config_counts)
        n_cfg = fn + fp + tp + tn
        per_pair = [
            {"pair": list(p), "false_negatives": int(c[0]), "false_positives": int(c[1]),
             "true_positives": int(c[2]), "true_negatives": int(c[3])}
            for p, c in zip(self.pairs, self.counts, strict=True) if c[0] or c[1] or c[2]
        ]
        out: dict[str, Any] = {
            "free_rejection": self.free_rejection,
            "free_rejection_pairs": list(self.free_rejection_pairs),
            "always_overlapping_pairs": list(self.always_overlapping),
            "free_configurations": self.free_configs,
            "free_rejected": self.free_rejected,
            "exact": None if self.exact is None else {
                "mode": self.exact, "free_rejection": self.exact_free_rejection,
                "free_rejected": self.exact_free_rejected,
                "free_rejection_pairs": list(self.exact_free_rejection_pairs),
                "false_negatives": self.exact_false_negatives,
                "coal_tolerance": self.exact_coal_tolerance,
                "false_positives": int(self.exact_counts[:, 1].sum()) if self.exact_counts is not None else 0,
                "seconds": self.exact_seconds},
            "false_negatives": self.false_negatives,
            "missed_switched_off": self.missed_switched_off,
            "switched_off_called_free": self.switched_off_called_free,
            "accept_disabled": self.accept_disabled,
            "false_positives": self.false_positives,
            "true_positives": self.true_positives,
            "true_negatives": self.true_negatives,
            "false_positive_rate": self.false_positive_rate,
            "enclosure": self.enclosure,
            "gap_median": self.gap_median,
            "gap_p95": self.gap_p95,
            "gap_min": float(self.hull_gaps.min()) if len(self.hull_gaps) else None,
            "gap_max": float(self.hull_gaps.max()) if len(self.hull_gaps) else None,
            "gap_samples": len(self.hull_gaps),
            "distance_violations": self.distance_violations,
            "vertices": self.vertices_total,
            "vertices_outside": self.vertices_outside,
            "links_outside": dict(self.links_outside),
            "max_vertex_excess": self.max_vertex_excess,
            "configurations": {
                "false_negatives": fn, "false_positives": fp, "true_positives": tp, "true_negatives": tn,
                "collision_rate_meshes": (fn + tp) / n_cfg if n_cfg else 0.0,
                "collision_rate_shapes": (fp + tp) / n_cfg if n_cfg else 0.0,
                # undefined (NaN, null in JSON) when the meshes collide in every configuration
                "false_positive_rate": fp / (fp + tn) if fp + tn else float("nan"),
            },
            "passed": self.passed,
            "seconds": dict(self.seconds),
            "pairs": per_pair,
            "pairs_all_true_negative": len(self.pairs) - len(per_pair),
        }
        if len(self.mesh_gaps):
            out["mesh_gap_median"] = float(np.median(self.mesh_gaps))
            out["mesh_gap_p95"] = float(np.percentile(self.mesh_gaps, 95))
            out["mesh_gap_samples"] = len(self.mesh_gaps)
        return out


@dataclass(frozen=True)
class SwitchedOffPairs:
    """Coal on the meshes of the pairs NOT in the active list, on the validation's configurations.

    Attributes
    ----------
    pairs : list[(a, b)]
        The D switched-off pairs (every pair of links with geometry minus the active ones).
    collisions : (D,) int array
        Configurations in which each pair's meshes collide.
    by_design : (D,) bool array
        Pairs in contact by design, reported and never a failure: direct parent–child pairs
        (MoveIt's Adjacent rule), rigid pairs (same joint: constant relative pose) and pairs whose
        meshes collide in every configuration of the sample (``PairAudit.in_contact``).
    rest_configs : int
        Configurations where some switched-off pair that is not by design collides (missed collisions).
    by_design_configs : int
        Configurations where some by-design pair collides.
    samples : int
    """

    pairs: list[tuple[str, str]]
    collisions: np.ndarray
    by_design: np.ndarray
    rest_configs: int
    by_design_configs: int
    samples: int

    def rows(self, by_design: bool) -> list[dict[str, Any]]:
        """The colliding pairs of one group, most collisions first: pair, collisions, rate."""
        idx = [i for i in np.argsort(-self.collisions, kind="stable")
               if self.collisions[i] > 0 and bool(self.by_design[i]) == by_design]
        return [{"pair": list(self.pairs[i]), "collisions": int(self.collisions[i]),
                 "rate": float(self.collisions[i]) / self.samples if self.samples else 0.0,
                 "every_sample": bool(self.collisions[i] == self.samples)} for i in idx]

    def to_dict(self) -> dict[str, Any]:
        return {
            "pairs": len(self.pairs), "by_design_pairs": int(self.by_design.sum()),
            "missed_configurations": self.rest_configs, "by_design_configurations": self.by_design_configs,
            "missed": self.rows(False), "by_design": self.rows(True),
        }


@dataclass(frozen=True)
class ValidationResult:
    """The result of :func:`validate`: one :class:`FitValidation` per fit, on the same configurations.

    Attributes
    ----------
    robot : str
    samples : int
        Configurations drawn (collisions compared on all of them).
    seed : int
    distance_samples, mesh_distance_samples : int
        Configurations on which hull (and mesh) distances were compared.
    pairs : list[tuple[str, str]]
        The active pairs (the first fit's).
    fits : dict[str, FitValidation]
    mesh_collision_rate : float
        Fraction of (configuration, pair) samples where the meshes collide.
    seconds : dict[str, float]
        Time of each stage and ``total``.
    switched_off : SwitchedOffPairs | None
        Collisions of the pairs not in the active list (None when not run).
    accept_disabled : bool
    shard_size : int | None
        Configurations per shard: shard ``i`` draws its configurations with the seed
        ``SeedSequence([seed, i])`` (:mod:`elcaps.scale.shards`), whatever process runs it.
    """

    robot: str
    samples: int
    seed: int
    distance_samples: int
    mesh_distance_samples: int
    pairs: list[tuple[str, str]]
    fits: dict[str, FitValidation]
    mesh_collision_rate: float
    seconds: dict[str, float]
    switched_off: SwitchedOffPairs | None = None
    accept_disabled: bool = False
    shard_size: int | None = None

    @property
    def passed(self) -> bool:
        """Every fit passed (no missed collision of either kind, full enclosure)."""
        return all(f.passed for f in self.fits.values())

    def to_dict(self) -> dict[str, Any]:
        return {
            "robot": self.robot,
            "samples": self.samples,
            "seed": self.seed,
            "shard_size": self.shard_size,
            "distance_samples": self.distance_samples,
            "mesh_distance_samples": self.mesh_distance_samples,
            "pairs": len(self.pairs),
            "mesh_collision_rate": self.mesh_collision_rate,
            "passed": self.passed,
            "accept_disabled": self.accept_disabled,
            "switched_off": self.switched_off.to_dict() if self.switched_off is not None else None,
            "fits": {name: f.to_dict() for name, f in self.fits.items()},
            "time": dict(self.seconds),
        }


__all__ = ["FitValidation", "SwitchedOffPairs", "ValidationResult"]
