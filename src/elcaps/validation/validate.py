"""Validation of fitted shapes against coal on the robot's original collision meshes.

For N seeded random configurations (drawn in shards, as a sharded run draws them) and every active
link pair, the shapes' verdict (signed distance ≤ 0) is compared with coal's collision test on the
meshes (through Pinocchio), and counted as a true/false positive/negative, per pair, in total and
per configuration. On a subset of the configurations the shapes' distances are compared with coal's
distances between the meshes' convex hulls (and optionally the meshes themselves): since every shape
of a link contains that link's hull, ``shape distance ≤ hull distance ≤ mesh distance`` must hold,
so the gap ``shape − hull`` is never positive (beyond 1e-9 m) and its median / 95th percentile show
how tight the fit is. Finally every collision vertex of every link is tested against the union of
that link's shapes (enclosure).

Two kinds of missed collision are counted. (a) False negatives: an active pair whose meshes
collide and whose shapes do not. (b) Collisions through switched-off pairs: every pair NOT in the
model's active list is run through coal on the meshes too; those that collide are split into
pairs "by design" (direct parent–child pairs, MoveIt's Adjacent rule; rigid pairs with a
constant relative pose; pairs colliding at the robot's own reference posture, an SRDF group
state such as Talos's ``half_sitting``; pairs colliding in at least 99.9 % of the samples:
reported, never a failure, as
``elcaps.collision_matrix.PairAudit``) and the rest (collisions the checker cannot see). The report leads
with the free rejection: among the configurations free on the meshes (active pairs), the
fraction the shapes call colliding, and the pairs responsible.

A fit passes when it has no false negative, no configuration where a switched-off pair other
than a by-design one collides (unless ``accept_disabled``), encloses every vertex and never
exceeds the hull distance. The same configurations are run for every fit given (by default the chosen model and
the circular-capsule-only fit), so their false-positive rates compare directly.
"""

from __future__ import annotations

import time
from collections.abc import Mapping

import numpy as np

from .._progress import check_count
from ..body import BodyModel
from ..errors import InvalidValueError
from ..robot.model import Robot
from ..scale.shards import DEFAULT_SHARD_SIZE
from .engine import prepare, run_in_process
from .measures import (
    ENCLOSURE_TOL,
    VERDICT_CUTOFF,
    DistanceFunction,
    checker_distances,
    confusion,
    free_rejection_pairs,
    vertex_enclosure,
)
from .results import FitValidation, SwitchedOffPairs, ValidationResult
from .switched_off import switched_off_collisions


def validate_models(
    robot: Robot,
    models: Mapping[str, BodyModel],
    samples: int = 5000,
    seed: int = 0,
    distance_samples: int = 500,
    mesh_distance_samples: int = 0,
    progress: bool = False,
    distance_function: DistanceFunction | None = None,
    fit_seconds: Mapping[str, float] | None = None,
    accept_disabled: bool = False,
    switched_off: bool = True,
    exact: str | None = None,
    shard_size: int = DEFAULT_SHARD_SIZE,
    configurations: np.ndarray | None = None,
) -> ValidationResult:
    """Validate several models of ``robot`` on the same configurations and the same pairs.

    Parameters
    ----------
    robot : the robot.
    models : {name: BodyModel}; the first model's ``pairs`` are the pairs compared for all.
    samples : N random configurations, drawn in shards of ``shard_size``: shard ``i`` is
        ``robot.random_configurations(size, seed=shard_seed(seed, i))`` (:mod:`elcaps.scale.shards`),
        the configurations a sharded run (``elcaps.scale.ValidationJob``) draws on any number of workers.
    seed : the seed of the run.
    distance_samples : how many of them (the first ones) get hull distances.
    mesh_distance_samples : how many of them get mesh distances (about 0.2 s each on Talos).
    progress : show tqdm progress bars on stderr.
    distance_function : ``f(robot, body, Q (N, nq), cutoff=None) -> (N, P)`` signed distances of
        ``body.pairs`` (with ``cutoff``: ``min(distance, cutoff)``); default the compiled
        :class:`elcaps.check.checker.Checker` (:func:`checker_distances`).
    fit_seconds : time spent fitting each model, reported in its ``seconds``.
    accept_disabled : collisions through switched-off pairs do not fail a fit (they are still counted).
    switched_off : run coal on the meshes of the pairs not in the active list (default True).
    exact : None, ``"hulls"`` or ``"meshes"``: also measure every fit with the exact tier
        (``Checker(robot, body, exact=exact).colliding_pairs``): its free rejection, the pairs
        responsible and its false negatives (a false negative of the tier fails the fit).
    shard_size : configurations per shard (default 500).
    configurations : (N, nq) configurations to validate on instead of drawing them (``samples`` and
        ``seed`` are then unused; the result's ``samples`` is N and its ``shard_size`` None).

    Returns
    -------
    ValidationResult
    """
    shard_size = check_count("shard_size", shard_size, 1)
    if configurations is not None:
        configurations, _ = robot.check_configurations(configurations)
        samples = len(configurations)
    setup = prepare(robot, models, samples=samples, seed=seed, distance_samples=distance_samples,
                    mesh_distance_samples=mesh_distance_samples, distance_function=distance_function,
                    fit_seconds=fit_seconds, accept_disabled=accept_disabled, switched_off=switched_off, exact=exact)
    return run_in_process(setup, shard_size, progress=progress, configurations=configurations)


