"""Configurations of a Pinocchio model: unit-norm coordinate groups, input checks, uniform sampling.

A configuration is an (nq,) float64 vector in Pinocchio's layout; a batch is (N, nq). The functions
here take the model's facts as arguments (:class:`elcaps.robot.model.Robot` precomputes them once)
so that the one-configuration check stays a few plain-Python operations.
"""

from __future__ import annotations

import functools
import math

import numba as nb
import numpy as np
import pinocchio as pin

from ..errors import InvalidValueError

UNIT_NORM_TOLERANCE = 1e-3
"""A quaternion or (cos, sin) pair whose norm is within this of 1 is normalised; farther, rejected."""
UNIT_EXACT = 2e-12
"""|norm² - 1| below this counts as unit (Pinocchio's ``isNormalized`` default is 1e-12 on the norm)."""
UNIT_COMPLEX_JOINTS = ("JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned")
"""Pinocchio's continuous (revolute-unbounded) joints: a (cos, sin) pair in ``q``."""
SAMPLE_BLOCK = 65536
"""Configurations drawn per block by :func:`random_configurations` (bounds the memory)."""

UnitGroup = tuple[str, str, slice]
"""(joint name, what the group is, its slice of ``q``)."""
SamplingStep = tuple[str, int, int, np.ndarray, np.ndarray]
"""(how, first q index written, uniforms consumed per configuration, lo, hi)."""


def unit_groups(model: pin.Model) -> list[UnitGroup]:
    """The unit-norm coordinate groups of ``model``: free-flyer / spherical quaternions, (cos, sin) pairs."""
    groups = []
    for j, joint in enumerate(model.joints):
        kind, i = joint.shortname(), joint.idx_q
        if kind == "JointModelFreeFlyer":
            groups.append((model.names[j], "free-flyer quaternion", slice(i + 3, i + 7)))
        elif kind == "JointModelSpherical":
            groups.append((model.names[j], "spherical-joint quaternion", slice(i, i + 4)))
        elif kind == "JointModelPlanar":
            groups.append((model.names[j], "planar (cos, sin) pair", slice(i + 2, i + 4)))
        elif kind in UNIT_COMPLEX_JOINTS:
            groups.append((model.names[j], "continuous-joint (cos, sin) pair", slice(i, i + 2)))
    return groups


# -- sampling -------------------------------------------------------------------------------------
def sampling_plan(model: pin.Model, lower: np.ndarray, upper: np.ndarray) -> list[SamplingStep]:
    """One :data:`SamplingStep` per joint of ``model``; ``lower`` / ``upper`` (nq,) limits, ±inf if none."""
    none = np.zeros(0)
    plan: list[SamplingStep] = []
    for joint in model.joints[1:]:
        i, k, kind = joint.idx_q, joint.nq, joint.shortname()
        if kind in ("JointModelFreeFlyer", "JointModelSpherical"):
            plan.append(("quaternion", i + k - 4, 3, none, none))
        elif kind == "JointModelPlanar" or kind in UNIT_COMPLEX_JOINTS:
            plan.append(("angle", i + k - 2, 1, none, none))
        else:
            lo = np.where(np.isfinite(lower[i:i + k]), lower[i:i + k], -np.pi)
            hi = np.where(np.isfinite(upper[i:i + k]), upper[i:i + k], np.pi)
            plan.append(("uniform", i, k, lo, hi))
    return plan


def random_configurations(plan: list[SamplingStep], nq: int, n: object, seed: object) -> np.ndarray:
    """(n, nq) configurations drawn by ``plan`` (:func:`sampling_plan`); see ``Robot.random_configurations``.

    Every configuration consumes the same number of uniforms, in order, from
    ``numpy.random.default_rng(seed)``: row ``i`` depends only on ``seed`` and ``i``.
    """
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 0:
        raise InvalidValueError("number of configurations", n, "a non-negative integer")
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidValueError("seed", seed, "a non-negative integer")
    count = int(n)
    rng = np.random.default_rng(int(seed))
    width = sum(k for _, _, k, _, _ in plan)
    q = np.zeros((count, nq))
    for start in range(0, count, SAMPLE_BLOCK):
        rows = q[start:start + SAMPLE_BLOCK]
        u = rng.random((len(rows), width))
        for kind, i, k, lo, hi in plan:
            w = u[:, :k]
            u = u[:, k:]
            if kind == "uniform":
                rows[:, i:i + k] = lo + (hi - lo) * w
            elif kind == "angle":
                ang = 2.0 * np.pi * w[:, 0] - np.pi
                rows[:, i] = np.cos(ang)
                rows[:, i + 1] = np.sin(ang)
            else:  # "quaternion": Shoemake, uniform on SO(3), stored (x, y, z, w)
                r1, r2 = np.sqrt(1.0 - w[:, 0]), np.sqrt(w[:, 0])
                t1, t2 = 2.0 * np.pi * w[:, 1], 2.0 * np.pi * w[:, 2]
                quat = np.column_stack([r1 * np.sin(t1), r1 * np.cos(t1), r2 * np.sin(t2), r2 * np.cos(t2)])
                rows[:, i:i + 4] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    return q


