"""The validation engine, cut so that it runs on any slice of the configurations.

:func:`prepare` checks the arguments and builds what every slice needs (once per process);
:func:`measure` runs coal and the shapes on configurations ``start .. start + n − 1`` of the run
and returns counts that add, plus the distance gaps of its rows (to concatenate in row order);
:func:`merge_pieces` merges pieces in shard order and :func:`assemble` turns the merged pieces into
a :class:`ValidationResult`. The run's configurations are drawn shard by shard
(:meth:`elcaps.scale.shards.Shard.configurations`), in this process
(:func:`run_in_process`) or on Dask workers (:class:`elcaps.scale.ValidationJob`): the same shards,
so the same numbers whatever runs them.

Keys of a piece: ``samples``, ``mesh_hits``, ``time.<stage>`` (seconds), ``<fit>.<count>``,
``cat.<fit>.hull_gaps`` / ``cat.<fit>.mesh_gaps`` (concatenated, not added) and, with the
switched-off pairs, ``off.collisions`` and ``cat.off.patterns`` / ``cat.off.counts``.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._progress import check_count, progress_bar
from ..body import BodyModel
from ..errors import InvalidValueError, UnknownLinkError
from ..robot.mesh_oracle import MeshOracle
from ..robot.model import Robot
from .measures import (
    ENCLOSURE_TOL,
    VERDICT_CUTOFF,
    CheckerDistances,
    DistanceFunction,
    confusion,
    rejection_counts,
    rejection_rows,
    vertex_enclosure,
)
from .results import FitValidation, ValidationResult
from .switched_off import OffPlan, classify, off_patterns, off_plan

Piece = dict[str, np.ndarray]


@dataclass
class Setup:
    """What every slice of one validation needs (built by :func:`prepare`, once per process)."""

    robot: Robot
    bodies: dict[str, BodyModel]
    pairs: list[tuple[str, str]]
    samples: int
    seed: int
    m_dist: int
    m_mesh: int
    exact: str | None
    accept_disabled: bool
    off: OffPlan | None
    distance: dict[str, DistanceFunction]
    fit_seconds: dict[str, float]
    oracle: MeshOracle
    off_oracle: MeshOracle | None
    _exact_checkers: dict[str, Any] = field(default_factory=dict)
    _enclosure: dict[str, tuple[tuple[int, int, dict[str, int], float], float]] = field(default_factory=dict)

    @property
    def names(self) -> list[str]:
        return list(self.bodies)

    def exact_checker(self, name: str) -> Any:
        """``Checker(robot, body, exact=...)`` of fit ``name`` (None without pairs), built once."""
        if name not in self._exact_checkers:
            from ..check.checker import Checker

            self._exact_checkers[name] = Checker(self.robot, self.bodies[name], exact=self.exact) \
                if self.pairs else None
        return self._exact_checkers[name]

    def enclosure(self, name: str) -> tuple[tuple[int, int, dict[str, int], float], float]:
        """:func:`vertex_enclosure` of fit ``name`` and its seconds (per model, not per configuration)."""
        if name not in self._enclosure:
            t0 = time.perf_counter()
            found = vertex_enclosure(self.robot, self.bodies[name])
            self._enclosure[name] = (found, time.perf_counter() - t0)
        return self._enclosure[name]


def prepare(robot: Robot, models: Mapping[str, BodyModel], samples: int = 5000, seed: int = 0,
            distance_samples: int = 500, mesh_distance_samples: int = 0,
            distance_function: DistanceFunction | None = None, fit_seconds: Mapping[str, float] | None = None,
            accept_disabled: bool = False, switched_off: bool = True, exact: str | None = None) -> Setup:
    """Check the arguments of :func:`elcaps.validation.validate.validate_models` and build its :class:`Setup`."""
    samples = check_count("samples", samples, 1)
    distance_samples = check_count("distance_samples", distance_samples, 0)
    mesh_distance_samples = check_count("mesh_distance_samples", mesh_distance_samples, 0)
    if not models:
        raise InvalidValueError("models", "{}", "at least one BodyModel")
    if exact is not None:
        from ..check.exact.tier import MODES as EXACT_MODES

        if not isinstance(exact, str) or exact not in EXACT_MODES:
            raise InvalidValueError("exact", exact, "None or one of " + ", ".join(EXACT_MODES))
    names = list(models)
    pairs = [(str(p[0]), str(p[1])) for p in models[names[0]].pairs]
    known = set(robot.links)
    for name in names:
        for link in [l for p in pairs for l in p] + models[name].links:
            if link not in known:
                raise UnknownLinkError(link, known)
    bodies = {name: models[name].with_pairs(pairs) for name in names}
    distance = {name: distance_function if distance_function is not None
                else CheckerDistances(robot, bodies[name]) for name in names} if pairs else {}
    plan = off_plan(robot, list(pairs)) if switched_off else None
    return Setup(robot=robot, bodies=bodies, pairs=list(pairs), samples=samples, seed=int(seed),
                 m_dist=min(distance_samples, samples), m_mesh=min(mesh_distance_samples, samples), exact=exact,
                 accept_disabled=bool(accept_disabled), off=plan, distance=distance,
                 fit_seconds=dict(fit_seconds or {}), oracle=MeshOracle(robot, pairs),
                 off_oracle=MeshOracle(robot, plan.pairs) if plan is not None and plan.pairs else None)


def _timed(out: Piece, key: str, t0: float) -> None:
    out[key] = np.array([time.perf_counter() - t0])


def measure(s: Setup, Q: np.ndarray, start: int = 0, progress: bool = False) -> Piece:
    """The counts of configurations ``start .. start + len(Q) − 1`` of the run (``Q`` is (n, nq))."""
    n = len(Q)
    k_dist, k_mesh = (int(np.clip(m - start, 0, n)) for m in (s.m_dist, s.m_mesh))
    k_full = max(k_dist, k_mesh)
    out: Piece = {"samples": np.array([n], dtype=np.int64)}
    t0 = time.perf_counter()
    with progress_bar(n, "coal meshes: collisions", progress) as bar:
        mesh_hit = s.oracle.collisions(Q, bar.update)
    _timed(out, "time.mesh_collisions", t0)
    t0 = time.perf_counter()
    with progress_bar(k_dist, "coal hulls: distances", progress) as bar:
        hull_d = s.oracle.hull_distances(Q[:k_dist], bar.update)
    _timed(out, "time.hull_distances", t0)
    t0 = time.perf_counter()
    with progress_bar(k_mesh, "coal meshes: distances", progress) as bar:
        mesh_d = s.oracle.mesh_distances(Q[:k_mesh], bar.update)
    _timed(out, "time.mesh_distances", t0)
    out["mesh_hits"] = np.array([mesh_hit.sum()], dtype=np.int64)
    out["hull_intersect"] = (hull_d < 0.0).sum(axis=0).astype(np.int64).reshape(len(s.pairs))  # per pair
    shape_any = np.zeros((n, len(s.bodies)), dtype=bool)
    for f, (name, body) in enumerate(s.bodies.items()):
        t0 = time.perf_counter()
        if s.pairs:  # exact distances where they are compared, the collision verdict only elsewhere
            dist = s.distance[name]
            d = np.vstack([dist(s.robot, body, Q[:k_full]), dist(s.robot, body, Q[k_full:], cutoff=VERDICT_CUTOFF)])
        else:
            d = np.zeros((n, 0))
        _timed(out, f"{name}.time.checker", t0)
        shape_hit = d <= 0.0
        shape_any[:, f] = shape_hit.any(axis=1)
        out[f"{name}.counts"] = confusion(mesh_hit, shape_hit)
        out[f"{name}.config_counts"] = confusion(np.asarray(mesh_hit.any(axis=1))[:, None], shape_any[:, f:f + 1])[0]
        out[f"{name}.shape_hits"] = shape_hit.sum(axis=0).astype(np.int64)
        dh, dm = d[:k_dist], d[:k_mesh]
        out[f"cat.{name}.hull_gaps"] = (dh - hull_d)[hull_d > 0.0]
        out[f"cat.{name}.mesh_gaps"] = (dm - mesh_d)[mesh_d > 0.0]
        # a cover="mesh" model's shapes contain the meshes, not their hulls: only the mesh distance bounds them
        violations = (np.count_nonzero(dh > np.maximum(hull_d, 0.0) + ENCLOSURE_TOL) if body.cover == "hull" else 0) \
            + np.count_nonzero(dm > mesh_d + ENCLOSURE_TOL)
        out[f"{name}.violations"] = np.array([violations], dtype=np.int64)
        free, rejected, jointly, alone = rejection_counts(mesh_hit, shape_hit)
        out[f"{name}.free"] = np.array([free, rejected], dtype=np.int64)
        out[f"{name}.jointly"], out[f"{name}.alone"] = jointly, alone
        if s.exact is not None:
            out.update(_measure_exact(s, name, Q, mesh_hit))
    if s.off is not None:
        t0 = time.perf_counter()
        if s.off_oracle is not None and n:
            with progress_bar(n, "coal meshes: switched-off pairs", progress) as bar:
                hit = s.off_oracle.collisions(Q, bar.update)
        else:
            hit = np.zeros((n, len(s.off.pairs)), dtype=bool)
        out["off.collisions"], out["cat.off.patterns"], out["cat.off.counts"] = \
            off_patterns(s.off, hit, s.samples, shape_any)
        _timed(out, "time.switched_off_collisions", t0)
    return out


def _measure_exact(s: Setup, name: str, Q: np.ndarray, mesh_hit: np.ndarray) -> Piece:
    """Fit ``name`` with the exact tier: confusion counts, free rejection, coal's tolerance cases."""
    from ..check.exact.tier import MESH_MARGIN

    t0 = time.perf_counter()
    checker = s.exact_checker(name)
    exact_hit = checker.colliding_pairs(Q) if checker is not None and len(Q) \
        else np.zeros((len(Q), len(s.pairs)), dtype=bool)
    _, rejected, jointly, alone = rejection_counts(mesh_hit, exact_hit)
    missed = mesh_hit & ~exact_hit
    tolerance = 0
    if s.exact == "hulls" and checker is not None and missed.any():
        rows = np.flatnonzero(missed.any(axis=1))
        gap = checker.exact_tier.distances(np.ascontiguousarray(Q[rows]), missed[rows])[missed[rows]]
        tolerance = int(np.count_nonzero(gap < MESH_MARGIN))
    return {f"{name}.exact.counts": confusion(mesh_hit, exact_hit),
            f"{name}.exact.free": np.array([rejected, tolerance], dtype=np.int64),
            f"{name}.exact.jointly": jointly, f"{name}.exact.alone": alone,
            f"{name}.time.exact": np.array([time.perf_counter() - t0])}


