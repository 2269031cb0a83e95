"""Throughput of elcaps against coal (through Pinocchio) and MuJoCo, measured side by side.

One run, the same configurations and the same active pairs for every row:

(a) coal on the robot's original collision meshes through Pinocchio (``computeCollisions`` on the
    sample, ``computeDistances`` on a few configurations: it costs ~0.2 s each on Talos);
(b) coal on the same fitted shapes through Pinocchio (:func:`elcaps.export.to_geometry_model`:
    capsules, spheres and ellipsoids natively, an elliptical capsule as the ``coal.Convex`` hull
    of its enclosing mesh);
(c) MuJoCo on the same circular capsules (:mod:`elcaps.export.mjcf`: native geoms, exactly the
    active pairs), timed as ``mj_kinematics`` + ``mj_collision`` per configuration;
(d) elcaps: batches, single-configuration calls and ``checker.query()``.

The headline model has one circular capsule per link; the models users get by default
(:func:`elcaps.tools.bench_models.default_models`: the capsule fit, the one-shape auto fit, the
shipped model) get the same elcaps-against-coal rows. Every row gives µs per configuration and its
ratio to the matching elcaps batched row (distances rows to elcaps batched distances, collision
rows to elcaps batched ``in_collision``); the comparisons give coal / elcaps per elcaps row with
the issue-16 targets. Modules: :mod:`.bench_rows` (one model's rows), :mod:`.bench_coal`,
:mod:`.bench_mujoco`, :mod:`.bench_exact` (the exact tier against coal on the meshes).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numba
import numpy as np

from .._progress import check_count
from ..body import BodyModel
from ..check.checker import Checker
from ..robot.model import Robot
from .bench_coal import coal_pair_distances, mesh_geometry_model, pin_loop
from .bench_exact import EXACT_TARGETS, run_exact_benchmark
from .bench_models import SINGLE_CALL_TARGETS_US, BenchModel, default_models, one_capsule_per_link, with_pairs
from .bench_mujoco import mujoco_loop
from .bench_rows import CUTOFF, model_rows
from .bench_timing import best_time, row

__all__ = ["CUTOFF", "EXACT_TARGETS", "BenchModel", "coal_pair_distances", "default_models", "mesh_geometry_model",
           "one_capsule_per_link", "run_benchmark", "run_exact_benchmark"]

HEADLINE = "capsules, one per link"


def run_benchmark(robot: Robot, capsules: BodyModel, shapes: BodyModel | None = None, samples: int = 10000,
                  slow_samples: int = 200, mesh_distance_samples: int = 3, seed: int = 0,
                  log: Callable[[str], None] | None = None, models: Sequence[BenchModel] | None = None,
                  distance_samples: int = 2000) -> dict[str, Any]:
    """Time every row on ``samples`` random configurations of ``robot``.

    Parameters
    ----------
    robot : Robot
    capsules : BodyModel of spheres / circular capsules (the headline, MuJoCo and 1-thread rows).
    shapes : optional BodyModel on other shapes (rows labelled by its kinds, no targets).
    samples : configurations of the batched ``in_collision`` rows and of MuJoCo (and of the
        headline's batched distances).
    slow_samples : configurations of the coal rows and of the one-call-at-a-time rows.
    mesh_distance_samples : configurations of coal ``computeDistances`` on the meshes.
    seed : seed of the configurations.
    log : called with a progress line before each step (e.g. ``print`` to stderr).
    models : more models for elcaps-against-coal rows, e.g. :func:`default_models`; all models
        check the pairs of ``capsules``.
    distance_samples : configurations of the batched distance rows of ``shapes`` and ``models``.

    Returns
    -------
    dict with ``robot``, ``pairs`` (active link pairs), ``shape_pairs``, ``samples``, ``threads``,
    ``rows``: a list of ``{name, us_per_config (wall), ratio_to_elcaps, cpu_us_per_config (process
    CPU time, all threads: not reliable on threaded rows that run for milliseconds, see
    docs/performance.md), configs}``, ``comparisons`` (coal / elcaps per elcaps row, see
    :func:`elcaps.tools.bench_rows.model_rows`) and ``checks``.
    """
    for name, value in (("samples", samples), ("slow_samples", slow_samples),
                        ("mesh_distance_samples", mesh_distance_samples), ("distance_samples", distance_samples)):
        check_count(name, value, 1)
    say = log or (lambda _msg: None)
    q = robot.random_configurations(samples, seed=seed)
    slow = q[:min(slow_samples, samples)]
    qd = q[:min(distance_samples, samples)]
    threads = numba.get_num_threads()

    say(f"elcaps and coal on {HEADLINE}")
    checker, rows, comparisons, checks = model_rows(robot, BenchModel(HEADLINE, capsules), q, q, slow,
                                                    SINGLE_CALL_TARGETS_US.get(robot.name))
    checks["coal_capsules_max_abs_diff_m"] = checks.pop("capsules_coal_max_abs_diff_m")  # the key's old name
    pairs = checker.pairs
    ref_d, ref_c = rows[0]["us_per_config"], rows[1]["us_per_config"]
    numba.set_num_threads(1)
    try:
        rows.insert(2, row(f"elcaps distances, batch of {len(q)} (1 thread) [{HEADLINE}]",
                           best_time(lambda: checker.distances(q)), len(q), ref_d))
        rows.insert(3, row(f"elcaps in_collision, batch of {len(q)} (1 thread) [{HEADLINE}]",
                           best_time(lambda: checker.in_collision(q)), len(q), ref_c))
    finally:
        numba.set_num_threads(threads)
    hits = np.asarray(checker.in_collision(q), dtype=bool)

    say("MuJoCo on the same capsules")
    try:
        run, mj_hits = mujoco_loop(robot, capsules, q)
        rows.append(row("MuJoCo capsules, mj_kinematics + mj_collision", best_time(run, repeat=2), len(q), ref_c))
        checks["mujoco_agreement"] = float((mj_hits == hits).mean())
    except ImportError:
        checks["mujoco"] = "not installed"

    rows += _never_colliding_rows(robot, capsules, checker, q, slow, checks, say)

    say("coal on the meshes through Pinocchio")
    gm_mesh = mesh_geometry_model(robot, pairs)
    rows.append(row("coal meshes via Pinocchio, computeCollisions (stop at first)",
                    best_time(pin_loop(robot, gm_mesh, slow, distances=False), repeat=1), len(slow), ref_c))
    few = q[:mesh_distance_samples]
    rows.append(row("coal meshes via Pinocchio, computeDistances",
                    best_time(pin_loop(robot, gm_mesh, few, distances=True), repeat=1), len(few), ref_d))

    extra = list(models or [])
    if shapes is not None:
        extra.insert(0, BenchModel("+".join(sorted({s.shape.kind for s in shapes.shapes})), shapes))
    for model in extra:
        say(f"elcaps and coal on {model.label} ({len(model.body.shapes)} shapes)")
        _, more_rows, more_comparisons, more_checks = model_rows(robot, with_pairs(model, pairs), q, qd, slow)
        rows += more_rows
        comparisons += more_comparisons
        checks.update(more_checks)

    return {"robot": robot.name, "pairs": len(pairs), "shape_pairs": checker.n_shape_pairs, "samples": len(q),
            "threads": threads, "rows": rows, "comparisons": comparisons, "checks": checks}


def _never_colliding_rows(robot: Robot, capsules: BodyModel, checker: Checker, q: np.ndarray, slow: np.ndarray,
                          checks: dict[str, Any], say: Callable[[str], None]) -> list[dict[str, Any]]:
    """``in_collision`` rows (elcaps, MuJoCo, coal) on the pairs that never collide in the sample.

    Every sampled configuration may collide at once on some pairs (a fitted shape is larger than its
    mesh), so that in_collision stops at the first pairs; on the pairs that never collide these rows
    measure the full scan of a collision-free configuration.
    """
    say("in_collision on the pairs that never collide in the sample")
    free = [p for p, dmin in zip(checker.pairs, checker.distances(q).min(axis=0), strict=True) if dmin > 0]
    checks["collision_free_pairs"] = len(free)
    if not free or len(free) == len(checker.pairs):
        return []
    from ..export.geometry_model import to_geometry_model

    tag = f" [{len(free)} never-colliding pairs]"
    free_body = capsules.with_pairs(free)
    free_checker = Checker(robot, free_body)
    threads = numba.get_num_threads()
    t_free = best_time(lambda: free_checker.in_collision(q))
    ref = t_free[0] / len(q) * 1e6
    rows = [row(f"elcaps in_collision, batch of {len(q)} ({threads} threads){tag}", t_free, len(q), ref)]
    try:
        run, _ = mujoco_loop(robot, free_body, q)
        rows.append(row(f"MuJoCo capsules, mj_kinematics + mj_collision{tag}", best_time(run, repeat=2), len(q), ref))
    except ImportError:
        pass
    run = pin_loop(robot, to_geometry_model(robot, free_body), slow, distances=False)
    rows.append(row(f"coal capsules via Pinocchio, computeCollisions{tag}", best_time(run), len(slow), ref))
    return rows
