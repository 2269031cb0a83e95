"""Throughput of elcaps against coal (through Pinocchio) and MuJoCo, side by side, in one run.

Usage::

    python benchmarks/throughput.py [ROBOT] [elcaps bench options]   # default ROBOT: talos
    python benchmarks/throughput.py --memory N [ROBOT]                 # peak memory of big batches
    python benchmarks/throughput.py --single [ROBOT ...]               # one call at a time vs coal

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
next to the size of the input and of the output, then ``min_distance`` on all N (streamed:
:mod:`elcaps.check.reductions`) against ``distances(q).min(axis=1)`` on N/5.

The third form prints single-call rows (µs per call, CPU time of the process) for elcaps
(``checker.in_collision(q)``, ``checker.distances(q)``, ``checker.query()``) and coal on the same
capsules through Pinocchio (``computeCollisions`` / ``computeDistances`` per configuration), with
the ratio coal / elcaps.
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
    checker.min_distance(q[:200])
    for name, fn, part in (("in_collision", checker.in_collision, q), ("distances", checker.distances, q[:n // 5]),
                           ("min_distance (streamed)", checker.min_distance, q),
                           ("distances(q).min(axis=1)", lambda x: checker.distances(x).min(axis=1), q[:n // 5])):
        before = _peak_mb()
        t = time.perf_counter()
        out = fn(part)
        seconds = time.perf_counter() - t
        print(f"{robot_name} {name} on {len(part)} configurations: {seconds:.2f} s, peak RSS grew "
              f"{_peak_mb() - before:.0f} MB (input {part.nbytes / 2**20:.0f} MB held before, "
              f"output {out.nbytes / 2**20:.0f} MB), {seconds / len(part) * 1e6:.2f} us per configuration")


def single(robot_name: str, calls: int = 2000) -> None:
    """Single-call rows: elcaps (checker and query) and coal on the same capsules, µs per call."""
    import pinocchio as pin

    from elcaps.check.checker import Checker
    from elcaps.export.geometry_model import to_geometry_model
    from elcaps.fitting import fit
    from elcaps.robot.model import load_robot

    robot = load_robot(robot_name)
    capsules = fit(robot, shapes="capsule", max_overshoot=None, max_shapes=1)
    checker = Checker(robot, capsules)
    query = checker.query()
    gm = to_geometry_model(robot, capsules)
    gd = pin.GeometryData(gm)
    data = robot.model.createData()
    qs = list(robot.random_configurations(calls, seed=7))

    def best(fn) -> float:
        for qk in qs[:50]:
            fn(qk)
        times = []
        for _ in range(5):
            t = time.process_time()
            for qk in qs:
                fn(qk)
            times.append(time.process_time() - t)
        return min(times) / len(qs) * 1e6

    coal_c = best(lambda qk: pin.computeCollisions(robot.model, data, gm, gd, qk, True))
    coal_d = best(lambda qk: pin.computeDistances(robot.model, data, gm, gd, qk))
    rows = [("in_collision(q)", best(checker.in_collision), coal_c),
            ("distances(q)", best(checker.distances), coal_d),
            ("query().in_collision(q)", best(query.in_collision), coal_c),
            ("query().distances(q)", best(query.distances), coal_d)]
    print(f"\n{robot_name}: one configuration per call, {len(qs)} calls, best of 5, process CPU time")
    print(f"{'call':<26} {'elcaps us':>10} {'coal us':>9} {'coal/elcaps':>12}")
    for name, mine, ref in rows:
        print(f"{name:<26} {mine:>10.2f} {ref:>9.2f} {ref / mine:>12.1f}")


if __name__ == "__main__":
    argv = sys.argv[1:]
    if argv[:1] == ["--memory"]:
        memory(argv[2] if len(argv) > 2 else "talos", int(argv[1]))
        sys.exit(0)
    if argv[:1] == ["--single"]:
        for name in argv[1:] or ["panda", "talos"]:
            single(name)
        sys.exit(0)
    from elcaps.cli.main import main

    if not argv or argv[0].startswith("-"):
        argv = ["talos", *argv]
    sys.exit(main(["bench", *argv]))