def merge_pieces(pieces: list[Piece]) -> Piece:
    """Merge pieces given in shard order: ``cat.*`` arrays are concatenated (in that order), the rest add."""
    merged: Piece = {}
    for piece in pieces:
        for key, value in piece.items():
            if key not in merged:
                merged[key] = np.array(value, copy=True)
            elif key.startswith("cat."):
                merged[key] = np.concatenate([merged[key], value])
            else:
                merged[key] = merged[key] + value
    return merged


def run_in_process(s: Setup, shard_size: int, progress: bool = False,
                   configurations: np.ndarray | None = None) -> ValidationResult:
    """Every shard of the run of ``s`` in this process, in index order, merged and assembled; or, with
    ``configurations`` ((samples, nq), checked), those configurations in slices of ``shard_size``."""
    from ..scale.shards import make_shards

    t_start = time.perf_counter()
    shards = make_shards(s.samples, shard_size, s.seed)
    pieces = []
    with progress_bar(s.samples, "validation (coal on the meshes, the shapes)", progress, unit="cfg") as bar:
        for shard in shards:
            Q = shard.configurations(s.robot) if configurations is None \
                else configurations[shard.start:shard.start + shard.size]
            pieces.append(measure(s, Q, shard.start))
            bar.update(shard.size)
    return assemble(s, merge_pieces(pieces), elapsed=time.perf_counter() - t_start,
                    shard_size=shard_size if configurations is None else None)


