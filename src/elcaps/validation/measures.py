"""The pieces a validation is made of: confusion counts, free rejection, vertex enclosure, checker distances."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..body import BodyModel
from ..robot.model import Robot

#: Tolerance (metres) of the enclosure checks: vertex inside shape, shape distance ≤ hull distance.
ENCLOSURE_TOL = 1e-9

#: Cutoff (metres) of the checker on configurations that only need the collision verdict: pairs
#: whose outer bounds are farther apart are not computed, and ``min(d, cutoff) ≤ 0`` iff ``d ≤ 0``.
VERDICT_CUTOFF = 1e-4

#: How many pairs a free-rejection table lists.
TOP_PAIRS = 10

DistanceFunction = Callable[..., np.ndarray]


def confusion(mesh: np.ndarray, shapes: np.ndarray) -> np.ndarray:
    """Per-column counts of (FN, FP, TP, TN) for boolean verdicts (N, P) -> (P, 4) int."""
    mesh = np.asarray(mesh, dtype=bool)
    shapes = np.asarray(shapes, dtype=bool)
    return np.stack([
        (mesh & ~shapes).sum(axis=0), (~mesh & shapes).sum(axis=0),
        (mesh & shapes).sum(axis=0), (~mesh & ~shapes).sum(axis=0),
    ], axis=1).astype(np.int64)


def rejection_counts(mesh_hit: np.ndarray, shape_hit: np.ndarray) -> tuple[int, int, np.ndarray, np.ndarray]:
    """Free rejection as counts that add over configurations.

    Parameters
    ----------
    mesh_hit, shape_hit : (N, P) bool, meshes / shapes colliding per configuration and pair.

    Returns
    -------
    (free, rejected, jointly (P,) int64, alone (P,) int64)
        Configurations free on the meshes, how many of them the shapes call colliding, and per
        pair the free configurations its shapes reject (with or without others) and alone.
    """
    free = ~mesh_hit.any(axis=1) if mesh_hit.shape[1] else np.ones(len(mesh_hit), dtype=bool)
    rej = shape_hit[free]
    rejected = rej.any(axis=1) if rej.shape[1] else np.zeros(len(rej), dtype=bool)
    jointly = rej.sum(axis=0).astype(np.int64)
    alone = rej[rej.sum(axis=1) == 1].sum(axis=0).astype(np.int64)
    return int(free.sum()), int(rejected.sum()), jointly, alone


def rejection_rows(pairs: list[tuple[str, str]], jointly: np.ndarray, alone: np.ndarray,
                   top: int = TOP_PAIRS) -> list[dict[str, Any]]:
    """The ``top`` pairs rejecting most free configurations: ``pair``, ``jointly``, ``alone`` (most first)."""
    order = [int(i) for i in np.lexsort((-alone, -jointly)) if jointly[i] > 0][:top]
    return [{"pair": list(pairs[i]), "jointly": int(jointly[i]), "alone": int(alone[i])} for i in order]


def free_rejection_pairs(pairs: list[tuple[str, str]], mesh_hit: np.ndarray, shape_hit: np.ndarray,
                         top: int = TOP_PAIRS) -> tuple[int, int, list[dict[str, Any]]]:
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
    free, rejected, jointly, alone = rejection_counts(mesh_hit, shape_hit)
    return free, rejected, rejection_rows(pairs, jointly, alone, top)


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


class CheckerDistances:
    """Signed distances of ``body.pairs`` (in that order) with one compiled checker, built once.

    ``self(robot, body, Q (N, nq), cutoff=None) -> (N, P)``: the :data:`DistanceFunction` interface;
    ``robot`` and ``body`` must be the ones given at construction.
    """

    def __init__(self, robot: Robot, body: BodyModel) -> None:
        from ..check.checker import Checker

        self.robot, self.body = robot, body
        self.checker = Checker(robot, body)
        column = {tuple(p): k for k, p in enumerate(self.checker.pairs)}
        self.columns = np.array([column[tuple(p)] for p in body.pairs], dtype=np.int64)

    def __call__(self, robot: Robot, body: BodyModel, Q: np.ndarray, cutoff: float | None = None) -> np.ndarray:
        if len(Q) == 0:
            return np.zeros((0, len(self.body.pairs)))
        d = np.asarray(self.checker.distances(Q, cutoff=cutoff), dtype=np.float64).reshape(len(Q), -1)
        return d[:, self.columns]


def checker_distances(robot: Robot, body: BodyModel, Q: np.ndarray, cutoff: float | None = None) -> np.ndarray:
    """Signed distances of ``body.pairs`` with the compiled checker, (N, nq) -> (N, P).

    With ``cutoff`` the values are ``min(distance, cutoff)`` (the checker skips far pairs).
    """
    if len(Q) == 0:
        return np.zeros((0, len(body.pairs)))
    return CheckerDistances(robot, body)(robot, body, Q, cutoff)


__all__ = ["ENCLOSURE_TOL", "TOP_PAIRS", "VERDICT_CUTOFF", "CheckerDistances", "DistanceFunction",
           "checker_distances", "confusion", "free_rejection_pairs", "rejection_counts", "rejection_rows",
           "vertex_enclosure"]
