"""``elcaps bench ROBOT``: throughput against coal (through Pinocchio) and MuJoCo, side by side."""

from __future__ import annotations

import argparse
import sys

from .common import (
    add_exact_argument,
    add_json_argument,
    add_model_argument,
    add_robot_argument,
    add_seed_argument,
    format_table,
    load_robot_from_args,
    model_file,
    positive_int,
    print_json,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench", help="throughput against coal and MuJoCo, measured side by side",
        description="Time elcaps (batched and single calls), coal through Pinocchio on the meshes and on the "
                    "same fitted shapes, and MuJoCo on the same circular capsules, on the same random "
                    "configurations and active pairs. Prints µs per configuration and the ratio to elcaps.")
    add_robot_argument(p)
    p.add_argument("--samples", type=positive_int, default=10000,
                   help="configurations of the batched rows and of MuJoCo (default: 10000)")
    p.add_argument("--slow-samples", type=positive_int, default=200,
                   help="configurations of the coal rows and of the single-call rows (default: 200)")
    p.add_argument("--mesh-distance-samples", type=positive_int, default=3,
                   help="configurations of coal computeDistances on the meshes (~0.2 s each on Talos; default: 3)")
    add_seed_argument(p, "seed of the configurations, an integer >= 0 (default: 0)")
    p.add_argument("--capsules", default=None, metavar="FILE",
                   help="circular-capsule model (default: fit shapes=capsule, one capsule per link)")
    add_model_argument(p, "second model for the elcaps/coal rows on other shapes (default: fit shapes=auto, one "
                          "shape per link)")
    add_exact_argument(p, "instead: in_collision with the exact tier against coal computeCollisions on the meshes "
                          "(auto fit, one shape per link, or --model), on all configurations and on those free on "
                          "the meshes, with the speed-ups and the issue-15 targets")
    p.add_argument("--coal-samples", type=positive_int, default=1000,
                   help="with --exact: configurations coal runs on, of each kind (default: 1000)")
    p.add_argument("--free-samples", type=positive_int, default=2000,
                   help="with --exact: configurations free on the meshes for the 'free' rows (default: 2000)")
    p.add_argument("--no-shapes", action="store_true", help="skip the rows on the second model")
    p.add_argument("--default-models", action="store_true",
                   help="also the models users get by default (the capsule fit, the one-shape auto fit, the shipped "
                        "model), each against coal on the same shapes, with the speed-ups and the issue-16 targets")
    add_json_argument(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..body import BodyModel
    from ..tools.bench import run_benchmark

    robot = load_robot_from_args(args)

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    def model(path, shapes):
        if path:
            return BodyModel.load(model_file(path, robot), robot_links=robot.links)
        from ..fitting import fit

        log(f"fitting {robot.name} (shapes={shapes}, one shape per link)")
        return fit(robot, shapes=shapes, max_overshoot=None, max_shapes=1)

    if args.exact:
        return _run_exact(args, robot, model(args.model, "auto"), log)
    capsules = model(args.capsules, "capsule")
    shapes = None if args.no_shapes else model(args.model, "auto")
    if shapes is not None and sorted(map(tuple, shapes.pairs)) != sorted(map(tuple, capsules.pairs)):
        shapes = shapes.with_pairs(capsules.pairs)
    models = None
    if args.default_models:
        from ..tools.bench_models import default_models

        models = default_models(robot, capsules.pairs, log)
    result = run_benchmark(robot, capsules, shapes, samples=args.samples, slow_samples=args.slow_samples,
                           mesh_distance_samples=args.mesh_distance_samples, seed=args.seed, log=log, models=models)
    if args.json:
        print_json(result)
        return 0
    print(f"{result['robot']}: {result['pairs']} active pairs ({result['shape_pairs']} shape pairs), "
          f"{result['samples']} configurations, {result['threads']} threads")
    print(format_table([{"name": r["name"], "us_per_config": r["us_per_config"],
                         "ratio_to_elcaps": r["ratio_to_elcaps"], "cpu_us_per_config": r["cpu_us_per_config"],
                         "configs": r["configs"]} for r in result["rows"]]))
    _print_comparisons_and_checks(result)
    return 0


def _run_exact(args: argparse.Namespace, robot, body, log) -> int:
    from ..tools.bench import run_exact_benchmark

    result = run_exact_benchmark(robot, body, args.exact, samples=args.samples, coal_samples=args.coal_samples,
                                 seed=args.seed, free_samples=args.free_samples, log=log)
    if args.json:
        print_json(result)
        return 0
    print(f"{result['robot']}: {result['pairs']} active pairs, exact tier {result['mode']!r}; "
          f"{result['samples']} random configurations; {result['free_samples']} free on the meshes (of "
          f"{result['free_drawn']} drawn); "
          f"coal on the first {result['coal_samples']} of each; {result['threads']} threads")
    print(format_table([{"name": r["name"], "us_per_config": r["us_per_config"], "configs": r["configs"],
                         "coal / row": r["speedup"]} for r in result["rows"]]))
    for kind, t in result["targets"].items():
        print(f"target [{kind}]: coal / elcaps = {t['speedup']:.1f}x ({t['row']}), target >= {t['target']:g}x: "
              f"{'met' if t['met'] else 'NOT met'}")
    _print_comparisons_and_checks(result)
    return 0


def _print_comparisons_and_checks(result: dict) -> None:
    """The speed-ups over coal that have a target (met / NO), then the agreement checks."""
    targeted = [c for c in result.get("comparisons", []) if c.get("met") is not None]
    if targeted:
        print("speed-ups over coal on the same shapes, with their targets:")
        print(format_table([{"model": c["model"], "call": c["call"], "coal / elcaps": c["speedup"],
                             "target": c["target_speedup"] if c["target_speedup"] is not None else "",
                             "met": "yes" if c["met"] else "NO"} for c in targeted]))
    print("checks: " + ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}"
                                 for k, v in result["checks"].items()))
