"""``elcaps check ROBOT``: signed distances and collision flags for configurations."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from ..errors import InvalidValueError
from .common import (
    SHIPPED_HELP,
    add_json_argument,
    add_robot_argument,
    format_table,
    load_robot_from_args,
    model_file,
    print_json,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "check", help="signed distances and collisions of the active pairs for configurations",
        description="Check configurations of ROBOT with a fitted body model: the signed distance of every "
                    "active link pair (metres, negative = penetration) and whether any pair collides.")
    add_robot_argument(p)
    p.add_argument("--model", default=None, metavar="FILE",
                   help="model file (elcaps.model/1); default: fit one now (shapes=auto)" + SHIPPED_HELP)
    group = p.add_mutually_exclusive_group()
    group.add_argument("--q", default=None, metavar="V1,V2,...",
                       help="one configuration: nq comma-separated numbers in Pinocchio order "
                            "(write --q=-0.1,... when the first value is negative)")
    group.add_argument("--random", type=int, default=None, metavar="N",
                       help="N random configurations within the joint limits (default: 5)")
    p.add_argument("--seed", type=int, default=0, help="seed of --random (default: 0)")
    p.add_argument("--method", choices=("exact", "paper"), default="exact",
                   help="collision decision: exact distances (default) or the paper's test")
    p.add_argument("--cutoff", type=float, default=None, metavar="METRES",
                   help="report min(distance, METRES): pairs farther apart are not computed exactly")
    add_json_argument(p)
    p.set_defaults(func=run)


def _parse_q(text: str) -> np.ndarray:
    try:
        return np.array([float(v) for v in text.replace(" ", "").split(",") if v != ""], dtype=np.float64)
    except ValueError:
        raise InvalidValueError("--q", text, "comma-separated numbers") from None


def run(args: argparse.Namespace) -> int:
    from ..body import BodyModel
    from ..checker import Checker

    robot = load_robot_from_args(args)
    if args.q is not None:
        q = _parse_q(args.q)[None, :]
    else:
        n = 5 if args.random is None else args.random
        if n < 1:
            raise InvalidValueError("--random", n, "a positive integer")
        q = robot.random_configurations(n, seed=args.seed)
    q, _ = robot.check_configurations(q)  # bad input fails before any fitting
    if args.cutoff is not None and not np.isfinite(args.cutoff):
        raise InvalidValueError("--cutoff", args.cutoff, "a finite number of metres")
    if args.model:
        body = BodyModel.load(model_file(args.model, robot), robot_links=robot.links)
    else:
        from ..fitting import fit

        if not args.json:
            print(f"fitting {robot.name} (use --model FILE to skip this)...", file=sys.stderr)
        body = fit(robot)
    checker = Checker(robot, body, method=args.method)
    d = checker.distances(q, cutoff=args.cutoff)
    hit = checker.in_collision(q)
    closest = d.argmin(axis=1) if checker.n_pairs else np.zeros(len(q), dtype=int)
    if args.json:
        print_json({
            "robot": robot.name, "method": args.method, "cutoff": args.cutoff, "configurations": q,
            "pairs": [list(p) for p in checker.pairs], "distances": d, "in_collision": hit,
            "min_distance": d.min(axis=1, initial=np.inf),
        })
        return 0
    print(f"{robot.name}: {checker.n_pairs} active pairs, {len(body.shapes)} shapes, method {args.method}")
    rows = []
    for k in range(len(q)):
        row = {"config": k, "in_collision": "yes" if hit[k] else "no"}
        if checker.n_pairs:
            p = closest[k]
            row.update({"min_distance_m": float(d[k, p]), "closest_pair": " - ".join(checker.pairs[p]),
                        "pairs_colliding": int((d[k] < 0).sum())})
        rows.append(row)
    print(format_table(rows))
    return 0
