"""Is this configuration free? Timed where planners ask it: on configurations free on the shapes.

    python benchmarks/free_configurations.py [--samples N] [--seed S] [--repeats K] [ROBOT:MODEL ...]

Random configurations of a humanoid nearly always collide (the legs and arms cross), and a checker
answers those after a pair or two. A planner's states and edge checks are mostly free, where every
pair has to be cleared: that is the cost this script measures. Per ``ROBOT:MODEL`` (``MODEL`` is
``shipped`` or ``auto``; default ``talos:shipped talos:auto panda:shipped``) it draws configurations
that move the planning joints of the OMPL example (``examples/ompl_plan.py``: Talos's torso and arms
from ``half_sitting``, Panda's arm), keeps ``N`` that elcaps calls free, and times on exactly those,
side by side in one run:

- elcaps ``Checker.in_collision``: one call per configuration, and batched (all threads);
- coal through Pinocchio on the same shapes (``elcaps.export.to_geometry_model``) and on the
  meshes, ``computeCollisions(stop_at_first=True)``, one configuration per call.

It prints µs per configuration and each row's time over elcaps' one-call and batched times (for the
coal rows: how many times faster elcaps is).
"""

from __future__ import annotations

import argparse
import sys
import warnings

import numba
import numpy as np

import elcaps
from elcaps.export.geometry_model import to_geometry_model
from elcaps.robot.files import shipped_robots_dir
from elcaps.tools.bench_coal import coal_collisions, mesh_geometry_model
from elcaps.tools.bench_timing import best_time

PLANNING_JOINTS = {
    "talos": ["torso_1_joint", "torso_2_joint"]
    + [f"arm_{side}_{i}_joint" for side in ("left", "right") for i in range(1, 8)],
    "panda": [f"panda_joint{i}" for i in range(1, 8)],
}


def best(fn, repeats: int) -> float:
    """Smallest wall seconds of ``repeats`` runs (after a warm-up run)."""
    return best_time(fn, repeats)[0]


def free_configurations(robot, checker: elcaps.Checker, n: int, seed: int) -> np.ndarray:
    """``n`` configurations that move the planning joints from the reference posture and that
    ``checker`` calls free (``(n, nq)``)."""
    model = robot.model
    references = robot.reference_configurations()
    base = references["half_sitting"] if "half_sitting" in references else np.clip(robot.neutral(), robot.lower,
                                                                                     robot.upper)
    idx = np.array([model.joints[model.getJointId(j)].idx_q for j in PLANNING_JOINTS[robot.name]])
    rng = np.random.default_rng(seed)
    found: list[np.ndarray] = []
    for _ in range(200):
        Q = np.repeat(base[None], 4000, axis=0)
        Q[:, idx] = rng.uniform(robot.lower[idx], robot.upper[idx], size=(len(Q), len(idx)))
        found.append(Q[~checker.in_collision(Q)])
        if sum(len(f) for f in found) >= n:
            break
    return np.ascontiguousarray(np.vstack(found)[:n])


def measure(name: str, which: str, n: int, seed: int, repeats: int) -> list[tuple[str, float]]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = elcaps.load_robot(name)
    if which == "shipped":
        body = elcaps.BodyModel.load(shipped_robots_dir() / "models" / f"{name}.json", robot=robot)
    else:
        body = elcaps.fit(robot, max_overshoot=None, max_shapes=1)
    checker = elcaps.Checker(robot, body)
    Q = free_configurations(robot, checker, n, seed)
    rows = list(Q)
    checker.in_collision(rows[0])
    single = best(lambda: [checker.in_collision(q) for q in rows], repeats) / len(Q) * 1e6
    batch = best(lambda: checker.in_collision(Q), repeats) / len(Q) * 1e6
    shapes_wall, shapes_hit = coal_collisions(robot, to_geometry_model(robot, body), Q)
    mesh_wall, _ = coal_collisions(robot, mesh_geometry_model(robot, checker.pairs), Q)
    print(f"\n{name}, {which} model ({len(body.shapes)} shapes, {len(checker.plan.collision_pairs.a)} shape "
          f"pairs, {checker.n_pairs} link pairs), {len(Q)} configurations free on the shapes "
          f"(coal on the same shapes calls {int(shapes_hit.sum())} colliding: its shapes are tessellated)")
    out = [("elcaps in_collision(q), one call per configuration", single),
           (f"elcaps in_collision(Q), batch ({numba.get_num_threads()} threads)", batch),
           ("coal on the same shapes, computeCollisions (stop at first)", shapes_wall / len(Q) * 1e6),
           ("coal on the meshes, computeCollisions (stop at first)", mesh_wall / len(Q) * 1e6)]
    print(f"{'row':62} {'µs/config':>10} {'/ elcaps one':>12} {'/ elcaps batch':>14}")
    for label, us in out:
        print(f"{label:62} {us:10.2f} {us / single:12.2f} {us / batch:14.2f}")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("specs", nargs="*", default=["talos:shipped", "talos:auto", "panda:shipped"],
                    help="ROBOT:MODEL, MODEL shipped or auto (robots: " + ", ".join(PLANNING_JOINTS) + ")")
    ap.add_argument("--samples", type=int, default=300, help="free configurations per robot (default 300)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    for spec in args.specs:
        name, _, which = spec.partition(":")
        if name not in PLANNING_JOINTS or which not in ("shipped", "auto"):
            ap.error(f"{spec!r}: expected ROBOT:MODEL with ROBOT in {sorted(PLANNING_JOINTS)}, MODEL shipped or auto")
        measure(name, which, args.samples, args.seed, args.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())
