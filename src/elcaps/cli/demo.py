"""``elcaps demo``: the main job on Talos — fit, check a batch, short validation, a table and a picture."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import numpy as np

from .common import (
    add_exact_argument,
    add_json_argument,
    add_seed_argument,
    check_output_dir,
    format_table,
    positive_int,
    print_json,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="the main job on Talos: fit, check a batch, short validation, a picture")
    p.add_argument("--robot", default="talos", help="robot to run the demo on (default: talos)")
    p.add_argument("--samples", type=positive_int, default=10_000, help="configurations checked in one batch (10000)")
    p.add_argument("--validate-samples", type=positive_int, default=1000,
                   help="configurations compared with coal on the meshes (1000)")
    add_seed_argument(p, "seed of the random configurations, an integer >= 0")
    p.add_argument("--out", default="elcaps-demo", metavar="DIR",
                   help="folder for the fitted model and the picture (default: ./elcaps-demo)")
    add_exact_argument(p, "exact tier for the pairs the shapes cannot clear: each geometry's convex hull (default) "
                          "or coal on the meshes", default="hulls")
    p.add_argument("--no-picture", action="store_true", help="skip the picture")
    add_json_argument(p)
    p.set_defaults(func=run)


def _say(args: argparse.Namespace, text: str) -> None:
    if not args.json:
        print(text, flush=True)


def _posture(robot) -> tuple[str, np.ndarray]:
    refs = robot.reference_configurations()
    for name in ("half_sitting", "standing", "home", *refs):
        if name in refs:
            return name, refs[name]
    return "neutral", robot.neutral()


def run(args: argparse.Namespace) -> int:
    from ..check.checker import Checker
    from ..fitting import fit
    from ..robot.model import load_robot
    from ..validation.validate import validate_models
    from .validate import free_rejection_lines

    out_dir = check_output_dir(args.out, "--out")  # before the fit, not at the first write
    out: dict[str, Any] = {}
    robot = load_robot(args.robot)
    n_vertices = sum(len(robot.vertices(link)) for link in robot.links)
    _say(args, f"[1/5] {robot.name}: {robot.urdf_path.name}, nq={robot.nq}, {len(robot.links)} links with "
               f"collision geometry, {n_vertices} vertices")
    out.update(robot=robot.name, nq=robot.nq, links=len(robot.links), vertices=n_vertices)

    t0 = time.perf_counter()
    body = fit(robot, shapes="auto")
    fit_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    capsules = fit(robot, shapes="capsule", pairs=body.pairs)
    capsule_fit_s = time.perf_counter() - t0
    model_path = body.save(out_dir / f"{robot.name}.json")
    kinds: dict[str, int] = {}
    for s in body.shapes:
        kinds[s.shape.kind] = kinds.get(s.shape.kind, 0) + 1
    _say(args, f"[2/5] fitted {len(body.shapes)} shapes ({', '.join(f'{v} {k}' for k, v in sorted(kinds.items()))})"
               f" in {fit_s:.1f} s, {len(body.pairs)} active pairs; wrote {model_path}")
    out.update(model=str(model_path), shapes=kinds, pairs=len(body.pairs), fit_seconds=fit_s,
               capsule_fit_seconds=capsule_fit_s)

    checker = Checker(robot, body)
    exact = Checker(robot, body, exact=args.exact)
    Q = robot.random_configurations(args.samples, seed=args.seed)
    # compile / load the cached kernels before timing: small batches run on the calling thread,
    # large ones through the parallel kernels, so warm up both
    for warm in (Q[:2], Q[:256]):
        checker.distances(warm)
        checker.in_collision(warm)
        exact.in_collision(warm)
    t0 = time.perf_counter()
    D = checker.distances(Q)
    dist_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    hits = np.asarray(checker.in_collision(Q), dtype=bool)
    coll_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    exact_hits = np.asarray(exact.in_collision(Q), dtype=bool)
    exact_s = time.perf_counter() - t0
    name, q_post = _posture(robot)
    post_min = float(checker.min_distance(q_post))
    closest = body.pairs[int(np.argmin(checker.distances(q_post)))]
    _say(args, f"[3/5] checked {args.samples} random configurations: distances "
               f"{dist_s / args.samples * 1e6:.2f} µs/config, in_collision {coll_s / args.samples * 1e6:.2f} µs/config "
               f"(shapes alone), {exact_s / args.samples * 1e6:.2f} µs/config with the exact tier ({args.exact})")
    _say(args, f"      {name}: {'IN COLLISION' if post_min < 0 else 'collision-free'}, closest pair "
               f"{closest[0]} – {closest[1]} at {post_min * 1000:.1f} mm")
    out.update(check={"configurations": args.samples, "us_per_config_distances": dist_s / args.samples * 1e6,
                      "us_per_config_in_collision": coll_s / args.samples * 1e6,
                      "us_per_config_in_collision_exact": exact_s / args.samples * 1e6, "exact": args.exact,
                      "collision_fraction": float(hits.mean()), "collision_fraction_exact": float(exact_hits.mean()),
                      "min_distance_median": float(np.median(D.min(1)))},
               posture={"name": name, "min_distance": post_min, "closest_pair": list(closest),
                        "in_collision": post_min < 0})

    _say(args, f"[4/5] validating against coal on the meshes ({args.validate_samples} configurations)…")
    result = validate_models(robot, {"auto": body, "capsule": capsules}, samples=args.validate_samples,
                             seed=args.seed + 1, distance_samples=min(50, args.validate_samples),
                             progress=not args.json and sys.stderr.isatty(), exact=args.exact)
    rows = []
    for fit_name, v in result.fits.items():
        rows.append({"fit": fit_name, "false negatives": v.false_negatives, "false positives": v.false_positives,
                     "FP rate": f"{v.false_positive_rate:.2%}", "enclosure": f"{v.enclosure:.2%}",
                     "gap median [mm]": v.gap_median * 1000, "gap p95 [mm]": v.gap_p95 * 1000})
    fn, fp, tp, tn = result.fits["auto"].config_counts
    _say(args, f"      coal on the meshes: {(fn + tp) / (fn + fp + tp + tn):.1%} of these configurations in "
               f"self-collision. Free rejection (configurations free on the meshes called colliding):")
    for line in free_rejection_lines(result):
        _say(args, "      " + line)
    _say(args, "      per (configuration, pair) sample, shapes alone:")
    _say(args, format_table(rows))
    out["free_rejection"] = {k: {"shapes": f.free_rejection, "exact": f.exact_free_rejection,
                                 "free_configurations": f.free_configs} for k, f in result.fits.items()}
    out["validation"] = {k: {kk: vv for kk, vv in f.to_dict().items() if kk != "pairs"}
                         for k, f in result.fits.items()}
    out["validation_passed"] = result.passed

    if not args.no_picture:
        from ..tools.render import render

        picture = render(robot, body, q_post, out_dir / f"{robot.name}.png",
                         title=f"{robot.name} ({name}): fitted shapes over collision meshes")
        out["picture"] = str(picture)
        _say(args, f"[5/5] picture of the fitted shapes in {name}: {picture}")
    if args.json:
        print_json(out)
    elif not result.passed:
        print("validation FAILED: a real collision was missed or a vertex lies outside its shapes", file=sys.stderr)
    return 0 if result.passed else 1
