"""The collision oracles a collision matrix samples (coal on the meshes, or the fitted shapes) and
the statistics and argument checks the matrix and the audit share."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .._progress import check_count, progress_bar
from ..errors import InvalidValueError
from ..robot.structure import Pair

if TYPE_CHECKING:
    from ..body import BodyModel
    from ..check.checker import Checker
    from ..robot.model import Robot

ORACLES = ("shapes", "meshes")


def mesh_collisions(robot: Robot, pairs: Sequence[Pair], q: np.ndarray, progress: bool = False,
                    desc: str = "coal meshes") -> np.ndarray:
    """Whether each link pair's collision meshes collide (coal through Pinocchio).

    A link pair collides when any of its geometry pairs does.

    Parameters
    ----------
    robot : the robot.
    pairs : P link pairs.
    q : (N, nq) configurations (or (nq,)).

    Returns
    -------
    (N, P) bool.
    """
    from ..robot.mesh_oracle import MeshOracle

    Q, _ = robot.check_configurations(q)
    with progress_bar(len(Q), desc, progress) as bar:
        return MeshOracle(robot, pairs).collisions(Q, bar.update)


def check_body(robot: Robot, body: object) -> None:
    """Raise :class:`InvalidValueError` unless ``body`` is a :class:`BodyModel` or None."""
    from ..body import BodyModel

    if body is not None and not isinstance(body, BodyModel):
        raise InvalidValueError("body", type(body).__name__, "a BodyModel or None")


def _shape_checker(robot: Robot, body: BodyModel | None, pairs: Sequence[Pair]) -> Checker:
    """A :class:`elcaps.check.checker.Checker` for ``pairs`` with ``body``'s shapes (fitted if None)."""
    check_body(robot, body)
    if body is None:
        from ..fitting import fit

        body = fit(robot)
    from ..check.checker import Checker

    missing = [link for link in robot.links if link not in set(body.links)]
    if missing:
        raise InvalidValueError("body", f"no shapes for {', '.join(missing[:5])}",
                                "a BodyModel with shapes for every link with collision geometry")
    return Checker(robot, body.with_pairs(list(pairs)))


class ShapeOracle:
    """Whether each of ``pairs`` collides on ``body``'s shapes (signed distance ≤ 0); the checker is
    built once (``body`` None: fitted now). Call with (N, nq) configurations -> (N, P) bool."""

    def __init__(self, robot: Robot, body: BodyModel | None, pairs: Sequence[Pair], chunk: int = 2048) -> None:
        self.pairs, self.chunk = list(pairs), chunk
        self.checker = _shape_checker(robot, body, pairs) if self.pairs else None
        if self.checker is not None:
            col = {tuple(p): k for k, p in enumerate(self.checker.pairs)}
            self.order = np.array([col[tuple(p)] for p in self.pairs], dtype=np.int64)

    def __call__(self, Q: np.ndarray, update=None) -> np.ndarray:
        out = np.zeros((len(Q), len(self.pairs)), dtype=bool)
        if self.checker is None or not len(Q):
            return out
        for s in range(0, len(Q), self.chunk):
            d = _signs(self.checker, Q[s:s + self.chunk]).reshape(-1, len(self.checker.pairs))
            out[s:s + self.chunk] = d[:, self.order] <= 0.0
            if update is not None:
                update(len(d))
        return out


def shape_collisions(robot: Robot, body: BodyModel | None, pairs: Sequence[Pair], q: np.ndarray,
                     progress: bool = False, chunk: int = 2048, desc: str = "elcaps shapes") -> np.ndarray:
    """Whether each link pair's fitted shapes collide (signed distance ≤ 0), batched.

    Parameters
    ----------
    body : a BodyModel with shapes for every link, or None to fit one.
    pairs : P link pairs.
    q : (N, nq) configurations (or (nq,)).

    Returns
    -------
    (N, P) bool.
    """
    Q, _ = robot.check_configurations(q)
    if not len(pairs) or not len(Q):
        return np.zeros((len(Q), len(pairs)), dtype=bool)
    oracle = ShapeOracle(robot, body, pairs, chunk)
    with progress_bar(len(Q), desc, progress) as bar:
        return oracle(Q, bar.update)


def _signs(checker: Checker, q: np.ndarray) -> np.ndarray:
    """(N, P) distances, clipped just above 0 where the checker can skip far pairs (``cutoff``)."""
    return np.asarray(checker.distances(q, cutoff=_CUTOFF))


_CUTOFF = 1e-9  # metres: only the sign of a distance matters here


def collisions(robot: Robot, pairs: Sequence[Pair], q: np.ndarray, oracle: str = "meshes",
               body: BodyModel | None = None, progress: bool = False) -> np.ndarray:
    """(N, P) bool: collisions of ``pairs`` at configurations ``q`` (N, nq) with either oracle."""
    if oracle == "meshes":
        return mesh_collisions(robot, pairs, q, progress=progress)
    if oracle == "shapes":
        return shape_collisions(robot, body, pairs, q, progress=progress)
    raise InvalidValueError("oracle", oracle, " or ".join(ORACLES))


def upper_bound(k: int, n: int, level: float = 0.95) -> float:
    """One-sided Clopper-Pearson upper bound of a rate seen ``k`` times in ``n`` trials (1.0 if n = 0).

    With ``k = 0`` it is ``1 − (1 − level)^(1/n)``, about ``3/n`` at 95 %.
    """
    if n <= 0 or k >= n:
        return 1.0
    from scipy.stats import beta

    return float(beta.ppf(level, k + 1, n - k))


def check_sampling_args(samples: object, seed: object, oracle: object, always_fraction: object) -> None:
    """Check the sampling arguments of :func:`generate_pairs` / :func:`audit_pairs` (``InvalidValueError``)."""
    check_count("samples", samples, 0)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise InvalidValueError("seed", seed, "an integer")
    if oracle not in ORACLES:
        raise InvalidValueError("oracle", oracle, " or ".join(ORACLES))
    if isinstance(always_fraction, bool) or not isinstance(always_fraction, (int, float)) \
            or not 0.0 < float(always_fraction) <= 1.0:
        raise InvalidValueError("always_fraction", always_fraction, "a number in (0, 1]")


def link_pair(p: Any) -> tuple[str, str]:
    """``p`` as a pair of link names; :class:`InvalidValueError` if it is not two items."""
    try:
        a, b = p
    except (TypeError, ValueError):
        raise InvalidValueError("user_disabled pair", p, "a pair (link_a, link_b)") from None
    return str(a), str(b)
