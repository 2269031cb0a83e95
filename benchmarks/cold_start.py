"""Cold start: what a user pays before the first answer, from an empty numba cache, and warm.

Usage::

    python benchmarks/cold_start.py [--repeat N] [ROBOT ...]     # default: panda, N = 1
    python benchmarks/cold_start.py --demo [--repeat N] [ROBOT]  # ``elcaps demo`` (default: talos)
    python benchmarks/cold_start.py --warmup [ROBOT]             # ``elcaps warmup``, then the steps
    python benchmarks/cold_start.py --wheel WHEEL [--demo] [ROBOT ...]   # a fresh install of WHEEL

Each robot runs twice in a fresh Python process with the same throw-away cache directory
(``NUMBA_CACHE_DIR``): the first run starts from an empty cache (cold, as after ``pip install``),
the second finds what the first compiled (warm). Each run times the four steps a new user meets
(``fit``, ``Checker(...)``, the first ``distances`` and the first ``in_collision``) and prints
them side by side, wall time and the process's CPU time (compiling is single-threaded, so CPU
time is the figure a loaded machine distorts least), with the cold/warm ratio. With
``--repeat N`` each of the two runs is made N times (a new empty cache for each cold one) and
the best is printed. Nothing is reused from the caller's own cache. With ``--demo``, each of the
two processes runs the whole ``elcaps demo`` (its output in a throw-away folder); wall time and
the child's CPU time are printed. With ``--warmup``, the first process runs ``elcaps warmup``
from an empty cache and the second the four steps after it. With ``--wheel WHEEL`` (a wheel from
``pip wheel . --no-deps``), each cold run is a fresh install: the wheel unpacked into a new folder,
first on ``PYTHONPATH``, ``NUMBA_CACHE_DIR`` unset, so numba reads the kernels the wheel ships in
its ``__pycache__`` folders (setup.py, docs/cold_start.md) and nothing else; the warm run is a
second process on the same folder.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
import zipfile

HEADER = f"{'cold s':>9} {'warm s':>9} {'cold/warm':>10} {'cold CPU':>9} {'warm CPU':>9} {'cold/warm':>10}"
STEPS = ("import", "load_robot", "fit", "Checker", "first distances", "first in_collision")

_CHILD = r"""
import json, sys, time, warnings
warnings.simplefilter("ignore")
times = {}
def step(name, fn):
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    times[name] = (time.perf_counter() - t, time.process_time() - c)
    return out