def _seconds(merged: Piece, key: str) -> float:
    return float(merged[key][0]) if key in merged else 0.0


def assemble(s: Setup, merged: Piece, elapsed: float = 0.0, shard_size: int | None = None) -> ValidationResult:
    """The :class:`ValidationResult` of the merged pieces of every configuration of the run.

    ``elapsed``: wall time of the measurements (``seconds["total"]`` adds the fits' and the enclosure's);
    ``shard_size``: the run's configurations per shard (reported with the result).
    """
    samples = int(merged["samples"][0])
    if samples != s.samples:
        raise InvalidValueError("merged samples", samples, f"the run's {s.samples} configurations")
    off_result, called_free = None, np.zeros(len(s.bodies), dtype=np.int64)
    if s.off is not None:
        off_result, called_free = classify(s.off, merged["off.collisions"], merged["cat.off.patterns"],
                                           merged["cat.off.counts"], samples, len(s.bodies))
    seconds = {k: _seconds(merged, f"time.{k}") for k in ("mesh_collisions", "hull_distances", "mesh_distances")}
    if s.off is not None:
        seconds["switched_off_collisions"] = _seconds(merged, "time.switched_off_collisions")
    never = ~(merged[f"{s.names[0]}.counts"][:, [0, 2]].sum(axis=1) > 0) if s.pairs \
        else np.ones(0, dtype=bool)
    fits: dict[str, FitValidation] = {}
    t_enclosure = 0.0
    for f, name in enumerate(s.names):
        (total, outside, links_outside, excess), t_enc = s.enclosure(name)
        t_enclosure += t_enc
        secs = {"checker": _seconds(merged, f"{name}.time.checker"), "enclosure": t_enc}
        if name in s.fit_seconds:
            secs = {"fit": s.fit_seconds[name], **secs}
        share = merged[f"{name}.shape_hits"] / samples
        # with the share of the hull-distance configurations in which the pair's convex hulls intersect:
        # where that is all of them, no shapes containing the hulls (nor exact="hulls") can keep it apart
        counted = merged.get("hull_intersect")  # (absent from the pieces of a checkpoint written before it)
        hulls = counted / s.m_dist if s.m_dist and counted is not None else np.full(len(s.pairs), np.nan)
        always = [{"pair": list(s.pairs[i]), "overlap": float(share[i]),
                   "hulls_intersect": None if np.isnan(hulls[i]) else float(hulls[i])}
                  for i in np.argsort(-share, kind="stable") if share[i] >= 0.99 and never[i]]
        free, rejected = (int(v) for v in merged[f"{name}.free"])
        tier: dict[str, Any] = {}
        if s.exact is not None:
            n_exact, tolerance = (int(v) for v in merged[f"{name}.exact.free"])
            tier = {"exact": s.exact, "exact_counts": merged[f"{name}.exact.counts"], "exact_free_rejected": n_exact,
                    "exact_free_rejection_pairs": rejection_rows(s.pairs, merged[f"{name}.exact.jointly"],
                                                                 merged[f"{name}.exact.alone"]),
                    "exact_seconds": _seconds(merged, f"{name}.time.exact"), "exact_coal_tolerance": tolerance}
        fits[name] = FitValidation(
            name=name, pairs=list(s.pairs), counts=merged[f"{name}.counts"],
            config_counts=merged[f"{name}.config_counts"], vertices_total=total, vertices_outside=outside,
            links_outside=links_outside, max_vertex_excess=excess, hull_gaps=merged[f"cat.{name}.hull_gaps"],
            distance_violations=int(merged[f"{name}.violations"][0]), mesh_gaps=merged[f"cat.{name}.mesh_gaps"],
            seconds=secs, free_configs=free, free_rejected=rejected,
            free_rejection_pairs=rejection_rows(s.pairs, merged[f"{name}.jointly"], merged[f"{name}.alone"]),
            switched_off=off_result, switched_off_called_free=int(called_free[f]),
            accept_disabled=s.accept_disabled, always_overlapping=always, **tier)
    seconds["fits"] = float(sum(sum(f.seconds.values()) for f in fits.values()))
    seconds["total"] = elapsed + t_enclosure + sum(s.fit_seconds.values())
    n_pair_samples = samples * len(s.pairs)
    return ValidationResult(
        robot=s.robot.name, samples=samples, seed=s.seed, distance_samples=s.m_dist,
        mesh_distance_samples=s.m_mesh, pairs=list(s.pairs), fits=fits,
        mesh_collision_rate=int(merged["mesh_hits"][0]) / n_pair_samples if n_pair_samples else 0.0,
        seconds=seconds, switched_off=off_result, accept_disabled=s.accept_disabled,
        shard_size=None if shard_size is None else int(shard_size))


__all__ = ["Piece", "Setup", "assemble", "measure", "merge_pieces", "prepare", "run_in_process"]
