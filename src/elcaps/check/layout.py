"""The data layout of the checker's compiled kernels: named tuples and named slots.

Everything the kernels of :mod:`elcaps.check.kernels` read is named here once. The tuples are
``typing.NamedTuple`` s, which numba passes and builds at no cost (a field is read by name, fixed at
compile time); the slot indices are module-level ints, which numba treats as compile-time constants.

- :class:`KinArrays` the compiled kinematics (:class:`elcaps.robot.kinematics.Kinematics`' arrays);
- :class:`Shapes` per shape (S shapes), with the world segments' slots ``SEG_*``;
- :class:`ShapePairs` per shape pair (K pairs, round pairs first), with the rows ``STATIC_*`` of
  what does not move with the configuration;
- :class:`Rows` the round pairs grouped by rows (:func:`elcaps.check.kernels.plan_rows`);
- :class:`FirstPoses` what ``in_collision`` poses before its first tests;
- :class:`Scratch` the per-thread work arrays of one configuration.

The packed shape params (16,) have their own slots, ``P_*`` in :mod:`elcaps.geometry.shapes`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# Slots of a shape's segment ``Shapes.segment[s]`` (joint frame) and of the world columns
# ``Scratch.seg[:, s]``: ``[p0 (3), p1 - p0 (3), r_outer, r_inner, |d|², 1/|d|² (0: a point)]``.
SEG_P0 = 0  # first end point: SEG_P0 .. SEG_P0 + 2
SEG_D = 3  # axis vector p1 - p0: SEG_D .. SEG_D + 2
SEG_R_OUTER = 6  # radius of the outer capsule, max(a, b, c): it contains the shape
SEG_R_INNER = 7  # radius of the inner capsule, min(a, b, c): contained in the shape
SEG_LEN2 = 8  # |d|²
SEG_INV_LEN2 = 9  # 1/|d|² (segment.inverse_len2: 0 for a point)
SEG_SIZE = 10
SEG_MOVING = 6  # slots SEG_P0 .. SEG_MOVING - 1 move with the configuration, the others do not

# Rows of ``ShapePairs.static (6, K)``.
STATIC_R_OUTER = 0  # r_outer(a) + r_outer(b)
STATIC_LEN2_A, STATIC_LEN2_B = 1, 2  # |d_a|², |d_b|²
STATIC_INV_A, STATIC_INV_B = 3, 4  # 1/|d_a|², 1/|d_b|²
STATIC_BALLS = 5  # the sum of both shapes' bounding-ball radii (|d|/2 + r_outer each), grown by 1e-12 relative
STATIC_SIZE = 6

# Rows of ``Scratch.gather (9, K)``: p_a - p_b (3), d_a (3), d_b (3).
GATHER_R, GATHER_DA, GATHER_DB = 0, 3, 6
GATHER_SIZE = 9


class KinArrays(NamedTuple):
    """The compiled kinematics, J joints (parents before children)."""

    parent: np.ndarray  # (J,) int64, -1 for the universe
    code: np.ndarray  # (J,) int64 joint type code
    idx_q: np.ndarray  # (J,) int64 first configuration index
    placement: np.ndarray  # (J, 12) float64 [R row-major, t] in the parent joint's frame
    axis: np.ndarray  # (J, 3) float64


class Shapes(NamedTuple):
    """Per shape, S shapes in the order of ``body.shapes``."""

    joint: np.ndarray  # (S,) int64 compiled joint index (-1: fixed to the world)
    kind: np.ndarray  # (S,) int64 kind code (geometry.shapes.SPHERE ...)
    local: np.ndarray  # (S, 16) float64 packed params (P_* slots) in the joint frame
    segment: np.ndarray  # (S, SEG_SIZE) float64 axis segment and radii (SEG_* slots) in the joint frame
    need_world: np.ndarray  # (S,) bool: a general pair (or the paper's test) reads the full world params


class ShapePairs(NamedTuple):
    """Per shape pair, K pairs: the round ones (sphere / capsule both) first, then the general ones."""

    a: np.ndarray  # (K,) int64 shape index
    b: np.ndarray  # (K,) int64 shape index
    pair: np.ndarray  # (K,) int64 link pair index (into Checker.pairs)
    static: np.ndarray  # (STATIC_SIZE, K) float64 (STATIC_* rows)


class Rows(NamedTuple):
    """The round pairs by rows (G rows): pairs (a[g], b0[g] + j), j < length[g]; uint64."""

    a: np.ndarray  # (G,)
    b0: np.ndarray  # (G,)
    length: np.ndarray  # (G,) a multiple of kernels.ROW_PAD
    offset: np.ndarray  # (G,) start of the row in the row buffer
    pair_slot: np.ndarray  # (n_round,) position of round pair k in the row buffer


class FirstPoses(NamedTuple):
    """What ``in_collision`` poses before its first pairs' tests (bool), and its lead pair.

    The lead pair (``lead = [on, root, k, n, j_1 … j_n]``, int64) is tested first in the frame of
    ``root``, the deepest joint both its shapes hang from (-1: the world): only the ``n`` joints
    between ``root`` and the two shapes (``j_1 … j_n`` ascending) and the two shapes are posed."""

    joint: np.ndarray  # (J,), or (0,): in_collision poses every joint at once (kernels.first_poses)
    shape: np.ndarray  # (S,), or (0,) with joint
    lead: np.ndarray  # (4 + n,) int64: [1 if the lead stage runs, root joint, shape pair index, n, n joints]


class Compiled(NamedTuple):
    """All of a checker's compiled data (the fields of :class:`elcaps.check.plan.CheckPlan` the kernels read)."""

    kin: KinArrays
    shapes: Shapes
    shape_pairs: ShapePairs  # distance order
    collision_pairs: ShapePairs  # in_collision order
    rows: Rows
    first: FirstPoses


class Scratch(NamedTuple):
    """Per-thread work arrays of one configuration (float64)."""

    oMi: np.ndarray  # (max(J, 1), 12) joint placements in the world
    world: np.ndarray  # (S, 16) world packed params (only of the shapes that need them)
    seg: np.ndarray  # (SEG_SIZE, S + ROW_PAD) world segment columns (padding columns zero)
    gather: np.ndarray  # (GATHER_SIZE, max(n_gather, S, 3)) gathered round pairs (GATHER_* rows)
    buffer: np.ndarray  # (n_buffer,) row values / lower bounds / round-pair distances
    done: np.ndarray  # (S,) 1.0 where a shape's world params are computed


__all__ = ["GATHER_DA", "GATHER_DB", "GATHER_R", "GATHER_SIZE", "SEG_D", "SEG_INV_LEN2", "SEG_LEN2", "SEG_MOVING",
           "SEG_P0", "SEG_R_INNER", "SEG_R_OUTER", "SEG_SIZE", "STATIC_BALLS", "STATIC_INV_A", "STATIC_INV_B",
           "STATIC_LEN2_A", "STATIC_LEN2_B", "STATIC_R_OUTER", "STATIC_SIZE", "Compiled", "FirstPoses", "KinArrays",
           "Rows", "Scratch", "ShapePairs", "Shapes"]
