"""The checker's plan: a pure function from (robot, body, method) to the compiled data its kernels read.

:func:`plan_checker` validates the body against the robot, packs every shape in its parent joint's
frame (:class:`~elcaps.check.layout.Shapes`), splits the shape pairs into round pairs (sphere /
capsule against sphere / capsule, computed by the segment kernel) and general ones (the narrow
phase), groups the round pairs into rows for the SIMD loop (:func:`elcaps.check.kernels.plan_rows`)
and orders the pairs of ``in_collision`` by a greedy cover of :data:`ORDER_SAMPLES` random
configurations (seed :data:`ORDER_SEED`; :func:`~elcaps.check.order.greedy_cover`), so that the
first overlapping pair comes early. The order changes how early ``in_collision`` stops, never its result.

The :class:`CheckPlan` is read-only by convention (a frozen dataclass of named tuples of arrays:
do not write into the arrays); :class:`~elcaps.check.checker.Checker` exposes it as
``checker.plan``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..body import BodyModel
from ..errors import InvalidValueError
from ..geometry.narrowphase.api import METHODS
from ..geometry.narrowphase.segment import axis_segment, inverse_len2
from ..geometry.shapes import CAPSULE, P_RADII
from ..robot.kinematics import Kinematics, compile_kinematics
from ..robot.model import Robot
from . import kernels
from .layout import (
    SEG_D,
    SEG_INV_LEN2,
    SEG_LEN2,
    SEG_P0,
    SEG_R_INNER,
    SEG_R_OUTER,
    SEG_SIZE,
    STATIC_BALLS,
    STATIC_INV_A,
    STATIC_INV_B,
    STATIC_LEN2_A,
    STATIC_LEN2_B,
    STATIC_R_OUTER,
    STATIC_SIZE,
    FirstPoses,
    KinArrays,
    Rows,
    ShapePairs,
    Shapes,
)
from .order import greedy_cover

ORDER_SAMPLES = 256  # random configurations that order the pairs of in_collision (a greedy cover)
ORDER_SEED = 20261212


@dataclass(frozen=True)
class CheckPlan:
    """What a :class:`~elcaps.check.checker.Checker` computes with (see the module notes).

    Attributes
    ----------
    method : "exact" or "paper"
    pairs : the active link pairs (P), in the order of the distances.
    shape_links : (S,) the link of each shape, in the order of ``body.shapes``.
    kinematics : the compiled joints the shapes depend on (J joints).
    kin : their arrays, as the kernels take them.
    shapes : per shape: ``joint``, ``kind``, ``local`` (S, 16), ``segment`` (S, 10), ``need_world``.
    shape_pairs : per shape pair in distance order (round first): ``a``, ``b``, ``pair``, ``static``.
    collision_pairs : the same pairs in ``in_collision``'s order (within the round and the general
        group: most often colliding first).
    n_round : number of round shape pairs (the first ``n_round`` of both orders).
    direct : one round shape pair per link pair, in order: distances go straight to the output.
    rows : the round pairs of ``shape_pairs`` by rows.
    first : the joints and shapes ``in_collision`` poses before its first tests.
    """

    method: str
    pairs: tuple[tuple[str, str], ...]
    shape_links: tuple[str, ...]
    kinematics: Kinematics
    kin: KinArrays
    shapes: Shapes
    shape_pairs: ShapePairs
    collision_pairs: ShapePairs
    n_round: int
    direct: bool
    rows: Rows
    first: FirstPoses

    @property
    def n_pairs(self) -> int:
        """Number of active link pairs P."""
        return len(self.pairs)

    @property
    def n_shape_pairs(self) -> int:
        """Number of shape pairs K (≥ P when links carry several shapes)."""
        return len(self.shape_pairs.a)


def plan_checker(robot: Robot, body: BodyModel, method: str = "exact") -> CheckPlan:
    """The plan of a checker of ``robot`` with ``body`` (see the module notes).

    Raises the errors :class:`~elcaps.check.checker.Checker` documents (bad robot, body, method,
    pairs; unknown links; unsupported joints).
    """
    if not isinstance(robot, Robot):
        raise InvalidValueError("robot", robot, "an elcaps Robot (elcaps.load_robot)", shown=type(robot).__name__)
    if not isinstance(body, BodyModel):
        raise InvalidValueError("body", body, "a BodyModel (elcaps.fit or BodyModel.load)",
                                shown=type(body).__name__)
    if not isinstance(method, str) or method not in METHODS:
        raise InvalidValueError("method", method, "one of " + ", ".join(METHODS))
    body.check_links(robot.links)
    pairs = tuple((a, b) for a, b in body.pairs)
    for pair in pairs:
        if pair[0] == pair[1]:
            raise InvalidValueError("pair", list(pair), "two different links")
        for link in pair:
            if link not in body.links:
                raise InvalidValueError("pair", list(pair), f"links that carry shapes ({link!r} has none)")
    kinematics, shapes, links = _pack_shapes(robot, body, method)
    sp, n_round = _shape_pairs(pairs, shapes, links)
    shapes = _mark_general(shapes, sp, n_round, method)
    kin = KinArrays(kinematics.parent, kinematics.code, kinematics.idx_q, kinematics.placement, kinematics.axis)
    direct = n_round == len(sp.a) and sp.pair.tolist() == list(range(len(pairs)))
    rows = Rows(*kernels.plan_rows(sp.a, sp.b, n_round))
    collision, lead = _collision_order(robot, kin, shapes, sp, rows, len(pairs), n_round)
    first = FirstPoses(*kernels.first_poses(kin.parent, shapes.joint, collision.a, collision.b, n_round, lead))
    return CheckPlan(method, pairs, links, kinematics, kin, shapes, sp, collision, n_round, direct, rows, first)


def _pack_shapes(robot: Robot, body: BodyModel, method: str) -> tuple[Kinematics, Shapes, tuple[str, ...]]:
    """The shapes in their parent joint's frame, with their axis segments (SEG_* slots)."""
    model = robot.model
    kinds, local, joints = [], [], []
    for ls in body.shapes:
        frame = model.frames[robot.frame_ids[ls.link]]
        m = frame.placement
        code, params = ls.shape.transformed(m.rotation, m.translation).packed()
        kinds.append(code)
        local.append(params)
        joints.append(int(frame.parentJoint))
    kinematics = compile_kinematics(model, [j for j in joints if j > 0])
    shape_local = np.array(local, dtype=np.float64).reshape(-1, 16)
    segment = np.zeros((len(kinds), SEG_SIZE))
    for s, p in enumerate(shape_local):
        segment[s, SEG_P0:SEG_D + 3] = axis_segment.py_func(p)  # the narrow phase's axis segment
        segment[s, SEG_R_OUTER] = p[P_RADII].max()
        segment[s, SEG_R_INNER] = p[P_RADII].min()
    # what does not move: squared segment lengths and their inverses (0: a point)
    len2 = (segment[:, SEG_D:SEG_D + 3] ** 2).sum(axis=1)
    segment[:, SEG_LEN2] = len2
    segment[:, SEG_INV_LEN2] = [inverse_len2.py_func(x) for x in len2]  # the narrow phase's rule
    shapes = Shapes(joint=np.array([kinematics.index_of(j) for j in joints], dtype=np.int64),
                    kind=np.array(kinds, dtype=np.int64), local=shape_local, segment=segment,
                    need_world=np.full(len(kinds), method == "paper", dtype=np.bool_))
    return kinematics, shapes, tuple(ls.link for ls in body.shapes)


