"""The exact tier against coal on the meshes (issue 15): ``Checker(robot, body, exact=mode)``
``.in_collision`` and the fused pass against ``computeCollisions`` (stop at first), on random
configurations and on configurations free on the meshes."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import TYPE_CHECKING, Any

import numba
import numpy as np

from ..body import BodyModel
from ..check.checker import Checker
from ..errors import InvalidValueError
from .bench_coal import coal_collisions, mesh_geometry_model
from .bench_timing import best_time

if TYPE_CHECKING:
    from ..robot.model import Robot

EXACT_TARGETS = {"hulls": (30.0, 100.0), "meshes": (5.0, 10.0)}  # coal / elcaps: all, free on the meshes
SINGLE_SAMPLES = 300  # configurations of the one-call-per-configuration rows (coal: one call per configuration too)


def _one_by_one(call: Callable[[np.ndarray], Any], configurations: list[np.ndarray]) -> None:
    for q in configurations:
        call(q)


def run_exact_benchmark(robot: Robot, body: BodyModel, mode: str, samples: int = 10000, coal_samples: int = 1000,
                        seed: int = 0, free_samples: int = 2000, max_draws: int = 200_000,
                        log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """``Checker(robot, body, exact=mode).in_collision`` against coal's ``computeCollisions`` on the meshes.

    Parameters
    ----------
    robot : Robot
    body : BodyModel (its ``pairs`` are the active pairs of both sides).
    mode : ``"hulls"`` or ``"meshes"``.
    samples : random configurations of the elcaps batches.
    coal_samples : how many of them coal runs on (one thread, stop at first); the same count of the
        configurations free on the meshes for the "free" rows.
    seed : seed of the configurations.
    free_samples : configurations free on the meshes wanted for the "free" rows: drawn in batches
        of ``samples`` (seeds ``seed + 1, seed + 2, …``), kept where the ``"meshes"`` tier (coal's
        verdict) finds no collision, until ``free_samples`` or ``max_draws`` configurations drawn.
    log : called with a progress line before each step.

    Returns
    -------
    dict with ``robot``, ``mode``, ``pairs``, ``samples``, ``free_samples`` (configurations free on
    the meshes found), ``free_drawn`` (configurations drawn to find them),
    ``threads``, ``rows`` (``name``, ``us_per_config``, ``configs``, ``speedup`` = coal's µs per
    configuration over the row's, on the same kind of configurations), ``targets`` (``{all, free}``:
    ``{target, speedup, met}``) and ``checks``: on coal's configurations, collisions coal finds that
    the tier misses (must be 0) and extra ones (0 with ``"meshes"``; hulls that overlap where the
    meshes do not with ``"hulls"``).
    """
    from ..check.exact.tier import MODES

    if mode not in MODES:
        raise InvalidValueError("exact", mode, "one of " + ", ".join(MODES))
    for name, value in (("samples", samples), ("coal_samples", coal_samples)):
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise InvalidValueError(name, value, "a positive integer")
    say = log or (lambda _msg: None)
    q = robot.random_configurations(samples, seed=seed)
    say(f"elcaps checker with the exact tier ({mode})")
    checker = Checker(robot, body, exact=mode)
    shapes_only = Checker(robot, body)
    verdict = checker if mode == "meshes" else Checker(robot, body, exact="meshes")
    say(f"up to {free_samples} configurations free on the meshes (the 'meshes' tier: coal's verdict)")
    found: list[np.ndarray] = []
    drawn, draw = 0, 0
    while sum(len(f) for f in found) < free_samples and drawn < max_draws:
        draw += 1
        batch_q = robot.random_configurations(samples, seed=seed + draw)
        drawn += len(batch_q)
        found.append(batch_q[~np.asarray(verdict.in_collision(batch_q), dtype=bool)])
    q_free = np.ascontiguousarray(np.vstack(found)[:free_samples])
    threads = numba.get_num_threads()
    rows: list[dict[str, Any]] = []
    checks: dict[str, Any] = {}
    gm = mesh_geometry_model(robot, checker.pairs)
    coal_us: dict[str, float] = {}
    hits: dict[str, np.ndarray] = {}
    for kind, batch_q in (("all", q), ("free", q_free)):
        if not len(batch_q):
            continue
        sub = batch_q[:coal_samples]
        say(f"coal on the meshes, {len(sub)} configurations ({kind})")
        wall, coal_hit = coal_collisions(robot, gm, sub)
        coal_us[kind] = wall / len(sub) * 1e6
        rows.append({"name": f"coal meshes computeCollisions (stop at first), 1 thread [{kind}]",
                     "us_per_config": coal_us[kind], "configs": len(sub), "speedup": 1.0})
        say(f"elcaps in_collision, exact={mode}, batch of {len(batch_q)} ({kind})")
        t_exact = best_time(partial(checker.in_collision, batch_q), repeat=2 if mode == "meshes" else 3)[0]
        us = t_exact / len(batch_q) * 1e6
        rows.append({"name": f"elcaps Checker.in_collision exact={mode}, batch ({threads} threads) [{kind}]",
                     "us_per_config": us, "configs": len(batch_q), "speedup": coal_us[kind] / us})
        # the fused pass (filter + hulls in one kernel) the Checker should call
        from ..check import overlap

        fused = overlap.in_collision_hulls if mode == "hulls" else overlap.in_collision_meshes
        fused_hit = fused(checker, batch_q)
        checks[f"{kind}_fused_equals_checker"] = bool(np.array_equal(
            fused_hit, np.asarray(checker.in_collision(batch_q), dtype=bool)))
        t_fused = best_time(partial(fused, checker, batch_q), repeat=3 if mode == "hulls" else 2)[0]
        us = t_fused / len(batch_q) * 1e6
        rows.append({"name": f"elcaps exact={mode} fused pass (check.overlap.{fused.__name__}) [{kind}]",
                     "us_per_config": us, "configs": len(batch_q), "speedup": coal_us[kind] / us})
        single_q = list(batch_q[:SINGLE_SAMPLES])
        say(f"elcaps in_collision(q), exact={mode}, one call per configuration, {len(single_q)} ({kind})")
        t_single = best_time(partial(_one_by_one, checker.in_collision, single_q), repeat=3)[0]
        us = t_single / len(single_q) * 1e6
        rows.append({"name": f"elcaps Checker.in_collision(q) exact={mode}, one call per configuration [{kind}]",
                     "us_per_config": us, "configs": len(single_q), "speedup": coal_us[kind] / us})
        t_shapes = best_time(partial(shapes_only.in_collision, batch_q), repeat=3)[0]
        rows.append({"name": f"elcaps in_collision shapes alone, batch ({threads} threads) [{kind}]",
                     "us_per_config": t_shapes / len(batch_q) * 1e6, "configs": len(batch_q),
                     "speedup": coal_us[kind] / (t_shapes / len(batch_q) * 1e6)})
        hits[kind] = np.asarray(checker.in_collision(sub), dtype=bool)
        checks[f"{kind}_missed_vs_coal"] = int(np.count_nonzero(coal_hit & ~hits[kind]))  # must be 0
        checks[f"{kind}_extra_vs_coal"] = int(np.count_nonzero(hits[kind] & ~coal_hit))  # 0 with meshes
        checks[f"{kind}_coal_collision_fraction"] = float(coal_hit.mean())
        checks[f"{kind}_shapes_collision_fraction"] = float(np.mean(shapes_only.in_collision(sub)))
    targets = {}
    for i, kind in enumerate(("all", "free")):
        best = [r for r in rows if r["name"].startswith("elcaps") and f"exact={mode}" in r["name"]
                and "one call" not in r["name"]  # the targets are for batches
                and r["name"].endswith(f"[{kind}]")]
        row = max(best, key=lambda r: r["speedup"]) if best else None
        target = EXACT_TARGETS[mode][i]
        speedup = row["speedup"] if row else float("nan")
        targets[kind] = {"target": target, "speedup": speedup, "met": bool(speedup >= target),
                         "row": row["name"] if row else None}
    return {"robot": robot.name, "mode": mode, "pairs": checker.n_pairs, "samples": len(q),
            "free_samples": len(q_free), "free_drawn": drawn, "coal_samples": coal_samples,
            "threads": threads, "rows": rows,
            "targets": targets, "checks": checks}
