"""Talos reaches across its own body with pink: elcaps' barrier vs pink's coal barrier vs none (issue 17).

Targets for the right gripper: points on the far (left) side of the torso and the left gripper.
The base is held by a high-cost frame task, the rest of the body by a posture task. Three runs per
target from ``half_sitting``: ``elcaps.integrations.pink.SelfCollisionBarrier`` (shapes, analytic
Jacobians), ``pink.barriers.SelfCollisionBarrier`` on the collision meshes (coal, same active pairs),
and no barrier. Every trajectory is re-checked on the meshes with coal.

    python examples/pink_ik.py [--steps N] [--pairs K] [--targets T]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np
import pink
import pinocchio as pin
from pink.barriers import SelfCollisionBarrier as PinkSelfCollisionBarrier
from pink.exceptions import NoSolutionFound
from pink.tasks import FrameTask, PostureTask

import elcaps
from elcaps.check.exact.tier import ExactTier
from elcaps.integrations.pink import SelfCollisionBarrier
from elcaps.robot.files import shipped_robots_dir

HAND = "gripper_right_base_link"
D_MIN = 0.0  # the shapes enclose the meshes; half_sitting has shape pairs 2 mm apart


def mesh_model(robot: elcaps.Robot, checker: elcaps.Checker) -> pin.GeometryModel:
    gm = robot.collision_model.copy()
    gm.removeAllCollisionPairs()
    for a, b in ExactTier(robot, checker.pairs, mode="meshes").geometry_pairs:
        gm.addCollisionPair(pin.CollisionPair(int(a), int(b)))
    return gm


def mesh_check(robot: elcaps.Robot, gm: pin.GeometryModel, path: np.ndarray) -> tuple[float, int]:
    """Smallest coal mesh distance along the path (0: touching or intersecting) and colliding steps."""
    gd, data = gm.createData(), robot.model.createData()
    smallest, colliding = np.inf, 0
    for q in path:
        colliding += bool(pin.computeCollisions(robot.model, data, gm, gd, q, True))
        pin.computeDistances(robot.model, data, gm, gd, q)
        smallest = min(smallest, min(r.min_distance for r in gd.distanceResults))
    return float(smallest), colliding


def run(robot, checker, gm, target: np.ndarray, kind: str, steps: int, n_pairs: int, dt: float):
    model = robot.model
    q = robot.reference_configuration("half_sitting")
    if kind == "coal":
        config = pink.Configuration(model, model.createData(), q, collision_model=gm,
                                    collision_data=gm.createData())
        barriers = [PinkSelfCollisionBarrier(n_collision_pairs=n_pairs, gain=20.0, d_min=D_MIN)]
    else:
        config = pink.Configuration(model, model.createData(), q)
        barriers = [SelfCollisionBarrier(checker, n_collision_pairs=n_pairs, gain=20.0, d_min=D_MIN)] \
            if kind == "elcaps" else []
    hand = FrameTask(HAND, position_cost=1.0, orientation_cost=0.0)
    hand.set_target(pin.SE3(np.eye(3), target))
    base = FrameTask("base_link", position_cost=100.0, orientation_cost=100.0)
    base.set_target(config.get_transform_frame_to_world("base_link"))
    posture = PostureTask(cost=1e-2)
    posture.set_target(q)
    path, times, failed = [q.copy()], [], 0
    for _ in range(steps):
        t0 = time.perf_counter()
        try:
            v = pink.solve_ik(config, [hand, base, posture], dt, solver="quadprog", barriers=barriers,
                              safety_break=False)
        except NoSolutionFound:
            failed += 1
            break
        q = pin.integrate(model, config.q, v * dt)
        config.update(q)
        times.append(time.perf_counter() - t0)
        path.append(q.copy())
    err = float(np.linalg.norm(config.get_transform_frame_to_world(HAND).translation - target))
    return np.array(path), statistics.median(times) if times else float('nan'), err, failed


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=40, help="IK steps per run (default 40)")
    ap.add_argument("--pairs", type=int, default=20, help="closest pairs per barrier (default 20)")
    ap.add_argument("--targets", type=int, default=2, help="targets, 1 to 3 (default 2)")
    ap.add_argument("--dt", type=float, default=0.02)
    args = ap.parse_args(argv)
    if args.steps < 1 or args.pairs < 1 or not 1 <= args.targets <= 3 or args.dt <= 0:
        ap.error("--steps, --pairs, --dt must be positive and --targets from 1 to 3")
    robot = elcaps.load_robot("talos")
    body = elcaps.BodyModel.load(shipped_robots_dir() / "models" / "talos.json", robot.links)
    checker = elcaps.Checker(robot, body)
    gm = mesh_model(robot, checker)
    data = robot.model.createData()
    home = robot.reference_configuration("half_sitting")
    pin.framesForwardKinematics(robot.model, data, home)

    def where(frame: str) -> np.ndarray:
        return data.oMf[robot.model.getFrameId(frame)].translation.copy()

    torso = where("torso_2_link")
    targets = {"left gripper": where("gripper_left_base_link"),
               "left of torso": torso + np.array([0.05, 0.30, -0.10]),
               "behind-left torso": torso + np.array([-0.15, 0.20, 0.0])}
    rows = []
    for name, target in list(targets.items())[:args.targets]:
        for kind in ("elcaps", "coal", "none"):
            path, step, err, _failed = run(robot, checker, gm, target, kind, args.steps, args.pairs, args.dt)
            dmin, bad = mesh_check(robot, gm, path)
            shapes = float(checker.min_distance(path).min())
            rows.append((name, kind, dmin, bad, shapes, step, err, len(path) - 1))
            print(f"done {name} / {kind}", file=sys.stderr)

    print(f"\nTalos right gripper, {args.steps} steps of {args.dt} s, {args.pairs} closest pairs per barrier, "
          f"d_min {D_MIN} m, quadprog (steps: completed before a QP failure, if any)")
    print(f"{'target':18} {'barrier':7} {'min mesh d [m]':>14} {'colliding steps':>15} "
          f"{'min shape d [m]':>15} {'ms / step':>9} {'reach err [m]':>13} {'steps':>5}")
    for name, kind, dmin, bad, shapes, step, err, done in rows:
        print(f"{name:18} {kind:7} {dmin:14.4f} {bad:15d} {shapes:15.4f} {1e3 * step:9.2f} {err:13.3f} {done:5d}")
    for name in list(targets)[:args.targets]:
        e = next(r for r in rows if r[0] == name and r[1] == "elcaps")
        c = next(r for r in rows if r[0] == name and r[1] == "coal")
        print(f"{name:18} time per step coal / elcaps: {c[5] / e[5]:.1f}x")
    ok = all(r[3] == 0 for r in rows if r[1] == "elcaps")
    print("elcaps barrier: no mesh collision along any trajectory" if ok else
          "elcaps barrier: MESH COLLISION along a trajectory")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
