"""Before / after: the checker's batched rows of two source trees of elcaps, side by side, as ratios.

Usage::

    git worktree add /tmp/elcaps-base <commit>
    python benchmarks/compare_trees.py --base /tmp/elcaps-base/src [--head src] [--rounds 3] [--robots panda talos]

Each round runs one fresh process per tree, alternating (base, head, base, head, ...), so a change
of the machine's load hits both. A process loads each robot and its shipped model (the head tree's
``robots/models/ROBOT.json``, the same file for both trees), draws 5000 configurations (seed 0) and
times ``Checker.distances(Q)`` and ``Checker.in_collision(Q)`` on 2 threads and on 1, the best of
``--repeat`` calls after one untimed call (compiling, or loading numba's cache). With ``--free``, also
``in_collision`` on 300 configurations free on the shapes (drawn by ``free_configurations.py``), batched
on one thread and one call each. Printed: per row the
best µs per configuration of each tree over the rounds, the ratio head / base, and every round's
figure (their spread is the noise to read the ratio against).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

WORKER = r"""
import json, sys, time, warnings
warnings.simplefilter("ignore")
import numba
import elcaps
robots, models, repeat = sys.argv[1].split(","), sys.argv[2], int(sys.argv[3])
free_from = sys.argv[4]  # the benchmarks/ folder whose free_configurations.py draws free configurations, or ""
out = {}
for name in robots:
    robot = elcaps.load_robot(name)
    checker = elcaps.Checker(robot, elcaps.BodyModel.load(f"{models}/{name}.json"))
    Q = robot.random_configurations(5000, seed=0)
    for threads in (2, 1):
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        for what, fn in (("distances", checker.distances), ("in_collision", checker.in_collision)):
            fn(Q)
            best = float("inf")
            for _ in range(repeat):
                t0 = time.perf_counter()
                fn(Q)
                best = min(best, time.perf_counter() - t0)
            out[f"{name} {what}, batch of 5000 ({threads} thread{'s' if threads > 1 else ''})"] = best / len(Q) * 1e6
    if free_from:  # configurations free on the shapes, where every pair is cleared (benchmarks/free_configurations.py)
        sys.path.insert(0, free_from)
        from free_configurations import free_configurations
        F = free_configurations(robot, checker, 300, 0)
        numba.set_num_threads(1)
        for what, fn in (("in_collision, 300 free, batch (1 thread)", lambda: checker.in_collision(F)),
                         ("in_collision(q), 300 free, one call each", lambda: [checker.in_collision(q) for q in F])):
            fn()
            best = float("inf")
            for _ in range(max(1, repeat // 10)):
                t0 = time.perf_counter()
                fn()
                best = min(best, time.perf_counter() - t0)
            out[f"{name} {what}"] = best / len(F) * 1e6
print(json.dumps(out))
"""


def run_tree(src: str, robots: list[str], repeat: int, free: bool = False) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=src)
    done = subprocess.run([sys.executable, "-c", WORKER, ",".join(robots), str(ROOT / "robots" / "models"),
                           str(repeat), str(ROOT / "benchmarks") if free else ""], env=env, check=True,
                          capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", required=True, help="the src/ folder of the tree to compare against")
    parser.add_argument("--head", default=str(ROOT / "src"), help="the src/ folder of the new tree (default: this one)")
    parser.add_argument("--robots", nargs="+", default=["panda", "talos"])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeat", type=int, default=40, help="timed calls per row and process (best kept)")
    parser.add_argument("--free", action="store_true",
                        help="also time in_collision on 300 configurations free on the shapes (one thread; "
                             "benchmarks/free_configurations.py draws them; robots with planning joints there)")
    args = parser.parse_args()
    runs: dict[str, dict[str, list[float]]] = {"base": {}, "head": {}}
    for r in range(args.rounds):
        for side, src in (("base", args.base), ("head", args.head)):
            for row, us in run_tree(src, args.robots, args.repeat, args.free).items():
                runs[side].setdefault(row, []).append(us)
            print(f"round {r + 1}/{args.rounds}: {side} done", file=sys.stderr, flush=True)
    print(f"best µs per configuration over {args.rounds} rounds; head = {args.head}, base = {args.base}")
    print(f"{'row':<44}{'base µs':>10}{'head µs':>10}{'head/base':>11}  rounds (base | head)")
    for row, base in runs["base"].items():
        head = runs["head"][row]
        print(f"{row:<44}{min(base):>10.3f}{min(head):>10.3f}{min(head) / min(base):>11.2f}  "
              f"{' '.join(f'{x:.3f}' for x in base)} | {' '.join(f'{x:.3f}' for x in head)}")


if __name__ == "__main__":
    main()