def _shape_pairs(pairs: tuple[tuple[str, str], ...], shapes: Shapes,
                 links: tuple[str, ...]) -> tuple[ShapePairs, int]:
    """Every shape pair of the link pairs: round (sphere/capsule x sphere/capsule) first, then general."""
    by_link: dict[str, list[int]] = {}
    for s, link in enumerate(links):
        by_link.setdefault(link, []).append(s)
    round_pairs: list[tuple[int, int, int]] = []
    general_pairs: list[tuple[int, int, int]] = []
    for k, (la, lb) in enumerate(pairs):
        for ia in by_link[la]:
            for ib in by_link[lb]:
                is_round = shapes.kind[ia] <= CAPSULE and shapes.kind[ib] <= CAPSULE
                (round_pairs if is_round else general_pairs).append((ia, ib, k))
    sp = np.array(round_pairs + general_pairs, dtype=np.int64).reshape(-1, 3)
    sa, sb = sp[:, 0], sp[:, 1]
    seg = shapes.segment
    static = np.empty((STATIC_SIZE, len(sp)))
    static[STATIC_R_OUTER] = seg[sa, SEG_R_OUTER] + seg[sb, SEG_R_OUTER]
    static[STATIC_LEN2_A], static[STATIC_LEN2_B] = seg[sa, SEG_LEN2], seg[sb, SEG_LEN2]
    static[STATIC_INV_A], static[STATIC_INV_B] = seg[sa, SEG_INV_LEN2], seg[sb, SEG_INV_LEN2]
    ball = 0.5 * np.sqrt(seg[:, SEG_LEN2]) + seg[:, SEG_R_OUTER]  # (S,) ball about each axis segment's midpoint
    static[STATIC_BALLS] = (ball[sa] + ball[sb]) * (1.0 + 1e-12)
    return (ShapePairs(np.ascontiguousarray(sa), np.ascontiguousarray(sb), np.ascontiguousarray(sp[:, 2]), static),
            len(round_pairs))


