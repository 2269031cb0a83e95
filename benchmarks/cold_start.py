"""Cold start: what a user pays before the first answer, from an empty numba cache, and warm.

Usage::

    python benchmarks/cold_start.py [ROBOT ...]        # default: panda
    python benchmarks/cold_start.py --demo [ROBOT]     # wall time of ``elcaps demo`` (default: talos)

Each robot runs twice in a fresh Python process with the same throw-away cache directory
(``NUMBA_CACHE_DIR``): the first run starts from an empty cache (cold, as after ``pip install``),
the second finds what the first compiled (warm). Each run times the four steps a new user meets
(``fit``, ``Checker(...)``, the first ``distances`` and the first ``in_collision``) and prints
them side by side, with the cold/warm ratio. Nothing is reused from the caller's own cache.
With ``--demo``, each of the two processes runs the whole ``elcaps demo`` (its output in a
throw-away folder) and the wall time of the process is printed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

STEPS = ("import", "load_robot", "fit", "Checker", "first distances", "first in_collision")

_CHILD = r"""
import json, sys, time
t = time.perf_counter()
import elcaps
times = {"import": time.perf_counter() - t}
def step(name, fn):
    t = time.perf_counter()
    out = fn()
    times[name] = time.perf_counter() - t
    return out
robot = step("load_robot", lambda: elcaps.load_robot(sys.argv[1]))
body = step("fit", lambda: elcaps.fit(robot))
checker = step("Checker", lambda: elcaps.Checker(robot, body))
q = robot.random_configurations(4, seed=0)
step("first distances", lambda: checker.distances(q[0]))
step("first in_collision", lambda: checker.in_collision(q[1]))
print(json.dumps(times))
"""


def run_once(robot: str, cache_dir: str) -> dict[str, float]:
    """Seconds per step of one fresh process using ``cache_dir`` as numba's cache."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", _CHILD, robot], env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"cold_start: the child process for {robot} failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


_DEMO = "import sys; from elcaps.cli.main import main; sys.exit(main(sys.argv[1:]))"


def demo_once(robot: str, cache_dir: str, out_dir: str) -> float:
    """Wall seconds of one fresh process running ``elcaps demo --robot ROBOT``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    t = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", _DEMO, "demo", "--robot", robot, "--out", out_dir], env=env,
                         capture_output=True, text=True)
    seconds = time.perf_counter() - t
    if out.returncode != 0:
        raise SystemExit(f"cold_start: elcaps demo on {robot} failed:\n{out.stderr}")
    return seconds


def demo(robot: str) -> None:
    """Print the cold and warm wall time of ``elcaps demo`` on ``robot``."""
    with tempfile.TemporaryDirectory(prefix="elcaps-cold-") as cache, \
            tempfile.TemporaryDirectory(prefix="elcaps-demo-") as out:
        cold = demo_once(robot, cache, os.path.join(out, "cold"))
        warm = demo_once(robot, cache, os.path.join(out, "warm"))
    print(f"\nelcaps demo --robot {robot} (wall time of the process)")
    print(f"{'cold s':>9} {'warm s':>9} {'cold/warm':>10}")
    print(f"{cold:>9.1f} {warm:>9.1f} {cold / warm:>10.1f}")


def main(argv: list[str] | None = None) -> None:
    args = argv if argv is not None else sys.argv[1:]
    if args[:1] == ["--demo"]:
        demo(args[1] if len(args) > 1 else "talos")
        return
    robots = args or ["panda"]
    for robot in robots:
        with tempfile.TemporaryDirectory(prefix="elcaps-cold-") as cache:
            cold = run_once(robot, cache)
            warm = run_once(robot, cache)
        print(f"\n{robot} (cold: empty numba cache; warm: second process, same cache)")
        print(f"{'step':<20} {'cold s':>9} {'warm s':>9} {'cold/warm':>10}")
        for name in STEPS:
            c, w = cold[name], warm[name]
            print(f"{name:<20} {c:>9.2f} {w:>9.3f} {c / max(w, 1e-9):>10.1f}")
        tc, tw = sum(cold.values()), sum(warm.values())
        print(f"{'total':<20} {tc:>9.2f} {tw:>9.3f} {tc / max(tw, 1e-9):>10.1f}")


if __name__ == "__main__":
    main()
