"""The exact tier against coal on the meshes, side by side in one run (ratios, issue 15 part 1).

Usage::

    python benchmarks/exact_tier.py [ROBOT] [N] [N_SLOW]     # defaults: talos 10000 1000

Rows, each as µs per configuration and as coal's time divided by the row's time (higher = faster
than coal):

- coal: ``pin.computeCollisions(..., stop_at_first=True)`` on the meshes, all the robot's default
  pairs (887 on Talos), one configuration at a time (one thread);
- ``ExactTier.in_collision`` with *all* pairs flagged and with the flags an overlap filter gives
  (``Checker(robot, fit(robot)).distances(Q, cutoff=1e-9) <= 0``), for ``"hulls"`` (compiled,
  all cores) and ``"meshes"`` (coal per flagged pair, one thread);
- "filter + tier": the filter's own time added (what ``Checker(..., exact=...)`` will cost);
- the same on the configurations whose meshes are free (coal has to test every pair there).

coal and ``"hulls"`` run on the N configurations; ``"meshes"`` with all pairs flagged (Python over
887 pairs) on the first N_SLOW.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import pinocchio as pin


def _time(fn, *args, repeat: int = 1) -> float:
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn(*args)
        best = min(best, time.perf_counter() - t)
    return best


def main(robot_name: str = "talos", n: int = 10_000, n_slow: int = 1000) -> None:
    import numba

    from elcaps import Checker, fit, load_robot
    from elcaps.check.exact import ExactTier

    robot = load_robot(robot_name)
    t0 = time.perf_counter()
    body = fit(robot)
    checker = Checker(robot, body)
    pairs = checker.pairs
    print(f"{robot_name}: {len(pairs)} pairs, fit in {time.perf_counter() - t0:.0f} s; "
          f"numba threads {numba.get_num_threads()}")
    hulls = ExactTier(robot, pairs, "hulls")
    meshes = ExactTier(robot, pairs, "meshes")
    Q = robot.random_configurations(n, seed=2024)

    # coal on the meshes, stop at first, exactly the same pairs
    gm, gd = meshes._geom_model, pin.GeometryData(meshes._geom_model)
    data = robot.model.createData()
    coal_hit = np.zeros(n, dtype=bool)

    def run_coal(rows: np.ndarray) -> None:
        for i in rows:
            coal_hit[i] = pin.computeCollisions(robot.model, data, gm, gd, Q[i], True)

    everything = np.arange(n)
    t_coal = _time(run_coal, everything) / n
    free = np.flatnonzero(~coal_hit)
    t_coal_free = _time(run_coal, free) / max(len(free), 1)
    print(f"meshes collide in {100 * coal_hit.mean():.1f} % of {n} configurations; {len(free)} free")

    # the overlap filter's flags
    checker.distances(Q[:50], cutoff=1e-9)  # warm-up
    t_filter = _time(checker.distances, Q, 1e-9) / n
    flags = checker.distances(Q, cutoff=1e-9) <= 0
    t_filter_free = _time(checker.distances, Q[free], 1e-9) / max(len(free), 1)
    print(f"filter flags {flags.sum(axis=1).mean():.1f} pairs per configuration "
          f"({flags[free].sum(axis=1).mean():.1f} on the free ones)")
    all_flags = np.ones_like(flags)

    # warm-up of the compiled kernels
    hulls.in_collision(Q[:20], all_flags[:20])
    meshes.in_collision(Q[:2], flags[:2])

    rows: list[tuple[str, float, float]] = [("coal computeCollisions (meshes, stop at first)", t_coal, t_coal)]
    verdict: dict[str, np.ndarray] = {}
    for label, tier, m in (("hulls", hulls, n), ("meshes", meshes, n)):
        for flag_name, F in (("all pairs flagged", all_flags), ("filter flags", flags)):
            count = m if not (label == "meshes" and flag_name == "all pairs flagged") else min(n, n_slow)
            part = slice(0, count)
            t = _time(tier.in_collision, Q[part], F[part], repeat=2 if label == "hulls" else 1) / count
            verdict[label, flag_name] = tier.in_collision(Q[part], F[part])
            rows.append((f"{label}, {flag_name} ({count} configurations)", t, t_coal))
            if flag_name == "filter flags":
                rows.append((f"{label}, filter + tier", t + t_filter, t_coal))
    rows.append(("-- on the configurations free on the meshes --", np.nan, np.nan))
    rows.append(("coal computeCollisions (free: every pair tested)", t_coal_free, t_coal_free))
    Qf = Q[free]
    for label, tier in (("hulls", hulls), ("meshes", meshes)):
        for flag_name, F in (("all pairs flagged", all_flags[free]), ("filter flags", flags[free])):
            slow = label == "meshes" and flag_name == "all pairs flagged"
            count = min(len(free), n_slow) if slow else len(free)
            t = _time(tier.in_collision, Qf[:count], F[:count]) / max(count, 1)
            rows.append((f"{label}, {flag_name} ({count} free configurations)", t, t_coal_free))
            if flag_name == "filter flags":
                rows.append((f"{label}, filter + tier", t + t_filter_free, t_coal_free))

    print(f"\n{'row':<62} {'us/config':>10} {'coal / row':>11}")
    for name, t, ref in rows:
        if np.isnan(t):
            print(name)
            continue
        print(f"{name:<62} {1e6 * t:>10.2f} {ref / t:>10.1f}x")
    # the verdicts (meshes: exactly coal's; hulls: never fewer collisions than the meshes)
    for key, v in verdict.items():
        k = len(v)
        agree = np.mean(v == coal_hit[:k])
        extra, missed = int((v & ~coal_hit[:k]).sum()), int((~v & coal_hit[:k]).sum())
        print(f"{key[0]}, {key[1]}: agrees with coal on {100 * agree:.2f} % of {k} configurations"
              f"; collides where coal does not on {extra}, misses {missed}")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(args[0] if args else "talos", int(args[1]) if len(args) > 1 else 10_000,
         int(args[2]) if len(args) > 2 else 1000)
