"""``elcaps validate ROBOT``: the fitted shapes against coal on the meshes (exit 1 on a missed collision)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from .common import (
    add_exact_argument,
    add_json_argument,
    add_model_argument,
    add_robot_argument,
    add_seed_argument,
    check_output_dir,
    format_table,
    model_file,
    non_negative_int,
    positive_int,
    print_json,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "validate", help="compare the fitted shapes with coal on the collision meshes",
        description="Draw seeded random configurations and compare the shapes' collisions and distances with "
                    "coal on the robot's collision meshes (and their convex hulls), for the chosen fit and the "
                    "circular-capsule fit. Leads with the free rejection (configurations free on the meshes that "
                    "the shapes reject). Exit status 1 if a collision is missed (a false negative on an active pair, "
                    "or a "
                    "collision on the meshes of a switched-off pair not in contact by design) or an "
                    "enclosure failure is found.")
    add_robot_argument(p)  # also --accept-srdf: follow the SRDF exactly and do not fail on its switched-off pairs
    add_model_argument(p, "model file to validate (default: fit one, auto)")
    p.add_argument("--samples", type=positive_int, default=5000, metavar="N",
                   help="random configurations (default 5000)")
    add_seed_argument(p, "seed of the configurations (default 0)", metavar="S")
    p.add_argument("--distance-samples", type=non_negative_int, default=500, metavar="M",
                   help="configurations with distances against the meshes' convex hulls (default 500)")
    p.add_argument("--mesh-distance-samples", type=non_negative_int, default=0, metavar="K",
                   help="configurations with distances against the meshes themselves (slow; default 0)")
    add_exact_argument(p, "also measure the checker with its exact tier (flagged pairs decided on each geometry's "
                          "convex hull, or by coal on the meshes): free rejection next to the shapes alone")
    p.add_argument("--no-capsule", action="store_true", help="skip the circular-capsule comparison fit")
    p.add_argument("--report", default=None, metavar="DIR",
                   help="write validation.md, validation.json and PNG charts into DIR")
    p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")
    add_json_argument(p)
    from .scale_args import add_scale_arguments

    add_scale_arguments(p)
    p.set_defaults(func=run)


def run_sharded(args: argparse.Namespace, options, robot, models, fit_seconds) -> tuple[Any, dict[str, Any]]:
    """``validate --workers N / --scheduler ADDRESS / --checkpoint DIR [--resume] / --shard-size N``: the
    same validation cut into shards (:mod:`elcaps.scale`), on this process or Dask workers; the
    driver fits the models once and sends them by value. Returns (ValidationResult, sharding info)."""
    from ..scale import run as run_shards
    from ..scale import validation_job

    job = validation_job(robot, models, args.samples, args.seed, distance_samples=args.distance_samples,
                         mesh_distance_samples=args.mesh_distance_samples, exact=args.exact,
                         accept_disabled=args.accept_srdf, package_dirs=args.package_dir, fit_seconds=fit_seconds)
    done = run_shards(job, args.samples, args.seed, progress=not args.no_progress, **options.kwargs())
    result = job.result(done.merged, elapsed=done.seconds, shard_size=done.shard_size)
    return result, {"shards": done.shards, "computed": done.computed, "resumed": done.resumed}


def run(args: argparse.Namespace) -> int:
    from ..body import BodyModel
    from ..validation.validate import fit_models, validate_models
    from .scale_args import scale_options

    options = scale_options(args)
    if args.report:
        check_output_dir(args.report, "--report")
    from ..robot.model import load_robot

    robot = load_robot(args.robot, package_dirs=args.package_dir, srdf=args.srdf, accept_srdf=args.accept_srdf)
    from .common import srdf_hint

    srdf_hint(robot, args)
    body = BodyModel.load(model_file(args.model, robot), robot_links=robot.links) if args.model else None
    models, fit_seconds = fit_models(robot, body, capsule=not args.no_capsule)
    sharding: dict[str, Any] | None = None
    if options is None:
        result = validate_models(robot, models, samples=args.samples, seed=args.seed,
                                 distance_samples=args.distance_samples,
                                 mesh_distance_samples=args.mesh_distance_samples, progress=not args.no_progress,
                                 fit_seconds=fit_seconds, accept_disabled=args.accept_srdf, exact=args.exact)
    else:
        result, sharding = run_sharded(args, options, robot, models, fit_seconds)
    doc = result.to_dict()
    if sharding is not None:
        doc["sharding"] = sharding
    if args.report:
        from ..validation.report import write_report

        paths = write_report(result, args.report)
        doc["report"] = {k: str(v) for k, v in paths.items()}
    if args.json:
        print_json(doc)
    else:
        print(f"{result.robot}: {result.samples} configurations (seed {result.seed}), {len(result.pairs)} pairs, "
              f"hull distances on {result.distance_samples}; meshes collide in "
              f"{100 * result.mesh_collision_rate:.3f}% of pair samples; {result.seconds['total']:.1f} s")
        if sharding is not None:
            print(f"sharded: {sharding['shards']} shards of {result.shard_size} ({sharding['computed']} computed, "
                  f"{sharding['resumed']} resumed)")
        for line in free_rejection_lines(result):
            print(line)
        rows = []
        for name, f in doc["fits"].items():
            rows.append({
                "fit": name, "passed": "yes" if f["passed"] else "NO",
                "free rejection %": _pct(f["free_rejection"]),
                **({f"with {args.exact} %": _pct(f["exact"]["free_rejection"])} if args.exact else {}),
                "FN": f["false_negatives"],
                "missed (off pairs)": f["missed_switched_off"],
                "FP": f["false_positives"], "FP rate %": 100 * f["false_positive_rate"], "TP": f["true_positives"],
                "enclosure %": 100 * f["enclosure"],
                "gap median mm": 1e3 * f["gap_median"] if f["gap_median"] is not None else "-",
                "gap p95 mm": 1e3 * f["gap_p95"] if f["gap_p95"] is not None else "-",
                "config FP rate %": 100 * f["configurations"]["false_positive_rate"],
            })
        print(format_table(rows))
        for line in switched_off_lines(result):
            print(line)
        for name, f in result.fits.items():
            if not f.passed:
                print(f"{name}: FAILED: {f.false_negatives} false negatives, {f.missed_switched_off} configurations "
                      f"with a collision through a switched-off pair"
                      f"{' (accepted)' if f.accept_disabled else ''}, {f.vertices_outside} vertices outside "
                      f"their shapes, {f.distance_violations} distances above the hull distance", file=sys.stderr)
        if args.report:
            print(f"report: {doc['report']['markdown']}")
    return 0 if result.passed else 1


def _pct(v) -> str | float:
    return "-" if v is None or v != v else 100 * v


def free_rejection_lines(result) -> list[str]:
    """Free rejection of every fit, with the pairs responsible (text lines)."""
    out = []
    for name, f in result.fits.items():
        if not f.free_configs:
            out.append(f"free rejection, {name}: no configuration is free on the meshes")
            continue
        out.append(f"free rejection, {name}: {f.free_rejected} of {f.free_configs} configurations free on the "
                   f"meshes are called colliding by the shapes alone ({100 * f.free_rejection:.1f} %)"
                   + _by(f.free_rejection_pairs))
        if f.always_overlapping:
            out.append(f"  shapes overlapping in every configuration while the meshes never collide ({name}): "
                       + ", ".join(f"{a}–{b} ({100 * r['overlap']:.0f} %{_hulls_note(r, result)})"
                                   for r in f.always_overlapping for a, b in [r["pair"]]))
            if any((r.get("hulls_intersect") or 0.0) >= 0.99 for r in f.always_overlapping):
                out.append("  where the convex hulls intersect in every configuration too, no shapes that contain the "
                           "hulls can keep the pair apart, nor can --exact hulls: shapes fitted with --cover mesh need "
                           "not contain them, and --exact meshes decides on the meshes themselves")
        if f.exact is not None:
            out.append(f"free rejection, {name} + exact tier ({f.exact}): {f.exact_free_rejected} of "
                       f"{f.free_configs} ({100 * f.exact_free_rejection:.1f} %)" + _by(f.exact_free_rejection_pairs)
                       + f"; {f.exact_false_negatives} missed collisions"
                       + (f" ({f.exact_coal_tolerance} more where coal calls meshes colliding whose hulls are "
                          f"< 1e-5 m apart: coal's tolerance)" if f.exact_coal_tolerance else ""))
    return out


def _hulls_note(row: dict, result) -> str:
    """"; convex hulls intersect in … of the N configurations with hull distances" for an always-overlapping pair."""
    share = row.get("hulls_intersect")
    if share is None:
        return ""
    return f"; convex hulls intersect in {100 * share:.0f} % of the {result.distance_samples} with hull distances"


def _by(rows) -> str:
    pairs = ", ".join(f"{r['pair'][0]}–{r['pair'][1]} {r['jointly']} ({r['alone']} alone)" for r in rows[:5])
    return f"; by {pairs}" if pairs else ""


def switched_off_lines(result) -> list[str]:
    """The switched-off pairs' collisions on the meshes (text lines)."""
    off = result.switched_off
    if off is None:
        return []
    missed, design = off.rows(False), off.rows(True)
    out = [f"switched-off pairs: {len(off.pairs)} (not checked); on the meshes, one not in contact by design "
           f"collides in {off.rest_configs} of {off.samples} configurations"
           + (" (accepted: --accept-srdf)" if result.accept_disabled and off.rest_configs else "")]
    for r in missed[:8]:
        out.append(f"  MISSED {r['pair'][0]} – {r['pair'][1]}: {r['collisions']} ({100 * r['rate']:.2f} %)")
    if len(missed) > 8:
        out.append(f"  … {len(missed) - 8} more")
    every = sum(r["every_sample"] for r in design)
    out.append(f"switched-off pairs in contact by design (parent–child, rigid, at the robot's reference "
               f"posture, or colliding in ≥ 99.9 % of configurations; not a failure): {len(design)} collide "
               f"({every} in every configuration)")
    return out