def _mark_general(shapes: Shapes, sp: ShapePairs, n_round: int, method: str) -> Shapes:
    """``need_world``: the shapes of general pairs (every shape for the paper's test)."""
    need = shapes.need_world.copy()
    need[sp.a[n_round:]] = True
    need[sp.b[n_round:]] = True
    return shapes._replace(need_world=need)


def _collision_order(robot: Robot, kin: KinArrays, shapes: Shapes, sp: ShapePairs, rows: Rows, n_pairs: int,
                     n_round: int) -> tuple[ShapePairs, int]:
    """The shape pairs in ``in_collision``'s order: within the round and the general group, a greedy
    cover of :data:`ORDER_SAMPLES` random configurations (next, the shape pair that overlaps in most
    of the sampled configurations no pair before it overlaps in; ties, then the pairs that overlap in
    none of those, by how often they overlap and by their distance at the neutral configuration); and
    the lead pair's index (:class:`~elcaps.check.layout.FirstPoses`)."""
    if not n_pairs:
        return sp, 0
    neutral, _ = robot.check_configurations(np.clip(robot.neutral(), robot.lower, robot.upper))
    sample = robot.random_configurations(ORDER_SAMPLES, seed=ORDER_SEED)
    each = sp._replace(pair=np.arange(len(sp.a), dtype=sp.pair.dtype))  # every shape pair its own "link pair"
    near = _distances(np.ascontiguousarray(neutral), kin, shapes, each, rows, len(sp.a))[0]
    hit = _distances(np.ascontiguousarray(sample), kin, shapes, each, rows, len(sp.a), cutoff=0.0) < 0.0
    order = np.concatenate([greedy_cover(hit[:, :n_round], near[:n_round]),
                            n_round + greedy_cover(hit[:, n_round:], near[n_round:])])
    hit = hit[:, order]  # the lead pair: the first round or general pair, whichever overlaps more often
    lead = 0 if n_round and (n_round == len(sp.a) or hit[:, 0].sum() >= hit[:, n_round].sum()) else n_round
    return ShapePairs(sp.a[order], sp.b[order], sp.pair[order], np.ascontiguousarray(sp.static[:, order])), lead


def _distances(Q: np.ndarray, kin: KinArrays, shapes: Shapes, sp: ShapePairs, rows: Rows, n_pairs: int,
               cutoff: float | None = None) -> np.ndarray:
    """``(N, P)`` distances of validated configurations on this thread (``sp.pair`` numbers the P
    pairs; with ``cutoff``: ``min(distance, cutoff)``, the shape pairs beyond it not computed)."""
    out = np.empty((Q.shape[0], n_pairs))
    kernels.distances_serial(Q, kin, shapes, sp, rows, False, 0.0 if cutoff is None else cutoff, cutoff is not None,
                             out)
    return out


__all__ = ["ORDER_SAMPLES", "ORDER_SEED", "CheckPlan", "plan_checker"]
