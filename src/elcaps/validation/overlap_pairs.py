"""Pairs whose shapes overlap in (nearly) every configuration while their meshes never collide.

Such a pair makes the shapes reject every free configuration by itself (free rejection 100 %),
whatever the rest of the model does. :func:`elcaps.fitting.swept.swept_separators` removes
the ones that one or two joints move relative to each other; this names the ones that remain.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InvalidValueError

ALWAYS = 0.99  # fraction of the configurations regarded as "every"


def always_overlapping_pairs(robot: Any, body: Any, Q: np.ndarray, mesh_hits: np.ndarray,
                             fraction: float = ALWAYS,
                             shape_hits: np.ndarray | None = None) -> list[dict[str, Any]]:
    """The active pairs of ``body`` whose shapes overlap in at least ``fraction`` of ``Q`` and
    whose meshes collide in none of them.

    Parameters
    ----------
    robot : the robot.
    body : the model; its ``pairs`` (P) are the columns of ``mesh_hits``.
    Q : (N, nq) configurations.
    mesh_hits : (N, P) bool, the meshes colliding per configuration and pair (coal).
    fraction : the least share of ``Q`` in which the shapes must overlap (default 0.99).
    shape_hits : (N, P) bool, the shapes' verdicts if already known (else computed with the
        compiled checker).

    Returns
    -------
    list of dict
        ``{"pair": [a, b], "overlap": share of Q the shapes overlap in}``, most overlapping first.

    Raises
    ------
    InvalidValueError : ``mesh_hits`` or ``shape_hits`` not of shape (N, P), ``fraction`` not in (0, 1].
    """
    pairs = [tuple(p) for p in body.pairs]
    Q = np.asarray(Q, dtype=np.float64)
    mesh = np.asarray(mesh_hits, dtype=bool)
    expected = (len(Q), len(pairs))
    if mesh.shape != expected:
        raise InvalidValueError("mesh_hits", mesh.shape, f"a bool array of shape {expected} (configurations, pairs)")
    if not (isinstance(fraction, (int, float)) and 0.0 < float(fraction) <= 1.0):
        raise InvalidValueError("fraction", fraction, "a number in (0, 1]")
    if len(Q) == 0 or not pairs:
        return []
    if shape_hits is None:
        from .validate import checker_distances

        shape_hits = checker_distances(robot, body, Q, cutoff=1e-3) <= 0.0
    shape = np.asarray(shape_hits, dtype=bool)
    if shape.shape != expected:
        raise InvalidValueError("shape_hits", shape.shape, f"a bool array of shape {expected} (configurations, pairs)")
    share = shape.mean(axis=0)
    never = ~np.asarray(mesh.any(axis=0))
    rows = [{"pair": list(pairs[k]), "overlap": float(share[k])}
            for k in np.argsort(-share, kind="stable") if never[k] and share[k] >= fraction]
    return rows