# -- checks ---------------------------------------------------------------------------------------
def check_configurations(q: object, nq: int, robot_name: str, groups: list[UnitGroup],
                         slices: list[slice]) -> tuple[np.ndarray, bool]:
    """``q`` (nq,) or (N, nq) as (N, nq) float64, and whether it was single; see ``Robot.check_configurations``.

    ``groups`` are :func:`unit_groups` of the model and ``slices`` their slices (precomputed).
    """
    if type(q) is np.ndarray and q.dtype == np.float64:
        # numba types a read-only or unaligned array apart: passed on, it would compile every kernel it
        # reaches once more (tens of seconds; the wheel ships the writable, aligned signatures), so copy it
        arr = q if q.flags.writeable and q.flags.aligned else q.copy()
    else:
        arr = _numeric(q, nq, robot_name)
    single = arr.ndim == 1
    if single:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or arr.shape[1] != nq:
        got = (f"{arr.shape[-1]} values" if single else
               f"an array of shape {tuple(arr.shape)}")
        raise InvalidValueError(
            "q", q, f"a configuration of {nq} values (nq of {robot_name}), as ({nq},) "
            f"or (N, {nq}) for N configurations", shown=got)
    if len(arr) > 1 and arr.flags.c_contiguous:  # a batch: one compiled pass decides the common case
        finite, deviation = scan_batch(arr, *_bounds(tuple((sl.start, sl.stop) for sl in slices)))
        if finite and deviation <= UNIT_EXACT:
            return arr, single
    values: list[float] | None
    if len(arr) == 1:  # one configuration: plain Python floats are cheaper than numpy calls
        values = arr[0].tolist()
        finite = math.isfinite(sum(values))  # nan and inf propagate through the sum
    else:
        values = None
        with np.errstate(over="ignore", invalid="ignore"):
            finite = math.isfinite(arr.sum())
    if not finite and not np.all(np.isfinite(arr)):  # a huge finite sum can overflow: re-check
        bad = tuple(int(x) for x in np.argwhere(~np.isfinite(arr))[0])
        where = f"q[{bad[1]}]" if single else f"q[{bad[0]}, {bad[1]}]"
        raise InvalidValueError("q", f"non-finite {where} = {arr[bad]}", "finite configuration values",
                                shown=f"non-finite {where} = {arr[bad]}")
    if slices:
        arr = _normalised(arr, single, values, groups, slices)
    return arr, single


@nb.njit(cache=True, nogil=True, error_model="numpy")
def scan_batch(arr, starts, stops):
    """(whether every value of ``arr`` (N, nq) C-contiguous is finite, the largest |norm² - 1| of
    its unit-norm groups ``arr[:, starts[g]:stops[g]]``) in one pass. ``x - x`` is NaN exactly when
    ``x`` is not finite, and their sum cannot overflow (a plain sum of huge values can)."""
    n, nq = arr.shape
    finite = True
    deviation = 0.0
    flat = arr.reshape(n * nq)
    for j in range(n * nq):  # an and-reduction, which LLVM vectorises (a float sum it may not reorder)
        finite &= (flat[j] - flat[j]) == 0.0
    for k in range(n):
        for g in range(starts.shape[0]):
            total = 0.0
            for j in range(starts[g], stops[g]):
                total += arr[k, j] * arr[k, j]
            deviation = max(deviation, abs(total - 1.0))
    return finite, deviation


@functools.lru_cache(maxsize=64)
def _bounds(spans: tuple[tuple[int, int], ...]) -> tuple[np.ndarray, np.ndarray]:
    """(starts, stops) (G,) int64 of the unit-norm groups, for :func:`scan_batch`."""
    return (np.array([a for a, _ in spans], dtype=np.int64), np.array([b for _, b in spans], dtype=np.int64))


def _numeric(q: object, nq: int, robot_name: str) -> np.ndarray:
    """``q`` as float64, refusing anything that is not numbers (strings, booleans, objects)."""
    try:
        raw = np.asarray(q)
    except (TypeError, ValueError):  # ragged nesting
        raw = None
    if raw is None or raw.dtype.kind not in "iuf":
        preview = repr(q)
        preview = preview if len(preview) <= 60 else preview[:57] + "..."
        raise InvalidValueError("q", q, f"numbers: a configuration of {nq} values (nq of {robot_name}) "
                                f"or an (N, {nq}) array", shown=preview)
    return raw.astype(np.float64, copy=False)


def _normalised(arr: np.ndarray, single: bool, values: list[float] | None, groups: list[UnitGroup],
                slices: list[slice]) -> np.ndarray:
    """``arr`` (N, nq) with its unit-norm groups checked, and normalised on a copy if needed.

    ``values`` is ``arr[0].tolist()`` when N = 1 (the cheap path), else None.
    """
    if values is not None:
        n2 = []
        unit = True
        for sl in slices:
            total = 0.0
            for x in values[sl]:
                total += x * x
            n2.append(total)
            unit = unit and abs(total - 1.0) <= UNIT_EXACT
        if unit:
            return arr
        sq = np.array(n2)[None, :]
    else:
        sq = np.empty((len(arr), len(slices)))
        for g, sl in enumerate(slices):
            part = arr[:, sl]
            np.einsum("ij,ij->i", part, part, out=sq[:, g])
        if len(arr) == 0 or np.abs(sq - 1.0).max() <= UNIT_EXACT:
            return arr
    norm = np.sqrt(sq)
    bad = np.abs(norm - 1.0) > UNIT_NORM_TOLERANCE
    if bad.any():
        k, g = (int(x) for x in np.argwhere(bad)[0])
        name, what, sl = groups[g]
        where = "" if single else f"configuration {k}, "
        raise InvalidValueError(
            "q", float(norm[k, g]),
            f"a unit {what} (norm within {UNIT_NORM_TOLERANCE:g} of 1, which elcaps normalises; "
            "Pinocchio's convention)",
            shown=f"{where}joint {name!r} {what} q[{sl.start}:{sl.stop}] has norm {norm[k, g]:.6g}")
    out = arr.copy()
    for g, sl in enumerate(slices):
        out[:, sl] /= norm[:, g:g + 1]
    return out
