"""Motion checks for planners: is the straight segment between two configurations free?

A segment from ``q0`` to ``q1`` is Pinocchio's interpolation ``pin.interpolate(model, q0, q1, t)``
``= pin.integrate(model, q0, t * pin.difference(model, q0, q1))`` for ``t`` in [0, 1], so free-flyer,
spherical and continuous (revolute-unbounded) joints follow their Lie group, not a straight line in
the coordinates. It is checked at the ``n + 1`` configurations ``t = k / n``, ``k = 0 .. n`` (both
ends included; the ends are ``q0`` and ``q1`` themselves).

Order of the checks
-------------------
Coarse to fine, the way fast planners do: first the two ends ``k = 0, n``, then the midpoint, then
the midpoints of the two halves, and so on (bisection order). Each level gathers the configurations
of every segment that is still open into one batch and makes one compiled, parallel
``checker.in_collision`` call; a segment closes at its first colliding configuration, so a segment
that collides early costs a few configurations, not ``n + 1``. With ``earliest=True`` a colliding
segment stays open for the configurations before its first collision found so far, and the
reported fraction is the first colliding interpolated configuration along the segment.

Resolution
----------
``resolution`` (default): a step in the tangent space, ``n = ceil(max_i |v_i| / resolution)`` with
``v = pin.difference(model, q0, q1)`` (radians for rotations, metres for translations).

``max_step`` (metres): a bound on how far any point of any shape moves between two consecutive
checked configurations. Along the interpolation the tangent velocity ``v`` is constant, so the
speed of a point ``x`` of a shape ``s`` is at most ``B_s = sum_j |v_j| R_js`` over the revolute
joints ``j`` that move ``s`` (``R_js``: a bound on the distance from joint ``j``'s origin, which lies
on its axis, to any point of ``s``), plus ``|v_j|`` for its prismatic joints, plus ``|v_lin| +
|omega| R_0s`` for a free-flyer (constant body twist ``(v_lin, omega)``: the point moves at
``|R (v_lin + omega x x_b)|``). ``R_js`` is the sum, over the joints from ``j`` down to the shape's
joint, of their placement offsets (plus the largest travel of the prismatic ones), plus the
farthest point of the shape from its joint's origin: the triangle inequality makes it an upper
bound of that distance in every configuration. So ``n = ceil(max_s B_s / max_step)`` steps move
no point of any shape more than ``max_step``.

Exact tier
----------
``exact`` (an :class:`elcaps.check.exact.ExactTier` on the checker's pairs, or its mode ``"hulls"`` /
``"meshes"``): a configuration whose shapes overlap is re-decided on the exact geometry for the
overlapping pairs only (the shapes enclose the meshes, so a configuration free on the shapes is free
on the exact geometry).
"""

from __future__ import annotations

import math
import weakref
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..errors import InvalidValueError
from ..geometry.shapes import P_AXIS, P_CENTER, P_HALF, P_RADII
from .interpolate import InterpolationPlan, interpolate

if TYPE_CHECKING:
    from .checker import Checker
    from .exact.tier import ExactTier

DEFAULT_RESOLUTION = 0.02  # radians / metres per interpolation step in the tangent space
PARALLEL_MIN = 1024  # levels with fewer configurations are checked in serial chunks
SERIAL_CHUNK = 64  # at most elcaps.check.checker.SERIAL_MAX: one in_collision call on the calling thread