elcaps = step("import", lambda: __import__("elcaps"))
robot = step("load_robot", lambda: elcaps.load_robot(sys.argv[1]))
body = step("fit", lambda: elcaps.fit(robot))
checker = step("Checker", lambda: elcaps.Checker(robot, body))
q = robot.random_configurations(4, seed=0)
step("first distances", lambda: checker.distances(q[0]))
step("first in_collision", lambda: checker.in_collision(q[1]))
times["file"] = elcaps.__file__
print(json.dumps(times))
"""

_CLI = "import sys; from elcaps.cli.main import main; sys.exit(main(sys.argv[1:]))"


def _env(cache_dir: str | None, site: str | None) -> dict[str, str]:
    """The child's environment: numba's cache in ``cache_dir`` (None: the package's own
    ``__pycache__`` folders) and, with ``site``, the package imported from that folder."""
    env = dict(os.environ)
    env.pop("NUMBA_CACHE_DIR", None)
    if cache_dir is not None:  # an empty cache: nothing copied from the package's shipped kernels
        env["NUMBA_CACHE_DIR"] = cache_dir
        env["ELCAPS_SHIPPED_KERNELS"] = "0"
    if site is not None:
        env["PYTHONPATH"] = os.pathsep.join([site, *filter(None, [os.environ.get("PYTHONPATH")])])
    return env


def run_once(robot: str, cache_dir: str | None, site: str | None = None) -> dict[str, tuple[float, float]]:
    """(wall s, CPU s) per step of one fresh process (numba's cache and package as in :func:`_env`)."""
    out = subprocess.run([sys.executable, "-c", _CHILD, robot], env=_env(cache_dir, site), capture_output=True,
                         text=True)
    if out.returncode != 0:
        raise SystemExit(f"cold_start: the child process for {robot} failed:\n{out.stderr}")
    times = json.loads(out.stdout.strip().splitlines()[-1])
    where = times.pop("file")
    if site is not None and not where.startswith(site):
        raise SystemExit(f"cold_start: the child imported elcaps from {where}, not from the unpacked wheel {site}")
    return {k: tuple(v) for k, v in times.items()}


def cli_once(args: list[str], cache_dir: str | None, site: str | None = None) -> tuple[float, float]:
    """(wall s, CPU s of the child) of one fresh process running ``elcaps ARGS``."""
    env = _env(cache_dir, site)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", _CLI, *args], env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise SystemExit(f"cold_start: elcaps {' '.join(args)} failed:\n{out.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def _best(runs: list[dict[str, tuple[float, float]]]) -> dict[str, tuple[float, float]]:
    return {k: (min(r[k][0] for r in runs), min(r[k][1] for r in runs)) for k in runs[0]}


def _load() -> str:
    return "load average " + ", ".join(f"{x:.1f}" for x in os.getloadavg()) + f" on {os.cpu_count()} cores"


def _row(name: str, c: tuple[float, float], w: tuple[float, float]) -> str:
    return (f"{name:<20} {c[0]:>9.2f} {w[0]:>9.3f} {c[0] / max(w[0], 1e-9):>10.1f}"
            f" {c[1]:>9.2f} {w[1]:>9.3f} {c[1] / max(w[1], 1e-9):>10.1f}")


def _unpacked(wheel: str, folder: str) -> str:
    """``folder`` holding ``wheel``'s files as pip installs them (new file times), for ``PYTHONPATH``."""
    with zipfile.ZipFile(wheel) as z:
        z.extractall(folder)
    return folder


def steps(robot: str, repeat: int, wheel: str | None = None) -> None:
    """Print cold and warm wall / CPU time per step on ``robot`` (best of ``repeat``)."""
    colds, warms = [], []
    for i in range(repeat):
        with tempfile.TemporaryDirectory(prefix="elcaps-cold-") as tmp:
            site = _unpacked(wheel, tmp) if wheel else None
            cache = None if wheel else tmp
            colds.append(run_once(robot, cache, site))
            warms.append(run_once(robot, cache, site))
        print(f"run {i + 1}/{repeat}: cold {json.dumps(colds[-1])}; warm {json.dumps(warms[-1])}", file=sys.stderr,
              flush=True)
    cold, warm = _best(colds), _best(warms)
    what = (f"cold: fresh install of {os.path.basename(wheel)}, its shipped kernels only" if wheel
            else "cold: empty numba cache")
    print(f"\n{robot} ({what}; warm: second process, same cache; best of {repeat}; {_load()})")
    print(f"{'step':<20} {HEADER}")
    for name in STEPS:
        print(_row(name, cold[name], warm[name]))
    four = STEPS[2:]
    tc = (sum(cold[k][0] for k in four), sum(cold[k][1] for k in four))
    tw = (sum(warm[k][0] for k in four), sum(warm[k][1] for k in four))
    print(_row("four steps", tc, tw))
    tc = (sum(v[0] for v in cold.values()), sum(v[1] for v in cold.values()))
    tw = (sum(v[0] for v in warm.values()), sum(v[1] for v in warm.values()))
    print(_row("total", tc, tw))


def demo(robot: str, repeat: int, wheel: str | None = None) -> None:
    """Print the cold and warm wall / CPU time of ``elcaps demo`` on ``robot`` (best of ``repeat``)."""
    colds, warms = [], []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory(prefix="elcaps-cold-") as tmp, \
                tempfile.TemporaryDirectory(prefix="elcaps-demo-") as out:
            site = _unpacked(wheel, tmp) if wheel else None
            cache = None if wheel else tmp
            colds.append(cli_once(["demo", "--robot", robot, "--out", os.path.join(out, "cold")], cache, site))
            warms.append(cli_once(["demo", "--robot", robot, "--out", os.path.join(out, "warm")], cache, site))
        print(f"run {len(colds)}/{repeat}: cold {colds[-1]}, warm {warms[-1]} (wall s, CPU s)", file=sys.stderr,
              flush=True)
    cold = (min(c[0] for c in colds), min(c[1] for c in colds))
    warm = (min(w[0] for w in warms), min(w[1] for w in warms))
    what = f"cold: fresh install of {os.path.basename(wheel)}" if wheel else "cold: empty numba cache"
    print(f"\nelcaps demo --robot {robot} ({what}; process wall time and CPU time; best of {repeat}; {_load()})")
    print(f"{'':<20} {HEADER}")
    print(_row("elcaps demo", cold, warm))


def after_warmup(robot: str) -> None:
    """Print ``elcaps warmup`` from an empty cache, then the four steps in a fresh process after it."""
    with tempfile.TemporaryDirectory(prefix="elcaps-cold-") as cache:
        wu = cli_once(["warmup"], cache)
        warm = run_once(robot, cache)
    print(f"\nelcaps warmup from an empty cache: {wu[0]:.1f} s wall, {wu[1]:.1f} s CPU ({_load()})")
    print(f"then {robot} in a fresh process (s):")
    for name in STEPS:
        print(f"{name:<20} {warm[name][0]:>9.3f} wall {warm[name][1]:>9.3f} CPU")
    print(f"{'four steps':<20} {sum(warm[k][0] for k in STEPS[2:]):>9.3f} wall")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="cold_start.py", description=__doc__.split("\n\n")[0])
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--demo", action="store_true", help="time the whole `elcaps demo` (default robot: talos)")
    mode.add_argument("--warmup", action="store_true", help="`elcaps warmup` from an empty cache, then the steps")
    parser.add_argument("--repeat", type=int, default=1, metavar="N", help="runs per measurement, best kept")
    parser.add_argument("--wheel", metavar="WHEEL", help="each cold run a fresh install of this wheel")
    parser.add_argument("robots", nargs="*", metavar="ROBOT", help="known robot name or URDF path (default: panda)")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error(f"--repeat: expected an integer >= 1, got {args.repeat}")
    wheel = os.path.abspath(args.wheel) if args.wheel else None
    if (args.demo or args.warmup) and len(args.robots) > 1:
        parser.error("--demo and --warmup take one ROBOT")
    if args.demo:
        demo(args.robots[0] if args.robots else "talos", args.repeat, wheel)
    elif args.warmup:
        after_warmup(args.robots[0] if args.robots else "panda")
    else:
        for robot in args.robots or ["panda"]:
            steps(robot, args.repeat, wheel)


if __name__ == "__main__":
    main()
