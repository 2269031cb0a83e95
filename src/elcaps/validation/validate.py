"""Validation of fitted shapes against coal on the robot's original collision meshes.

For N seeded random configurations and every active link pair, the shapes' verdict (signed
distance ≤ 0) is compared with coal's collision test on the meshes (through Pinocchio), and
counted as a true/false positive/negative, per pair, in total and per configuration. On a subset
of the configurations the shapes' distances are compared with coal's distances between the
meshes' convex hulls (and optionally the meshes themselves): since every shape of a link
contains that link's hull, ``shape distance ≤ hull distance ≤ mesh distance`` must hold, so the
gap ``shape − hull`` is never positive (beyond 1e-9 m) and its median / 95th percentile show how
tight the fit is. Finally every collision vertex of every link is tested against the union of
that link's shapes (enclosure).

Two kinds of missed collision are counted. (a) False negatives: an active pair whose meshes
collide and whose shapes do not. (b) Collisions through switched-off pairs: every pair NOT in the
model's active list is run through coal on the meshes too; those that collide are split into
pairs "by design" (direct parent–child pairs, MoveIt's Adjacent rule; rigid pairs with a
constant relative pose; pairs colliding at the robot's own reference posture, an SRDF group
state such as Talos's ``half_sitting``; pairs colliding in at least 99.9 % of the samples:
reported, never a failure, as
``elcaps.collision_matrix.PairAudit``) and the rest (collisions the checker cannot see). The report leads
with the free rejection: among the configurations free on the meshes (active pairs), the
fraction the shapes call colliding, and the pairs responsible.

A fit passes when it has no false negative, no configuration where a switched-off pair other
than a by-design one collides (unless ``accept_disabled``), encloses every vertex and never
exceeds the hull distance. The same configurations are run for every fit given (by default the chosen model and
the circular-capsule-only fit), so their false-positive rates compare directly.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._progress import check_count, progress_bar
from ..body import BodyModel
from ..errors import InvalidValueError, UnknownLinkError
from ..robot.mesh_oracle import MeshOracle
from ..robot.model import Robot

#: Tolerance (metres) of the enclosure checks: vertex inside shape, shape distance ≤ hull distance.
ENCLOSURE_TOL = 1e-9

#: Cutoff (metres) of the checker on configurations that only need the collision verdict: pairs
#: whose outer bounds are farther apart are not computed, and ``min(d, cutoff) ≤ 0`` iff ``d ≤ 0``.
VERDICT_CUTOFF = 1e-4

DistanceFunction = Callable[..., np.ndarray]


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

    @property
    def passed(self) -> bool:
        """Every fit passed (no missed collision of either kind, full enclosure)."""
        return all(f.passed for f in self.fits.values())

    def to_dict(self) -> dict[str, Any]:
        return {
            "robot": self.robot,
            "samples": self.samples,
            "seed": self.seed,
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


# -- pieces --------------------------------------------------------------------------------------
def confusion(mesh: np.ndarray, shapes: np.ndarray) -> np.ndarray:
    """Per-column counts of (FN, FP, TP, TN) for boolean verdicts (N, P) -> (P, 4) int."""
    mesh = np.asarray(mesh, dtype=bool)
    shapes = np.asarray(shapes, dtype=bool)
    return np.stack([
        (mesh & ~shapes).sum(axis=0), (~mesh & shapes).sum(axis=0),
        (mesh & shapes).sum(axis=0), (~mesh & ~shapes).sum(axis=0),
    ], axis=1).astype(np.int64)


def free_rejection_pairs(pairs: list[tuple[str, str]], mesh_hit: np.ndarray, shape_hit: np.ndarray,
                         top: int = 10) -> tuple[int, int, list[dict[str, Any]]]:
    """Free rejection and the pairs behind it.

    Parameters
    ----------
    pairs : the P active pairs.
    mesh_hit, shape_hit : (N, P) bool, meshes / shapes colliding per configuration and pair.
    top : how many pairs to list.

    Returns
    -------
    (free, rejected, rows)
        Configurations free on the meshes, how many of them the shapes call colliding, and for
        the ``top`` pairs with most such configurations: ``pair``, ``jointly`` (free configurations
        the pair's shapes reject, with or without others) and ``alone`` (the only pair rejecting).
    """
    free = ~mesh_hit.any(axis=1) if mesh_hit.shape[1] else np.ones(len(mesh_hit), dtype=bool)
    rej = shape_hit[free]
    rejected = rej.any(axis=1) if rej.shape[1] else np.zeros(len(rej), dtype=bool)
    jointly = rej.sum(axis=0)
    alone = rej[rej.sum(axis=1) == 1].sum(axis=0)
    order = [int(i) for i in np.lexsort((-alone, -jointly)) if jointly[i] > 0][:top]
    rows = [{"pair": list(pairs[i]), "jointly": int(jointly[i]), "alone": int(alone[i])} for i in order]
    return int(free.sum()), int(rejected.sum()), rows


def switched_off_collisions(robot: Robot, active: list[tuple[str, str]], Q: np.ndarray,
                            progress: bool = False) -> tuple[SwitchedOffPairs, np.ndarray]:
    """Coal on the meshes of every pair not in ``active``, at ``Q`` (N, nq).

    Returns
    -------
    (SwitchedOffPairs, (N,) bool)
        The counts, and per configuration whether a non-by-design switched-off pair collides.
    """
    from ..robot.structure import (
        all_pairs,
        direct_adjacent_pairs,
        in_contact_by_design,
        reference_contacts,
        rigid_pairs,
    )

    on = {frozenset(p) for p in active}
    off = [p for p in all_pairs(robot) if frozenset(p) not in on]
    design = {frozenset(p) for p in direct_adjacent_pairs(robot)} | {frozenset(p) for p in rigid_pairs(robot)}
    design |= {frozenset(p) for p in reference_contacts(robot, off)}  # in contact at the robot's own posture
    if off and len(Q):
        with progress_bar(len(Q), "coal meshes: switched-off pairs", progress) as bar:
            hit = MeshOracle(robot, off).collisions(Q, bar.update)
    else:
        hit = np.zeros((len(Q), len(off)), dtype=bool)
    counts = hit.sum(axis=0)
    every = np.array([in_contact_by_design(int(k), len(Q)) for k in counts], dtype=bool)  # ≥ 99.9 % of samples
    by_design = np.array([frozenset(p) in design for p in off], dtype=bool) | every
    rest = hit[:, ~by_design].any(axis=1) if (~by_design).any() else np.zeros(len(Q), dtype=bool)
    design_any = hit[:, by_design].any(axis=1) if by_design.any() else np.zeros(len(Q), dtype=bool)
    result = SwitchedOffPairs(pairs=off, collisions=hit.sum(axis=0).astype(np.int64), by_design=by_design,
                              rest_configs=int(rest.sum()), by_design_configs=int(design_any.sum()),
                              samples=len(Q))
    return result, rest


def vertex_enclosure(
    robot: Robot, body: BodyModel, tol: float = ENCLOSURE_TOL,
) -> tuple[int, int, dict[str, int], float]:
    """Test every collision vertex of every link against the union of that link's shapes.

    Returns ``(vertices_total, vertices_outside, {link: outside count}, max_excess)``. A link
    without any shape has all its vertices outside (and an infinite excess).
    """
    total, outside, links_outside, max_excess = 0, 0, {}, -np.inf
    for link in robot.links:
        points = robot.vertices(link)
        total += len(points)
        shapes = body.shapes_of(link)
        if not shapes:
            outside += len(points)
            links_outside[link] = len(points)
            max_excess = np.inf
            continue
        bound = np.min([s.signed_distance_bound(points) for s in shapes], axis=0)
        n_out = int(np.count_nonzero(bound > tol))
        if len(bound):
            max_excess = max(max_excess, float(bound.max()))
        if n_out:
            outside += n_out
            links_outside[link] = n_out
    return total, outside, links_outside, float(max_excess)


def checker_distances(robot: Robot, body: BodyModel, Q: np.ndarray, cutoff: float | None = None) -> np.ndarray:
    """Signed distances of ``body.pairs`` with the compiled checker, (N, nq) -> (N, P).

    With ``cutoff`` the values are ``min(distance, cutoff)`` (the checker skips far pairs).
    """
    from ..check.checker import Checker

    checker = Checker(robot, body)
    if len(Q) == 0:
        return np.zeros((0, len(body.pairs)))
    d = np.asarray(checker.distances(Q, cutoff=cutoff), dtype=np.float64).reshape(len(Q), -1)
    column = {tuple(p): k for k, p in enumerate(checker.pairs)}
    return d[:, [column[tuple(p)] for p in body.pairs]]


# -- the engine ----------------------------------------------------------------------------------
def validate_models(
    robot: Robot,
    models: Mapping[str, BodyModel],
    samples: int = 5000,
    seed: int = 0,
    distance_samples: int = 500,
    mesh_distance_samples: int = 0,
    progress: bool = False,
    distance_function: DistanceFunction | None = None,
    fit_seconds: Mapping[str, float] | None = None,
    accept_disabled: bool = False,
    switched_off: bool = True,
    exact: str | None = None,
) -> ValidationResult:
    """Validate several models of ``robot`` on the same configurations and the same pairs.

    Parameters
    ----------
    robot : the robot.
    models : {name: BodyModel}; the first model's ``pairs`` are the pairs compared for all.
    samples : N random configurations (``robot.random_configurations(N, seed)``).
    seed : the seed of the configurations.
    distance_samples : how many of them (the first ones) get hull distances.
    mesh_distance_samples : how many of them get mesh distances (about 0.2 s each on Talos).
    progress : show tqdm progress bars on stderr.
    distance_function : ``f(robot, body, Q (N, nq), cutoff=None) -> (N, P)`` signed distances of
        ``body.pairs`` (with ``cutoff``: ``min(distance, cutoff)``); default the compiled
        :class:`elcaps.check.checker.Checker` (:func:`checker_distances`).
    fit_seconds : time spent fitting each model, reported in its ``seconds``.
    accept_disabled : collisions through switched-off pairs do not fail a fit (they are still counted).
    switched_off : run coal on the meshes of the pairs not in the active list (default True).
    exact : None, ``"hulls"`` or ``"meshes"``: also measure every fit with the exact tier
        (``Checker(robot, body, exact=exact).colliding_pairs``): its free rejection, the pairs
        responsible and its false negatives (a false negative of the tier fails the fit).

    Returns
    -------
    ValidationResult
    """
    samples = check_count("samples", samples, 1)
    distance_samples = check_count("distance_samples", distance_samples, 0)
    mesh_distance_samples = check_count("mesh_distance_samples", mesh_distance_samples, 0)
    if not models:
        raise InvalidValueError("models", "{}", "at least one BodyModel")
    distance_function = distance_function or checker_distances
    if exact is not None:
        from ..check.exact.tier import MODES as EXACT_MODES

        if not isinstance(exact, str) or exact not in EXACT_MODES:
            raise InvalidValueError("exact", exact, "None or one of " + ", ".join(EXACT_MODES))
    fit_seconds = dict(fit_seconds or {})
    names = list(models)
    pairs = [tuple(p) for p in models[names[0]].pairs]
    known = set(robot.links)
    for name in names:
        for link in [l for p in pairs for l in p] + models[name].links:
            if link not in known:
                raise UnknownLinkError(link, known)
    bodies = {name: models[name].with_pairs(pairs) for name in names}
    seconds: dict[str, float] = {}
    t_start = time.perf_counter()

    t0 = time.perf_counter()
    Q = robot.random_configurations(samples, seed)
    m_dist = min(distance_samples, samples)
    m_mesh = min(mesh_distance_samples, samples)
    oracle = MeshOracle(robot, pairs)
    with progress_bar(samples, "coal meshes: collisions", progress) as bar:
        mesh_hit = oracle.collisions(Q, bar.update)
    seconds["mesh_collisions"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    with progress_bar(m_dist, "coal hulls: distances", progress) as bar:
        hull_d = oracle.hull_distances(Q[:m_dist], bar.update)
    seconds["hull_distances"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    with progress_bar(m_mesh, "coal meshes: distances", progress) as bar:
        mesh_d = oracle.mesh_distances(Q[:m_mesh], bar.update)
    seconds["mesh_distances"] = time.perf_counter() - t0
    off_result, off_rest = None, np.zeros(samples, dtype=bool)
    if switched_off:
        t0 = time.perf_counter()
        off_result, off_rest = switched_off_collisions(robot, list(pairs), Q, progress=progress)
        seconds["switched_off_collisions"] = time.perf_counter() - t0

    fits: dict[str, FitValidation] = {}
    for name in names:
        body = bodies[name]
        t0 = time.perf_counter()
        if pairs:
            # exact distances where they are compared, the collision verdict only elsewhere
            m_full = max(m_dist, m_mesh)
            d = np.vstack([distance_function(robot, body, Q[:m_full]),
                           distance_function(robot, body, Q[m_full:], cutoff=VERDICT_CUTOFF)])
        else:
            d = np.zeros((samples, 0))
        t_check = time.perf_counter() - t0
        shape_hit = d <= 0.0
        counts = confusion(mesh_hit, shape_hit)
        config_counts = confusion(mesh_hit.any(axis=1)[:, None], shape_hit.any(axis=1)[:, None])[0]
        dh = d[:m_dist]
        apart = hull_d > 0.0
        hull_gaps = (dh - hull_d)[apart]
        violations = int(np.count_nonzero(dh > np.maximum(hull_d, 0.0) + ENCLOSURE_TOL))
        dm = d[:m_mesh]
        mesh_gaps = (dm - mesh_d)[mesh_d > 0.0]
        violations += int(np.count_nonzero(dm > mesh_d + ENCLOSURE_TOL))
        t0 = time.perf_counter()
        total, outside, links_outside, excess = vertex_enclosure(robot, body)
        t_enc = time.perf_counter() - t0
        secs = {"checker": t_check, "enclosure": t_enc}
        if name in fit_seconds:
            secs = {"fit": fit_seconds[name], **secs}
        n_free, n_rejected, rejecting = free_rejection_pairs(list(pairs), mesh_hit, shape_hit)
        tier: dict[str, Any] = {}
        if exact is not None:
            from ..check.checker import Checker
            from ..check.exact.tier import MESH_MARGIN

            t0 = time.perf_counter()
            exact_checker = Checker(robot, body, exact=exact) if pairs else None
            exact_hit = (exact_checker.colliding_pairs(Q) if exact_checker is not None
                         else np.zeros((samples, 0), dtype=bool))
            _, n_exact, exact_rows = free_rejection_pairs(list(pairs), mesh_hit, exact_hit)
            tier = {"exact": exact, "exact_counts": confusion(mesh_hit, exact_hit), "exact_free_rejected": n_exact,
                    "exact_free_rejection_pairs": exact_rows, "exact_seconds": time.perf_counter() - t0}
            missed = mesh_hit & ~exact_hit
            if exact == "hulls" and exact_checker is not None and missed.any():
                rows = np.flatnonzero(missed.any(axis=1))
                gap = exact_checker.exact_tier.distances(np.ascontiguousarray(Q[rows]), missed[rows])[missed[rows]]
                tier["exact_coal_tolerance"] = int(np.count_nonzero(gap < MESH_MARGIN))
        called_free = int(np.count_nonzero(off_rest & ~shape_hit.any(axis=1))) if shape_hit.shape[1] \
            else int(off_rest.sum())
        share = shape_hit.mean(axis=0) if samples else np.zeros(len(pairs))
        never = ~mesh_hit.any(axis=0) if samples else np.ones(len(pairs), dtype=bool)
        always = [{"pair": list(pairs[i]), "overlap": float(share[i])}
                  for i in np.argsort(-share, kind="stable") if share[i] >= 0.99 and never[i]]
        fits[name] = FitValidation(
            name=name, pairs=list(pairs), counts=counts, config_counts=config_counts,
            vertices_total=total, vertices_outside=outside, links_outside=links_outside,
            max_vertex_excess=excess, hull_gaps=hull_gaps, distance_violations=violations,
            mesh_gaps=mesh_gaps, seconds=secs, free_configs=n_free, free_rejected=n_rejected,
            free_rejection_pairs=rejecting, switched_off=off_result, switched_off_called_free=called_free,
            accept_disabled=bool(accept_disabled), always_overlapping=always, **tier,
        )
    seconds["fits"] = float(sum(sum(f.seconds.values()) for f in fits.values()))
    seconds["total"] = time.perf_counter() - t_start + sum(fit_seconds.values())
    return ValidationResult(
        robot=robot.name, samples=samples, seed=int(seed), distance_samples=m_dist,
        mesh_distance_samples=m_mesh, pairs=list(pairs), fits=fits,
        mesh_collision_rate=float(mesh_hit.mean()) if mesh_hit.size else 0.0, seconds=seconds,
        switched_off=off_result, accept_disabled=bool(accept_disabled),
    )


def validate(
    robot: Robot,
    body: BodyModel | None = None,
    samples: int = 5000,
    seed: int = 0,
    distance_samples: int = 500,
    mesh_distance_samples: int = 0,
    capsule: bool = True,
    progress: bool = False,
    accept_disabled: bool = False,
    exact: str | None = None,
) -> ValidationResult:
    """Validate a model of ``robot`` (fitted with ``shapes="auto"`` if None) against coal on the meshes.

    Parameters
    ----------
    robot : the robot.
    body : the model to validate (reported as ``"model"``), or None to fit one (``"auto"``).
    samples : N random configurations; collisions are compared on all of them.
    seed : seed of the configurations.
    distance_samples : how many configurations get distances against the meshes' convex hulls.
    mesh_distance_samples : how many get distances against the meshes themselves (slow).
    capsule : also validate the circular-capsule fit (``shapes="capsule"``, as ``"capsule"``)
        on the same configurations and the same pairs.
    progress : tqdm progress bars on stderr.
    accept_disabled : accept the collisions of switched-off pairs (e.g. the SRDF's choices): they
        are counted but do not fail the validation.
    exact : None, ``"hulls"`` or ``"meshes"``: also the free rejection with the exact tier
        (see :func:`validate_models`).

    Returns
    -------
    ValidationResult
        ``.passed`` is False if any fit has a false negative, a collision through a switched-off
        pair (by-design pairs aside, unless ``accept_disabled``) or a vertex outside its shapes.
    """
    from ..fitting import fit

    models: dict[str, BodyModel] = {}
    fit_seconds: dict[str, float] = {}
    if body is None:
        t0 = time.perf_counter()
        models["auto"] = fit(robot, shapes="auto")
        fit_seconds["auto"] = time.perf_counter() - t0
    elif isinstance(body, BodyModel):
        models["model"] = body
    else:
        raise InvalidValueError("body", type(body).__name__, "a BodyModel or None")
    if capsule:
        t0 = time.perf_counter()
        models["capsule"] = fit(robot, shapes="capsule")
        fit_seconds["capsule"] = time.perf_counter() - t0
    return validate_models(robot, models, samples=samples, seed=seed, distance_samples=distance_samples,
                           mesh_distance_samples=mesh_distance_samples, progress=progress,
                           fit_seconds=fit_seconds, accept_disabled=accept_disabled, exact=exact)


__all__ = [
    "ENCLOSURE_TOL",
    "VERDICT_CUTOFF",
    "FitValidation",
    "SwitchedOffPairs",
    "ValidationResult",
    "checker_distances",
    "confusion",
    "free_rejection_pairs",
    "switched_off_collisions",
    "validate",
    "validate_models",
    "vertex_enclosure",
]
