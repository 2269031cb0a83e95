"""The jobs a sharded run can do: validation counts against coal on the meshes (pair sampling:
:mod:`elcaps.scale.pair_job`; the workspace grid: :mod:`elcaps.paper.workspace_job`).

A job is a small, picklable description (robot name or URDF path, model file, options). Workers
receive the description, never a robot: :func:`context` builds the robot, the checker and the mesh
oracle once per process (a module-level cache keyed by :attr:`key`) and every later shard of the
same job on that process reuses them.

Every shard returns a dict of integer arrays (counts and fixed-bin histograms); merging adds them
key by key, so the merged result does not depend on how the shards were spread or in which order
they finished, and percentiles are read from the merged histogram, never averaged.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ..errors import InvalidValueError
from .shards import Shard

ShardResult = dict[str, np.ndarray]

#: Tolerance (metres) above which ``shape distance > hull distance`` counts as a violation (as in validate).
GAP_TOL = 1e-9

_CONTEXTS: dict[tuple, Any] = {}


class Job(Protocol):
    """What the runner needs of a job. A job may also have ``shard_size`` (its default shard size) and
    ``merge(results)`` (the shard results in index order -> merged; default :func:`merge`, adding)."""

    @property
    def key(self) -> tuple: ...

    def describe(self) -> dict[str, Any]: ...

    def build(self) -> Any: ...

    def run_shard(self, shard: Shard) -> ShardResult: ...

    def report(self, merged: ShardResult) -> dict[str, Any]: ...


def context(job: Job) -> Any:
    """``job.build()``, built once per process and job (keyed by ``job.key``)."""
    ctx = _CONTEXTS.get(job.key)
    if ctx is None:
        ctx = _CONTEXTS[job.key] = job.build()
    return ctx


def merge(results: Iterable[ShardResult]) -> ShardResult:
    """Add shard results key by key (integer counts and histograms)."""
    merged: ShardResult = {}
    for result in results:
        for name, value in result.items():
            merged[name] = merged[name] + value if name in merged else np.array(value, copy=True)
    return merged


def histogram_percentile(counts: np.ndarray, low: float, width: float, q: float) -> float:
    """The ``q``-th percentile (0–100) of values binned as ``counts``.

    ``counts`` is (B + 2,): an underflow bin (values < ``low``), B bins of ``width`` from ``low``, an
    overflow bin. Linear within a bin; the underflow and overflow bins answer their edge. NaN if empty.
    """
    total = int(counts.sum())
    if total == 0:
        return float("nan")
    target = q / 100.0 * total
    cumulative = np.cumsum(counts)
    k = int(np.searchsorted(cumulative, target, side="left"))
    n_bins = len(counts) - 2
    if k == 0:
        return low
    if k == n_bins + 1:
        return low + n_bins * width
    before = cumulative[k - 1]
    inside = (target - before) / counts[k] if counts[k] else 0.0
    return low + (k - 1 + float(inside)) * width


def _bin(values: np.ndarray, low: float, width: float, n_bins: int) -> np.ndarray:
    index = np.floor((values - low) / width).astype(np.int64) + 1
    return np.bincount(np.clip(index, 0, n_bins + 1), minlength=n_bins + 2).astype(np.int64)


def _model_path(robot: str, model: str | None) -> str | None:
    if model is not None:
        return str(Path(model).resolve())
    from ..robot.files import SHIPPED_MODELS, shipped_model_path

    return str(shipped_model_path(robot)) if robot in SHIPPED_MODELS else None


@dataclass(frozen=True)
class _Context:
    robot: Any
    checker: Any
    oracle: Any


@dataclass(frozen=True)
class ValidationJob:
    """Validation counts of a body model against coal on the robot's meshes.

    Parameters
    ----------
    robot : a known robot name or a URDF path (what ``elcaps.load_robot`` takes).
    model : a model file (``BodyModel.load``); None: the shipped model of a known robot, else ``elcaps.fit``.
    distances : also compare shape distances with coal's hull distances (the gap histogram).
    gap_range, gap_bin : the gap histogram covers ``[-gap_range, 0]`` metres in bins of ``gap_bin``
        (plus an underflow and an overflow bin); percentiles are read from it, to ``gap_bin``.
    name : the fit's name in the report.
    """

    robot: str
    model: str | None = None
    distances: bool = True
    gap_range: float = 0.25
    gap_bin: float = 1e-4
    name: str = "model"

    def __post_init__(self) -> None:
        if not isinstance(self.robot, str) or not self.robot:
            raise InvalidValueError("robot", self.robot, "a known robot name or a URDF path")
        if not self.gap_range > 0 or not self.gap_bin > 0 or self.gap_bin > self.gap_range:
            raise InvalidValueError("gap_bin", self.gap_bin, f"a bin width in (0, gap_range={self.gap_range}]")
        object.__setattr__(self, "model", _model_path(self.robot, self.model))

    @property
    def key(self) -> tuple:
        return ("validation", self.robot, self.model, self.distances, self.gap_range, self.gap_bin, self.name)

    @property
    def n_bins(self) -> int:
        return round(self.gap_range / self.gap_bin)

    def describe(self) -> dict[str, Any]:
        return {"job": "validation", "robot": self.robot, "model": self.model, "distances": self.distances,
                "gap_range": self.gap_range, "gap_bin": self.gap_bin, "name": self.name}

    def build(self) -> _Context:
        import elcaps
        from elcaps.robot.mesh_oracle import MeshOracle

        robot = elcaps.load_robot(self.robot)
        body = elcaps.BodyModel.load(self.model) if self.model is not None else elcaps.fit(robot)
        checker = elcaps.Checker(robot, body)
        return _Context(robot, checker, MeshOracle(robot, checker.pairs))

    def run_shard(self, shard: Shard) -> ShardResult:
        """Counts of one shard: per pair (P, 4) FN/FP/TP/TN, per configuration, free rejection, gaps."""
        ctx = context(self)
        Q = ctx.robot.random_configurations(shard.size, seed=shard.seed)
        mesh = ctx.oracle.collisions(Q)
        shape_d = ctx.checker.distances(Q).reshape(len(Q), -1)
        shape = shape_d <= 0
        counts = np.stack([(mesh & ~shape).sum(0), (~mesh & shape).sum(0), (mesh & shape).sum(0),
                           (~mesh & ~shape).sum(0)], axis=1).astype(np.int64)
        m_cfg, s_cfg = mesh.any(1), shape.any(1)
        config_counts = np.array([(m_cfg & ~s_cfg).sum(), (~m_cfg & s_cfg).sum(), (m_cfg & s_cfg).sum(),
                                  (~m_cfg & ~s_cfg).sum()], dtype=np.int64)
        free = ~m_cfg
        rejecting = shape[free]
        alone = rejecting & (rejecting.sum(1, keepdims=True) == 1)
        out: ShardResult = {
            "samples": np.array([len(Q)], dtype=np.int64),
            "counts": counts,
            "config_counts": config_counts,
            "free_configs": np.array([free.sum()], dtype=np.int64),
            "free_rejected": np.array([s_cfg[free].sum()], dtype=np.int64),
            "rejection_jointly": rejecting.sum(0).astype(np.int64),
            "rejection_alone": alone.sum(0).astype(np.int64),
        }
        if self.distances:
            hull = ctx.oracle.hull_distances(Q)
            apart = hull > 0
            gaps = (shape_d - hull)[apart]
            out["gap_hist"] = _bin(gaps, -self.gap_range, self.gap_bin, self.n_bins)
            out["distance_violations"] = np.array([(gaps > GAP_TOL).sum()], dtype=np.int64)
        return out

    def report(self, merged: ShardResult) -> dict[str, Any]:
        """The merged counts as the ``fits`` entry of ``elcaps validate --json`` (those keys it can fill)."""
        pairs = [list(p) for p in context(self).checker.pairs]
        counts = merged["counts"]
        fn, fp, tp, tn = (int(v) for v in counts.sum(0))
        free, rejected = int(merged["free_configs"][0]), int(merged["free_rejected"][0])
        order = np.argsort(-merged["rejection_jointly"], kind="stable")
        fit: dict[str, Any] = {
            "false_negatives": fn, "false_positives": fp, "true_positives": tp, "true_negatives": tn,
            "false_positive_rate": fp / (fp + tn) if fp + tn else None,
            "free_configurations": free, "free_rejected": rejected,
            "free_rejection": rejected / free if free else None,
            "free_rejection_pairs": [{"pair": pairs[k], "jointly": int(merged["rejection_jointly"][k]),
                                      "alone": int(merged["rejection_alone"][k])}
                                     for k in order if merged["rejection_jointly"][k]],
            "configurations": dict(zip(("false_negatives", "false_positives", "true_positives", "true_negatives"),
                                       (int(v) for v in merged["config_counts"]), strict=True)),
            "per_pair": [{"pair": pairs[k], "false_negatives": int(c[0]), "false_positives": int(c[1]),
                          "true_positives": int(c[2]), "true_negatives": int(c[3])}
                         for k, c in enumerate(counts) if c[0] or c[1] or c[2]],
        }
        if "gap_hist" in merged:
            hist = merged["gap_hist"]
            low = -self.gap_range
            fit.update({
                "gap_median": histogram_percentile(hist, low, self.gap_bin, 50),
                "gap_p95": histogram_percentile(hist, low, self.gap_bin, 95),
                "gap_samples": int(hist.sum()), "gap_below_range": int(hist[0]), "gap_bin": self.gap_bin,
                "distance_violations": int(merged["distance_violations"][0]),
            })
        return {"robot": self.robot, "model": self.model, "samples": int(merged["samples"][0]),
                "fits": {self.name: fit}}


__all__ = ["GAP_TOL", "Job", "ShardResult", "ValidationJob", "context", "histogram_percentile",
           "merge"]
