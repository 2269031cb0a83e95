"""Throughput of elcaps against coal (through Pinocchio) and MuJoCo, side by side, in one run.

Usage::

    python benchmarks/throughput.py [ROBOT] [elcaps bench options]   # default ROBOT: talos
    python benchmarks/throughput.py --memory N [ROBOT]                 # peak memory of big batches

The first form is ``elcaps bench ROBOT`` (both run :func:`elcaps.tools.bench.run_benchmark`): µs per
configuration of

(a) coal on the original meshes through Pinocchio (computeCollisions; computeDistances on a few),
(b) coal on the same fitted shapes through Pinocchio (capsules natively, elliptical capsules as
    coal.Convex hulls),
(c) MuJoCo on the same circular capsules (mj_kinematics + mj_collision, exactly the active pairs),
(d) elcaps, batched (10,000 configurations, all cores and one thread) and one call at a time,

with each row's ratio to the matching elcaps batched row.

The second form times ``in_collision`` on N configurations and ``distances`` on N/5 (circular
capsules, one per link) and prints how much the peak resident memory grew during each call,
next to the size of the input and of the output.
"""

from __future__ import annotations

import resource
import sys
import time


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def memory(robot_name: str, n: int) -> None:
    from elcaps.check.checker import Checker
    from elcaps.fitting import fit
    from elcaps.robot.model import load_robot

    robot = load_robot(robot_name)
    checker = Checker(robot, fit(robot, shapes="capsule", max_overshoot=None, max_shapes=1))
    q = robot.random_configurations(n, seed=5)
    checker.in_collision(q[:200])
    checker.distances(q[:200])
    for name, fn, part in (("in_collision", checker.in_collision, q), ("distances", checker.distances, q[:n // 5])):
        before = _peak_mb()
        t = time.perf_counter()
        out = fn(part)
        seconds = time.perf_counter() - t
        print(f"{robot_name} {name} on {len(part)} configurations: {seconds:.2f} s, peak RSS grew "
              f"{_peak_mb() - before:.0f} MB (input {part.nbytes / 2**20:.0f} MB held before, "
              f"output {out.nbytes / 2**20:.0f} MB)")


if __name__ == "__main__":
    argv = sys.argv[1:]
    if argv[:1] == ["--memory"]:
        memory(argv[2] if len(argv) > 2 else "talos", int(argv[1]))
        sys.exit(0)
    from elcaps.cli.main import main

    if not argv or argv[0].startswith("-"):
        argv = ["talos", *argv]
    sys.exit(main(["bench", *argv]))
