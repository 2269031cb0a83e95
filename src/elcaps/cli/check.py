"""``elcaps check ROBOT``: signed distances and collision flags for configurations."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from .common import (
    add_exact_argument,
    add_json_argument,
    add_model_argument,
    add_robot_argument,
    add_seed_argument,
    body_from_args,
    format_table,
    load_robot_from_args,
    model_file,
    non_negative_float,
    positive_int,
    print_json,
)
from .configurations import add_configuration_arguments, configurations_from_args


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "check", help="signed distances and collisions of the active pairs for configurations",
        description="Check configurations of ROBOT with a fitted body model: the signed distance of every "
                    "active link pair (metres, negative = penetration) and whether any pair collides.")
    add_robot_argument(p)
    add_model_argument(p)
    group = p.add_mutually_exclusive_group()
    add_configuration_arguments(p, group)
    group.add_argument("--random", type=positive_int, default=None, metavar="N",
                       help="N random configurations within the joint limits (default: 5)")
    add_seed_argument(p, "seed of --random, an integer >= 0 (default: 0)")
    p.add_argument("--method", choices=("exact", "paper"), default="exact",
                   help="collision decision: exact distances (default) or the paper's test")
    p.add_argument("--cutoff", type=non_negative_float, default=None, metavar="METRES",
                   help="report min(distance, METRES), METRES >= 0: pairs farther apart are not computed "
                        "exactly")
    add_exact_argument(p, "decide the pairs the shapes cannot clear on each geometry's convex hull or on the "
                          "meshes (coal); default: the shapes alone")
    add_json_argument(p)
    p.set_defaults(func=run)


def active_pairs(robot, body, args: argparse.Namespace) -> tuple[list[tuple[str, str]], str]:
    """The pairs ``check`` uses and where they come from, in words.

    ``--srdf FILE`` given: the SRDF's matrix (``elcaps.robot.structure.default_pairs``: every link pair minus
    the adjacent, the rigid and the SRDF's ``<disable_collisions>``), whatever the model holds;
    otherwise the model's own pairs (those it was fitted with).
    """
    if args.srdf is not None:
        from ..robot.structure import default_pairs

        pairs = default_pairs(robot)
        held = f"the model holds {len(body.pairs)}" if args.model else "the model was fitted with them"
        return pairs, (f"from the SRDF {args.srdf}: all link pairs minus adjacent, rigid and its "
                       f"disable_collisions; {held}")
    if args.model:
        return [tuple(p) for p in body.pairs], f"the model's, from {model_file(args.model, robot)}"
    srdf = f"the SRDF {robot.srdf_path}" if robot.srdf_path is not None else "no SRDF"
    return [tuple(p) for p in body.pairs], f"the default pairs fitted now ({srdf})"


def run(args: argparse.Namespace) -> int:
    from ..check.checker import Checker

    robot = load_robot_from_args(args)
    q = configurations_from_args(robot, args)
    if q is None:
        q = robot.random_configurations(5 if args.random is None else args.random, seed=args.seed)
    q, _ = robot.check_configurations(q)  # bad input fails before any fitting
    if args.random is None:
        warn_outside_limits(robot, q)
    body = body_from_args(args, robot, hint=True)
    pairs, source = active_pairs(robot, body, args)
    if sorted(pairs) != sorted(map(tuple, body.pairs)):
        body = body.with_pairs(pairs)
    checker = Checker(robot, body, method=args.method, exact=args.exact)
    d = checker.distances(q, cutoff=args.cutoff)
    hit = np.asarray(checker.in_collision(q), dtype=bool)
    colliding = np.asarray(checker.colliding_pairs(q), dtype=bool).reshape(len(q), -1)
    closest = d.argmin(axis=1) if checker.n_pairs else np.zeros(len(q), dtype=int)
    if args.json:
        print_json({
            "robot": robot.name, "method": args.method, "exact": args.exact, "cutoff": args.cutoff,
            "configurations": q,
            "pairs": [list(p) for p in checker.pairs], "pairs_source": source, "distances": d,
            "in_collision": hit, "min_distance": d.min(axis=1, initial=np.inf),
        })
        return 0
    print(f"{robot.name}: checking {checker.n_pairs} active link pairs ({source}), {len(body.shapes)} shapes, "
          f"method {args.method}" + (f", exact tier {args.exact}" if args.exact else ""))
    rows = []
    for k in range(len(q)):
        row: dict[str, object] = {"config": k, "in_collision": "yes" if hit[k] else "no"}
        if checker.n_pairs:
            p = closest[k]
            row.update({"min_distance_m": float(d[k, p]), "closest_pair": " - ".join(checker.pairs[p]),
                        "pairs_colliding": int(colliding[k].sum())})
        rows.append(row)
    print(format_table(rows))
    print(summary_line(checker, d, hit))
    return 0


def warn_outside_limits(robot, q: np.ndarray) -> None:
    """One line on stderr when given configurations ``q (N, nq)`` leave the joint limits: they are
    still checked (the shapes do not depend on the limits), but a planner would not reach them."""
    outside = robot.outside_limits(q)
    if not outside.any():
        return
    k, i = (int(v) for v in np.argwhere(outside)[0])
    more = int(outside.sum()) - 1
    print(f"elcaps check: warning: configuration {k}: q[{i}] = {q[k, i]:.6g} is outside the limits "
          f"[{robot.lower[i]:.6g}, {robot.upper[i]:.6g}] of {robot.joint_of_coordinate(i)}"
          + (f" ({more} more coordinate{'s' * (more != 1)} outside)" if more else "")
          + "; checked anyway", file=sys.stderr)


def summary_line(checker, d: np.ndarray, hit: np.ndarray) -> str:
    """``N configurations, K colliding; closest pair A - B at D m (configuration k)``."""
    text = f"{len(d)} configuration{'s' * (len(d) != 1)}, {int(np.sum(hit))} colliding"
    if checker.n_pairs and len(d):
        k, p = np.unravel_index(int(np.argmin(d)), d.shape)
        text += f"; closest pair {' - '.join(checker.pairs[p])} at {d[k, p]:.4g} m (configuration {k})"
    return text
