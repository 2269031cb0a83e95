"""motion_free vs in_collision on the same interpolated configurations as one batch (issue 17).

    python benchmarks/motion.py [--segments M] [--resolution R] [--repeats K]

Prints ns per interpolated configuration for both, and their ratio, for panda and talos (random
segments: many collide early, which is where motion_free saves work).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

import elcaps
from elcaps import motion
from elcaps.robot.files import shipped_robots_dir


def best(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", type=int, default=200)
    ap.add_argument("--resolution", type=float, default=0.05)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    print(f"{'robot':6} {'segments':>8} {'configs':>8} {'free':>5} {'motion_free ns/cfg':>19} "
          f"{'in_collision ns/cfg':>20} {'ratio':>6}")
    for name in ("panda", "talos"):
        robot = elcaps.load_robot(name)
        body = elcaps.BodyModel.load(shipped_robots_dir() / "models" / f"{name}.json", robot.links)
        checker = elcaps.Checker(robot, body)
        Q = robot.random_configurations(2 * args.segments, seed=1)
        q0, q1 = Q[:args.segments], Q[args.segments:]
        if name == "talos":  # around half_sitting: some free segments
            home = robot.reference_configuration("half_sitting")
            q0 = home + 0.3 * (q0 - home)
            q1 = home + 0.3 * (q1 - home)
            q0[:, :7] = q1[:, :7] = home[:7]
        v, n = motion._steps(checker, q0, q1, args.resolution, None)
        seg = np.repeat(np.arange(len(q0)), n + 1)
        k = np.concatenate([np.arange(m + 1) for m in n])
        C = motion.interpolate(robot.model, q0[seg], v[seg], k / n[seg])
        assert np.allclose(C[-1], pin.interpolate(robot.model, q0[-1], q1[-1], 1.0))
        free, _ = motion.motion_free(checker, q0, q1, resolution=args.resolution)
        t_motion = best(lambda c=checker, a=q0, b=q1: motion.motion_free(c, a, b, resolution=args.resolution),
                        args.repeats)
        t_batch = best(lambda c=checker, x=C: c.in_collision(x), args.repeats)
        ns_m, ns_b = 1e9 * t_motion / len(C), 1e9 * t_batch / len(C)
        print(f"{name:6} {len(q0):8d} {len(C):8d} {free.mean():5.0%} {ns_m:19.0f} {ns_b:20.0f} {ns_b / ns_m:5.1f}x")


if __name__ == "__main__":
    main()