def fit_models(robot: Robot, body: BodyModel | None = None, capsule: bool = True
               ) -> tuple[dict[str, BodyModel], dict[str, float]]:
    """The fits :func:`validate` compares: ``body`` as ``"model"`` (or a ``shapes="auto"`` fit as
    ``"auto"`` if None), and the circular-capsule fit as ``"capsule"``; with the seconds each fit took."""
    from ..fitting import fit

    models: dict[str, BodyModel] = {}
    fit_seconds: dict[str, float] = {}
    if body is None:
        t0 = time.perf_counter()
        models["auto"] = fit(robot, shapes="auto")
        fit_seconds["auto"] = time.perf_counter() - t0
    elif isinstance(body, BodyModel):
        models["model"] = body
    else:
        raise InvalidValueError("body", type(body).__name__, "a BodyModel or None")
    if capsule:
        t0 = time.perf_counter()
        models["capsule"] = fit(robot, shapes="capsule")
        fit_seconds["capsule"] = time.perf_counter() - t0
    return models, fit_seconds


def validate(
    robot: Robot,
    body: BodyModel | None = None,
    samples: int = 5000,
    seed: int = 0,
    distance_samples: int = 500,
    mesh_distance_samples: int = 0,
    capsule: bool = True,
    progress: bool = False,
    accept_disabled: bool = False,
    exact: str | None = None,
    shard_size: int = DEFAULT_SHARD_SIZE,
) -> ValidationResult:
    """Validate a model of ``robot`` (fitted with ``shapes="auto"`` if None) against coal on the meshes.

    Parameters
    ----------
    robot : the robot.
    body : the model to validate (reported as ``"model"``), or None to fit one (``"auto"``).
    samples : N random configurations; collisions are compared on all of them.
    seed : seed of the configurations.
    distance_samples : how many configurations get distances against the meshes' convex hulls.
    mesh_distance_samples : how many get distances against the meshes themselves (slow).
    capsule : also validate the circular-capsule fit (``shapes="capsule"``, as ``"capsule"``)
        on the same configurations and the same pairs.
    progress : tqdm progress bars on stderr.
    accept_disabled : accept the collisions of switched-off pairs (e.g. the SRDF's choices): they
        are counted but do not fail the validation.
    exact : None, ``"hulls"`` or ``"meshes"``: also the free rejection with the exact tier
        (see :func:`validate_models`).
    shard_size : configurations per shard (see :func:`validate_models`).

    Returns
    -------
    ValidationResult
        ``.passed`` is False if any fit has a false negative, a collision through a switched-off
        pair (by-design pairs aside, unless ``accept_disabled``) or a vertex outside its shapes.
    """
    models, fit_seconds = fit_models(robot, body, capsule)
    return validate_models(robot, models, samples=samples, seed=seed, distance_samples=distance_samples,
                           mesh_distance_samples=mesh_distance_samples, progress=progress,
                           fit_seconds=fit_seconds, accept_disabled=accept_disabled, exact=exact,
                           shard_size=shard_size)


__all__ = [
    "ENCLOSURE_TOL",
    "VERDICT_CUTOFF",
    "DistanceFunction",
    "FitValidation",
    "SwitchedOffPairs",
    "ValidationResult",
    "checker_distances",
    "confusion",
    "fit_models",
    "free_rejection_pairs",
    "switched_off_collisions",
    "validate",
    "validate_models",
    "vertex_enclosure",
]
