"""The arm-workspace study's results: per body model (:class:`BodyWorkspace`) and for all models
(:class:`WorkspaceResult`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

_OFFSET = 1 << 20  # grid-index offset for packing (ix, iy, iz) into one int64


def _pack(cells: np.ndarray) -> np.ndarray:
    c = np.asarray(cells, dtype=np.int64) + _OFFSET
    return (c[:, 0] << 42) | (c[:, 1] << 21) | c[:, 2]


def _unpack(keys: np.ndarray) -> np.ndarray:
    keys = np.asarray(keys, dtype=np.int64)
    mask = (1 << 21) - 1
    return np.column_stack([(keys >> 42) & mask, (keys >> 21) & mask, keys & mask]) - _OFFSET



# -- results ---------------------------------------------------------------------------------
@dataclass
class BodyWorkspace:
    """The workspace of one body model.

    Attributes
    ----------
    pairs : list of (link_a, link_b) checked (those that involve a moving link).
    free : (N,) bool, per configuration of the grid (C-order over the joints), True = no collision.
    points : (K, 3) int64 grid indices of the feasible wrist points (position ≈ index · grid).
    elbow_points : (E, 3) int64 grid indices of the feasible elbow points (empty without an elbow).
    """

    pairs: list[tuple[str, str]]
    free: np.ndarray
    points: np.ndarray
    elbow_points: np.ndarray

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def n_free(self) -> int:
        return int(self.free.sum())


@dataclass
class WorkspaceResult:
    """The workspace of an arm for one or more body models.

    Attributes
    ----------
    robot : str
    joints : list of joint names, in grid order (the first varies slowest).
    tip, elbow : frame names (elbow may be None).
    step_deg : grid step in degrees.
    values : per joint, the (n_j,) grid of joint values in radians.
    grid : cell size in metres.
    all_points : (K, 3) grid indices reached by the wrist ignoring collisions.
    bodies : name -> :class:`BodyWorkspace`.
    """

    robot: str
    joints: list[str]
    tip: str
    elbow: str | None
    step_deg: float
    values: list[np.ndarray]
    grid: float
    all_points: np.ndarray
    bodies: dict[str, BodyWorkspace]
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def n_configurations(self) -> int:
        return int(np.prod([len(v) for v in self.values]))

    def points(self) -> dict[str, int]:
        """Number of feasible wrist grid points per body model."""
        return {k: v.n_points for k, v in self.bodies.items()}

    def reduction_percent(self, reference: str = "elliptical", other: str = "circular") -> float | None:
        """How many fewer feasible points ``other`` has than ``reference``, in percent."""
        if reference not in self.bodies or other not in self.bodies:
            return None
        ref, oth = self.bodies[reference].n_points, self.bodies[other].n_points
        return 100.0 * (ref - oth) / ref if ref else None

    def difference(self, reference: str = "elliptical", other: str = "circular") -> tuple[np.ndarray, np.ndarray]:
        """Grid points feasible with ``reference`` only, and with ``other`` only: (K1, 3), (K2, 3)."""
        a, b = self.bodies[reference].points, self.bodies[other].points
        ka, kb = _pack(a), _pack(b)
        return a[~np.isin(ka, kb)], b[~np.isin(kb, ka)]

    def summary(self) -> dict[str, Any]:
        """The JSON summary (keys of DESIGN.md's ``workspace`` row and more)."""
        out: dict[str, Any] = {
            "robot": self.robot, "joints": self.joints, "tip": self.tip, "elbow": self.elbow,
            "step_deg": self.step_deg, "grid_m": self.grid, "configurations": self.n_configurations,
            "points": self.points(), "reduction_percent": self.reduction_percent(),
            "points_without_collision_check": len(self.all_points),
            "free_configurations": {k: v.n_free for k, v in self.bodies.items()},
            "elbow_points": {k: len(v.elbow_points) for k, v in self.bodies.items()},
            "pairs": {k: [list(p) for p in v.pairs] for k, v in self.bodies.items()},
            "seconds": dict(self.timings),
        }
        if "elliptical" in self.bodies and "circular" in self.bodies:
            only_e, only_c = self.difference()
            out["only_elliptical"] = len(only_e)
            out["only_circular"] = len(only_c)
        return out