_exact_tiers: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_plans: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_levers: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def motion_free(checker: Checker, q0: np.ndarray, q1: np.ndarray, resolution: float = DEFAULT_RESOLUTION,
                max_step: float | None = None, exact: ExactTier | str | None = None,
                earliest: bool = False) -> tuple[bool | np.ndarray, float | np.ndarray]:
    """Whether the segments from ``q0`` to ``q1`` are free of self-collision.

    Parameters
    ----------
    q0, q1 : (nq,) or (M, nq) start and end configurations.
    resolution : positive float, the largest tangent-space step (rad or m) between two checked
        configurations (ignored when ``max_step`` is given).
    max_step : optional positive float, metres: the largest distance any point of any shape moves
        between two checked configurations (see the module notes for the bound).
    exact : optional ExactTier, ``"hulls"`` or ``"meshes"``: decide configurations whose shapes
        overlap on the exact geometry.
    earliest : if True, a colliding segment's fraction is its first colliding interpolated
        configuration along the segment (more checks); by default the segment stops at the first
        collision found in coarse-to-fine order.

    Returns
    -------
    free : bool, or (M,) bool
    fraction : float, or (M,) float64: ``k / n`` of the colliding configuration (see ``earliest``),
        NaN for a free segment.

    Raises
    ------
    InvalidValueError
        For mismatched shapes, non-finite values, a non-positive resolution or max_step, an
        unknown exact mode, or an exact tier on other pairs.
    """
    robot = checker.robot
    Q0, single0 = robot.check_configurations(q0)
    Q1, single1 = robot.check_configurations(q1)
    if Q0.shape != Q1.shape:
        raise InvalidValueError("q1 shape", tuple(np.shape(q1)), f"the shape of q0, {tuple(np.shape(q0))}")
    steps = _steps(checker, Q0, Q1, resolution, max_step)
    tier = _exact_tier(checker, exact)
    free, fraction = _check_segments(checker, Q0, Q1, steps, tier, bool(earliest))
    if single0 and single1:
        return bool(free[0]), float(fraction[0])
    return free, fraction


def path_free(checker: Checker, path: np.ndarray, resolution: float = DEFAULT_RESOLUTION,
              max_step: float | None = None, exact: ExactTier | str | None = None) -> bool:
    """Whether every segment of a path ``(K, nq)`` (K ≥ 1 waypoints) is free.

    The ``K - 1`` segments between consecutive waypoints are checked in one batched
    :func:`motion_free`; a single waypoint is checked on its own.
    """
    P, single = checker.robot.check_configurations(path)
    if single or len(P) == 1:
        return not bool(_in_collision(checker, P[:1], _exact_tier(checker, exact))[0])
    free, _ = motion_free(checker, P[:-1], P[1:], resolution=resolution, max_step=max_step, exact=exact)
    return bool(np.all(free))


# -- interpolation --------------------------------------------------------------------------------
def _plan(checker: Checker) -> InterpolationPlan:
    plan = _plans.get(checker)
    if plan is None:
        plan = _plans[checker] = InterpolationPlan(checker.robot.model)
    return plan


# -- resolution -----------------------------------------------------------------------------------
def _positive(name: str, value: object) -> float:
    expected = "a positive finite number"
    if isinstance(value, bool):
        raise InvalidValueError(name, value, expected)
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidValueError(name, value, expected) from None
    if not (x > 0 and math.isfinite(x)):
        raise InvalidValueError(name, value, expected)
    return x


def _tangents(checker: Checker, Q0: np.ndarray, Q1: np.ndarray) -> np.ndarray:
    model = checker.robot.model
    plan = _plan(checker)
    if not (plan.free or plan.spherical or len(plan.continuous[0]) or plan.generic):
        return Q1 - Q0  # only scalar joints: the difference is q1 - q0
    return np.array([pin.difference(model, a, b) for a, b in zip(Q0, Q1, strict=True)]).reshape(len(Q0), model.nv)


