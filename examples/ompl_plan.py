"""Plan with OMPL's RRTConnect on elcaps, and on coal-on-meshes for comparison (issue 17).

Problems: (a) Panda's 7 arm joints between random elcaps-free configurations; (b) Talos's torso and
both arms from the SRDF's ``half_sitting`` to random elcaps-free postures of those 16 joints (the
rest fixed at ``half_sitting``).

elcaps planner: a ``StateValidityChecker`` calling ``Checker.in_collision(q)`` and a
``MotionValidator`` calling :func:`elcaps.check.motion.motion_free` (``max_step`` metres per check).
coal planner: the same two classes on ``pin.computeCollisions`` over the robot's collision meshes,
with the same active pairs and the same interpolated configurations in the same coarse-to-fine order.
Every elcaps solution path is then re-checked densely on the meshes with coal.

    python examples/ompl_plan.py [--problems N] [--time-limit S] [--seed K] [--max-step M]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou
import pinocchio as pin

import elcaps
from elcaps.check import motion
from elcaps.check.exact.tier import ExactTier
from elcaps.robot.files import shipped_robots_dir


class Problem:
    """A robot, the joints OMPL plans for (the others fixed at ``base``) and both checkers."""

    def __init__(self, name: str, joints: list[str], base: np.ndarray) -> None:
        robot = elcaps.load_robot(name)
        body = elcaps.BodyModel.load(shipped_robots_dir() / "models" / f"{name}.json", robot.links)
        self.name, self.robot = name, robot
        self.checker = elcaps.Checker(robot, body)
        model = robot.model
        self.idx = np.array([model.joints[model.getJointId(j)].idx_q for j in joints], dtype=np.int64)
        self.base = base.copy()
        gm = robot.collision_model.copy()
        gm.removeAllCollisionPairs()
        for a, b in ExactTier(robot, self.checker.pairs, mode="meshes").geometry_pairs:
            gm.addCollisionPair(pin.CollisionPair(int(a), int(b)))
        self.geom_model, self.geom_data = gm, gm.createData()
        self.data = model.createData()

    def full(self, x: np.ndarray) -> np.ndarray:
        q = self.base.copy()
        q[self.idx] = x
        return q

    def mesh_collision(self, q: np.ndarray) -> bool:
        return bool(pin.computeCollisions(self.robot.model, self.data, self.geom_model, self.geom_data, q, True))

    def random_free(self, rng: np.random.Generator, n: int) -> list[np.ndarray]:
        lo, hi = self.robot.lower[self.idx], self.robot.upper[self.idx]
        out: list[np.ndarray] = []
        while len(out) < n:
            x = rng.uniform(lo, hi)
            if not self.checker.in_collision(self.full(x)):
                out.append(x)
        return out


class CountingChecker:
    """The checker, counting the configurations its ``in_collision`` is asked about."""

    def __init__(self, checker: elcaps.Checker, count: list[int]) -> None:
        self._checker, self._count = checker, count
        self.robot, self.body, self.pairs = checker.robot, checker.body, checker.pairs

    def in_collision(self, Q: np.ndarray):
        self._count[0] += 1 if np.ndim(Q) == 1 else len(Q)
        return self._checker.in_collision(Q)

    def distances(self, Q: np.ndarray, cutoff: float | None = None) -> np.ndarray:
        return self._checker.distances(Q, cutoff)


def bisection_order(n: int) -> list[int]:
    """Interior indices 1..n-1 in coarse-to-fine (bisection) order."""
    order, intervals = [], [(0, n)]
    while intervals:
        nxt = []
        for lo, hi in intervals:
            if hi - lo >= 2:
                mid = (lo + hi) // 2
                order.append(mid)
                nxt += [(lo, mid), (mid, hi)]
        intervals = nxt
    return order


def plan_once(problem: Problem, backend: str, start: np.ndarray, goal: np.ndarray, time_limit: float,
              max_step: float):
    """One RRTConnect run; returns (solved, planning seconds, configurations checked, path (K, nq))."""
    dim = len(problem.idx)
    space = ob.RealVectorStateSpace(dim)
    bounds = ob.RealVectorBounds(dim)
    for i, (lo, hi) in enumerate(zip(problem.robot.lower[problem.idx], problem.robot.upper[problem.idx],
                                     strict=True)):
        bounds.setLow(i, float(lo))
        bounds.setHigh(i, float(hi))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    si = ss.getSpaceInformation()
    count = [0]
    checker, model = problem.checker, problem.robot.model

    def to_q(state) -> np.ndarray:
        return problem.full(np.array([state[i] for i in range(dim)]))

    if backend == "elcaps":
        counting = CountingChecker(checker, count)

        def valid(q: np.ndarray) -> bool:
            count[0] += 1
            return not checker.in_collision(q)

        def motion_ok(q0: np.ndarray, q1: np.ndarray) -> bool:
            return bool(motion.motion_free(counting, q0, q1, max_step=max_step)[0])
    else:
        def valid(q: np.ndarray) -> bool:
            count[0] += 1
            return not problem.mesh_collision(q)

        def motion_ok(q0: np.ndarray, q1: np.ndarray) -> bool:
            n = int(motion._steps(checker, q0[None], q1[None], motion.DEFAULT_RESOLUTION, max_step)[1][0])
            for k in [n, *bisection_order(n)]:  # q0 is a state OMPL already holds as valid
                count[0] += 1
                if problem.mesh_collision(pin.interpolate(model, q0, q1, k / n)):
                    return False
            return True

    class Validity(ob.StateValidityChecker):
        def isValid(self, state) -> bool:
            return valid(to_q(state))

    class Motion(ob.MotionValidator):
        def checkMotion(self, s1, s2, *rest) -> bool:
            return motion_ok(to_q(s1), to_q(s2))

    validity, motion_validator = Validity(si), Motion(si)
    ss.setStateValidityChecker(validity)
    si.setMotionValidator(motion_validator)
    s, g = space.allocState(), space.allocState()
    for i in range(dim):
        s[i], g[i] = float(start[i]), float(goal[i])
    ss.setStartAndGoalStates(s, g)
    ss.setPlanner(og.RRTConnect(si))
    t0 = time.perf_counter()
    solved = bool(ss.solve(time_limit)) and ss.haveExactSolutionPath()
    seconds = time.perf_counter() - t0
    path = None
    if solved:
        p = ss.getSolutionPath()
        path = np.array([to_q(p.getState(i)) for i in range(p.getStateCount())])
    return solved, seconds, count[0], path


def mesh_recheck(problem: Problem, path: np.ndarray, step: float) -> tuple[int, int]:
    """Interpolate the path densely (``step`` metres of point motion at most) and count mesh collisions."""
    checker = problem.checker
    q0, q1 = path[:-1], path[1:]
    v, n = motion._steps(checker, q0, q1, motion.DEFAULT_RESOLUTION, step)
    seg = np.repeat(np.arange(len(q0)), n + 1)
    k = np.concatenate([np.arange(m + 1) for m in n])
    Q = motion.interpolate(problem.robot.model, q0[seg], v[seg], k / n[seg])
    return sum(problem.mesh_collision(q) for q in Q), len(Q)


def run(problem: Problem, pairs: list[tuple[np.ndarray, np.ndarray]], time_limit: float, max_step: float,
        recheck_step: float) -> dict:
    stats = {}
    for backend in ("elcaps", "coal"):
        rows = [plan_once(problem, backend, a, b, time_limit, max_step) for a, b in pairs]
        stats[backend] = rows
    bad = checked = 0
    for solved, _, _, path in stats["elcaps"]:
        if solved:
            b, c = mesh_recheck(problem, path, recheck_step)
            bad, checked = bad + b, checked + c
    return {"stats": stats, "mesh_colliding": bad, "mesh_checked": checked}


def summary(rows) -> tuple[float, float, float]:
    ok = [r for r in rows if r[0]]
    rate = len(ok) / len(rows)
    median = statistics.median(r[1] for r in ok) if ok else float("nan")
    per_s = sum(r[2] for r in rows) / sum(r[1] for r in rows)
    return rate, median, per_s


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=3, help="problems per robot (default 3)")
    ap.add_argument("--time-limit", type=float, default=5.0, help="seconds per planning run (default 5)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-step", type=float, default=0.01,
                    help="metres any shape point moves between two checked configurations (default 0.01)")
    ap.add_argument("--robots", default="panda,talos", help="comma-separated: panda, talos")
    args = ap.parse_args(argv)
    if args.problems < 1 or args.time_limit <= 0 or args.max_step <= 0:
        ap.error("--problems, --time-limit and --max-step must be positive")
    ou.setLogLevel(ou.LOG_WARN)
    rng = np.random.default_rng(args.seed)
    results = {}
    for name in args.robots.split(","):
        if name == "panda":
            robot = elcaps.load_robot("panda")
            base = np.clip(robot.neutral(), robot.lower, robot.upper)
            problem = Problem("panda", [f"panda_joint{i}" for i in range(1, 8)], base)
            free = problem.random_free(rng, 2 * args.problems)
            pairs = list(zip(free[::2], free[1::2], strict=True))
        elif name == "talos":
            robot = elcaps.load_robot("talos")
            home = robot.reference_configuration("half_sitting")
            joints = ["torso_1_joint", "torso_2_joint"] + [f"arm_{s}_{i}_joint" for s in ("left", "right")
                                                           for i in range(1, 8)]
            problem = Problem("talos", joints, home)
            start = home[problem.idx]
            pairs = [(start, g) for g in problem.random_free(rng, args.problems)]
        else:
            ap.error(f"unknown robot {name!r} (panda, talos)")
        t0 = time.perf_counter()
        results[name] = run(problem, pairs, args.time_limit, args.max_step, args.max_step / 4)
        print(f"{name}: {len(pairs)} problems in {time.perf_counter() - t0:.1f} s", file=sys.stderr)

    print(f"\nRRTConnect, {args.problems} problems per robot, time limit {args.time_limit} s, "
          f"motion max_step {args.max_step} m, seed {args.seed}")
    print(f"{'robot':6} {'checker':7} {'success':>8} {'median plan [s]':>16} {'checks/s':>11}")
    all_free = True
    for name, res in results.items():
        e, c = summary(res["stats"]["elcaps"]), summary(res["stats"]["coal"])
        print(f"{name:6} {'elcaps':7} {e[0]:8.0%} {e[1]:16.4f} {e[2]:11.0f}")
        print(f"{name:6} {'coal':7} {c[0]:8.0%} {c[1]:16.4f} {c[2]:11.0f}")
        print(f"{name:6} {'ratio':7} {'':8} {c[1] / e[1]:15.1f}x {e[2] / c[2]:10.1f}x   (coal / elcaps time, "
              "elcaps / coal checks/s)")
        print(f"{name:6} elcaps paths re-checked on the meshes: {res['mesh_colliding']} colliding of "
              f"{res['mesh_checked']} states (step {args.max_step / 4} m)")
        all_free &= res["mesh_colliding"] == 0
    sys.stdout.flush()
    sys.stderr.flush()
    code = 0 if all_free else 1
    os._exit(code)  # skip interpreter teardown (the OMPL bindings report spurious leaks at exit)


if __name__ == "__main__":
    sys.exit(main())
