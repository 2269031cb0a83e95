"""The rows of one model in ``elcaps bench``: elcaps batched and one call at a time against coal
on the same shapes through Pinocchio, and the speed-ups over coal with their targets."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numba
import numpy as np

from ..check.checker import Checker
from ..export.geometry_model import to_geometry_model
from .bench_coal import coal_link_distances, pin_loop
from .bench_models import BenchModel
from .bench_timing import best_time, per_call, row

if TYPE_CHECKING:
    from ..robot.model import Robot

CUTOFF = 0.05  # m, the cutoff of the distances(cutoff=...) row: a typical collision-avoidance margin


def key_of(label: str) -> str:
    """The check-key prefix of a model label (``"auto, one shape per link"`` -> ``"auto"``)."""
    return label.split(",")[0].replace(" ", "_")


def model_rows(robot: Robot, model: BenchModel, q: np.ndarray, qd: np.ndarray, slow: np.ndarray,
               single_targets_us: dict[str, float] | None = None
               ) -> tuple[Checker, list[dict[str, Any]], list[dict[str, Any]], dict[str, Any]]:
    """Time ``model`` side by side with coal on the same shapes and pairs.

    Parameters
    ----------
    q : (N, nq) configurations of the batched ``in_collision`` row.
    qd : (M, nq) configurations of the batched distance rows.
    slow : (S, nq) configurations of the coal rows and of the one-call-at-a-time rows.
    single_targets_us : µs a single call must take at most, by query (``distances``, ``in_collision``).

    Returns
    -------
    ``(checker, rows, comparisons, checks)``: the rows (``ratio_to_elcaps`` = the row's µs over the
    elcaps batched row of the same query), one comparison per elcaps row against coal (``model``,
    ``call``, ``elcaps_us``, ``coal_us``, ``speedup`` = coal / elcaps, ``target_speedup``,
    ``target_us``, ``met``), and the checks (collision fraction, largest |elcaps - coal| distance).
    """
    tag = f" [{model.label}]"
    threads = numba.get_num_threads()
    checker = Checker(robot, model.body)
    query = checker.query()
    t_d = best_time(lambda: checker.distances(qd))
    t_c = best_time(lambda: checker.in_collision(q))
    rd, rc = t_d[0] / len(qd) * 1e6, t_c[0] / len(q) * 1e6
    elcaps = {
        ("distances", f"batch of {len(qd)} ({threads} threads)"): row(
            f"elcaps distances, batch of {len(qd)} ({threads} threads){tag}", t_d, len(qd), rd),
        ("in_collision", f"batch of {len(q)} ({threads} threads)"): row(
            f"elcaps in_collision, batch of {len(q)} ({threads} threads){tag}", t_c, len(q), rc),
    }
    rows = list(elcaps.values())
    rows.append(row(f"elcaps distances(cutoff={CUTOFF:g} m), batch of {len(qd)}{tag}",
                    best_time(lambda: checker.distances(qd, cutoff=CUTOFF)), len(qd), rd))
    for what, fn, ref, prefix in (("distances", checker.distances, rd, ""),
                                  ("in_collision", checker.in_collision, rc, ""),
                                  ("distances", query.distances, rd, "query()."),
                                  ("in_collision", query.in_collision, rc, "query().")):
        call = f"{prefix}{what}(q), one call per configuration"
        elcaps[(what, call)] = row(f"elcaps {call}{tag}", best_time(per_call(fn, slow), repeat=5), len(slow), ref)
        rows.append(elcaps[(what, call)])

    gm = to_geometry_model(robot, model.body)
    coal = {}
    for what, label in (("distances", "computeDistances"), ("in_collision", "computeCollisions (stop at first)")):
        timing = best_time(pin_loop(robot, gm, slow, distances=what == "distances"), repeat=2)
        coal[what] = row(f"coal via Pinocchio, {label}{tag}", timing, len(slow), rd if what == "distances" else rc)
        rows.append(coal[what])

    comparisons = []
    for (what, call), r in elcaps.items():
        batched = call.startswith("batch")
        target = (model.targets[0 if what == "distances" else 1] if model.targets else None) if batched else 1.0
        target_us = None if batched or single_targets_us is None else single_targets_us.get(what)
        speedup = coal[what]["us_per_config"] / r["us_per_config"]
        met = (target is None or speedup >= target) and (target_us is None or r["us_per_config"] <= target_us)
        comparisons.append({"model": model.label, "call": f"{what}, {call}" if batched else call,
                            "elcaps_us": r["us_per_config"], "coal_us": coal[what]["us_per_config"],
                            "speedup": speedup, "target_speedup": target, "target_us": target_us,
                            "met": bool(met) if target is not None or target_us is not None else None})

    key = key_of(model.label)
    few = slow[:20]
    diff = np.abs(coal_link_distances(robot, gm, checker.pairs, few) - checker.distances(few))
    checks = {f"{key}_collision_fraction": float(np.mean(checker.in_collision(q))),
              f"{key}_coal_max_abs_diff_m": float(diff.max()),
              f"{key}_shapes": len(model.body.shapes), f"{key}_shape_pairs": checker.n_shape_pairs}
    return checker, rows, comparisons, checks