def _steps(checker: Checker, Q0: np.ndarray, Q1: np.ndarray, resolution: float,
           max_step: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Tangents (M, nv) and step counts n (M,) int64 (≥ 1)."""
    v = _tangents(checker, Q0, Q1)
    if max_step is None:
        res = _positive("resolution", resolution)
        speed = np.abs(v).max(axis=1, initial=0.0) / res
    else:
        speed = point_speed_bound(checker, v) / _positive("max_step", max_step)
    n = np.maximum(1, np.ceil(speed - 1e-9)).astype(np.int64)
    return v, n


def lever_arms(checker: Checker) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Configuration-independent lever arms of every tangent coordinate on every shape.

    Returns
    -------
    linear : (nv, S) float64, 1 where tangent coordinate ``i`` translates shape ``s`` (prismatic
        joint or a free-flyer's linear part, which counts as one Euclidean block), else 0.
    angular : (nv, S) float64, ``R_js`` where coordinate ``i`` rotates shape ``s``, else 0.
    blocks : (nv,) int64, the block each coordinate belongs to (a free-flyer's 3 linear, its 3
        angular, a spherical joint's 3 coordinates are one block each; other coordinates alone).
    """
    robot, body = checker.robot, checker.body
    model = robot.model
    nv, shapes = model.nv, body.shapes
    linear = np.zeros((nv, len(shapes)))
    angular = np.zeros((nv, len(shapes)))
    blocks = np.arange(nv, dtype=np.int64)
    # joint-to-joint offset bounds: |placement translation| (+ prismatic travel)
    offset = np.zeros(model.njoints)
    for j in model.joints[1:]:
        jid = j.id
        offset[jid] = np.linalg.norm(model.jointPlacements[jid].translation)
    for j in model.joints[1:]:
        name = j.shortname()
        if _prismatic(name):  # its travel moves its own origin away from its parent's
            lo, hi = model.lowerPositionLimit[j.idx_q], model.upperPositionLimit[j.idx_q]
            travel = max(abs(lo), abs(hi))
            if not math.isfinite(travel):
                raise InvalidValueError(f"limits of prismatic joint {model.names[j.id]!r}", [lo, hi],
                                        "finite limits (max_step needs a bound on the lever arms)")
            offset[j.id] += travel
        elif name == "JointModelPlanar":
            raise InvalidValueError("joint type", name, "no planar joint (max_step has no lever-arm bound "
                                    "for it; use resolution)")
        if name in ("JointModelFreeFlyer", "JointModelSpherical"):
            blocks[j.idx_v:j.idx_v + 3] = j.idx_v
            if name == "JointModelFreeFlyer":
                blocks[j.idx_v + 3:j.idx_v + 6] = j.idx_v + 3
    for s, ls in enumerate(shapes):
        frame = model.frames[robot.frame_ids[ls.link]]
        m = frame.placement
        _, p = ls.shape.transformed(m.rotation, m.translation).packed()
        z, c, h = p[P_AXIS], p[P_CENTER:P_CENTER + 3], p[P_HALF]
        reach = max(np.linalg.norm(c - h * z), np.linalg.norm(c + h * z)) + p[P_RADII].max()
        jid = int(frame.parentJoint)
        arm = reach  # bound on |x - origin(jid)| for x in the shape
        while jid > 0:
            j = model.joints[jid]
            name = j.shortname()
            iv = j.idx_v
            if name == "JointModelFreeFlyer":
                linear[iv:iv + 3, s] = 1.0
                angular[iv + 3:iv + 6, s] = arm
            elif _prismatic(name):
                linear[iv:iv + j.nv, s] = 1.0
            else:  # revolute (any axis), continuous, spherical: origin on the rotation axis / centre
                angular[iv:iv + j.nv, s] = arm
            arm += offset[jid]
            jid = model.parents[jid]
    return linear, angular, blocks


def _prismatic(name: str) -> bool:
    return name.startswith("JointModelPrismatic") or name in ("JointModelPX", "JointModelPY", "JointModelPZ")


def point_speed_bound(checker: Checker, v: np.ndarray) -> np.ndarray:
    """(M,) bound on the distance any point of any shape moves along each segment's tangent ``v (M, nv)``.

    ``max_s sum_blocks |v_block| * arm(block, s)`` with Euclidean norms over the coordinate blocks of
    :func:`lever_arms`: the point's speed is at most this all along the interpolation.
    """
    levers = _levers.get(checker)
    if levers is None:
        levers = _levers[checker] = lever_arms(checker)
    linear, angular, blocks = levers
    v = np.asarray(v, dtype=np.float64)
    if linear.shape[1] == 0:
        return np.zeros(len(v))
    uniq, inverse = np.unique(blocks, return_inverse=True)
    norms = np.sqrt(np.stack([(v[:, inverse == b] ** 2).sum(axis=1) for b in range(len(uniq))], axis=1))
    first = np.array([np.flatnonzero(inverse == b)[0] for b in range(len(uniq))])
    lever = linear[first] + angular[first]  # (blocks, S): a block is all-linear or all-angular
    return (norms @ lever).max(axis=1)


# -- checking -------------------------------------------------------------------------------------
def _exact_tier(checker: Checker, exact: ExactTier | str | None) -> ExactTier | None:
    if exact is None:
        return None
    from .exact.tier import MODES, ExactTier

    if isinstance(exact, ExactTier):
        if exact.pairs != [tuple(p) for p in checker.pairs] or exact.robot is not checker.robot:
            raise InvalidValueError("exact", repr(exact), "an ExactTier on the checker's robot and pairs")
        return exact
    if not isinstance(exact, str) or exact not in MODES:
        raise InvalidValueError("exact", exact, "None, an ExactTier, or one of: " + ", ".join(MODES))
    tiers = _exact_tiers.setdefault(checker, {})
    if exact not in tiers:
        tiers[exact] = ExactTier(checker.robot, checker.pairs, mode=exact)
    return tiers[exact]


def _in_collision(checker: Checker, Q: np.ndarray, tier: ExactTier | None) -> np.ndarray:
    if len(Q) < PARALLEL_MIN:  # serial chunks: waking the worker threads costs more than it saves
        hit = np.concatenate([np.asarray(checker.in_collision(Q[i:i + SERIAL_CHUNK]), dtype=bool).reshape(-1)
                              for i in range(0, len(Q), SERIAL_CHUNK)])
    else:
        hit = np.asarray(checker.in_collision(Q), dtype=bool).reshape(len(Q))
    if tier is not None and hit.any():
        rows = np.flatnonzero(hit)
        flagged = checker.distances(Q[rows], cutoff=0.0) < 0
        hit[rows] = tier.in_collision(Q[rows], flagged)
    return hit


def _check_segments(checker: Checker, Q0: np.ndarray, Q1: np.ndarray, steps: tuple[np.ndarray, np.ndarray],
                    tier: ExactTier | None, earliest: bool) -> tuple[np.ndarray, np.ndarray]:
    v, n = steps
    M = len(Q0)
    plan = _plan(checker)
    model = checker.robot.model
    first = n + 1  # smallest colliding index found per segment (n + 1: none)

    def check(seg: np.ndarray, k: np.ndarray) -> None:
        if not len(seg):
            return
        t = k / n[seg]
        Q = interpolate(model, Q0[seg], v[seg], t, plan)
        end = k == n[seg]
        Q[end] = Q1[seg[end]]
        Q[k == 0] = Q0[seg[k == 0]]
        hit = _in_collision(checker, Q, tier)
        np.minimum.at(first, seg[hit], k[hit])

    # level 0: both ends
    seg = np.repeat(np.arange(M), 2)
    k = np.stack([np.zeros(M, dtype=np.int64), n], axis=1).reshape(-1)
    check(seg, k)
    # open intervals (lo, hi) with an unchecked index inside, per still-open segment
    lo, hi, iseg = np.zeros(M, dtype=np.int64), n.copy(), np.arange(M)
    while len(iseg):
        keep = hi - lo >= 2
        if earliest:
            keep &= lo + 1 < first[iseg]
        else:
            keep &= first[iseg] > n[iseg]
        lo, hi, iseg = lo[keep], hi[keep], iseg[keep]
        if not len(iseg):
            break
        mid = (lo + hi) // 2
        todo = mid < first[iseg] if earliest else slice(None)
        check(iseg[todo], mid[todo])
        lo, hi, iseg = np.concatenate([lo, mid]), np.concatenate([mid, hi]), np.concatenate([iseg, iseg])
    free = first > n
    fraction = np.where(free, np.nan, first / n)
    return free, fraction
