"""Inputs other than writable float64 C arrays compile nothing new: numba types a read-only array apart
from a writable one, so an input passed through to a kernel as it is would compile that kernel again
(tens of seconds, on every fresh install, since the wheel ships the writable signatures only), and a
list or a Fortran-ordered array must reach the kernels the warmup compiled. Every public call takes them
at the cost of a copy, and gives the same answer."""

from __future__ import annotations

import numpy as np
import pytest

from elcaps import Checker, fit
from elcaps.cli import warmup


def _signatures() -> dict[str, frozenset]:
    return {f"{d.py_func.__module__}.{d.py_func.__qualname__}": frozenset(d.overloads) for d in warmup._dispatchers()}


def _frozen(a: np.ndarray) -> np.ndarray:
    b = np.array(a)
    b.flags.writeable = False
    return b


def _calls(robot, checker: Checker, Q) -> dict[str, object]:
    """Every public entry point that takes configurations, on ``Q (3, nq)`` (an array or nested lists)."""
    query = checker.query()
    q = Q[0]
    return {
        "distances(q)": checker.distances(q),
        "distances(Q)": checker.distances(Q),
        "distances(Q, cutoff)": checker.distances(Q, cutoff=0.02),
        "in_collision(q)": checker.in_collision(q),
        "in_collision(Q)": checker.in_collision(Q),
        "colliding_pairs(Q)": checker.colliding_pairs(Q),
        "overlapping_pairs(Q)": checker.overlapping_pairs(Q, cutoff=0.01),
        "min_distance(Q)": checker.min_distance(Q),
        "witnesses(q)": checker.witnesses(q),
        "distance_jacobian(q)": checker.distance_jacobian(q),
        "motion_free(q0, q1)": checker.motion_free(Q[0], Q[1]),
        "path_free(Q)": checker.path_free(Q),
        "query.distances(q)": query.distances(q).copy(),
        "query.in_collision(q)": query.in_collision(q),
        "outside_limits(Q)": robot.outside_limits(Q),
    }


def _equal(a: object, b: object) -> bool:
    if isinstance(a, tuple):
        return all(_equal(x, y) for x, y in zip(a, b, strict=True))
    return bool(np.array_equal(a, b, equal_nan=True))


VARIANTS = {"read-only": _frozen, "lists": lambda Q: Q.tolist(), "Fortran-ordered": np.asfortranarray}


@pytest.mark.parametrize("exact", [None, "hulls", "meshes"])
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_other_configuration_arrays_compile_nothing(variant, exact, load_cached):
    robot = load_cached("panda")
    checker = Checker(robot, fit(robot, shapes="capsule", max_overshoot=None, max_shapes=1), exact=exact)
    Q = robot.random_configurations(3, seed=5)
    want = _calls(robot, checker, Q)  # writable: compiled (or loaded from the cache) here
    before = _signatures()
    got = _calls(robot, checker, VARIANTS[variant](Q))
    after = _signatures()
    new = {name: sorted(map(str, after[name] - before.get(name, frozenset()))) for name in after
           if after[name] - before.get(name, frozenset())}
    assert not new, f"{variant} input compiled new signatures: {new}"
    bad = [name for name in want if not _equal(want[name], got[name])]
    assert not bad, f"{variant} input changed the answer of {bad}"
