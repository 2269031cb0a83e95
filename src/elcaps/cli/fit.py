"""``elcaps fit ROBOT -o FILE``: fit certified-enclosing shapes to a robot and write the model."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

import numpy as np

from .common import (
    add_json_argument,
    add_robot_argument,
    check_output_file,
    format_table,
    load_robot_from_args,
    non_negative_float,
    non_negative_int,
    positive_int,
    print_json,
    srdf_hint,
)

if TYPE_CHECKING:
    from ..robot.model import Robot

MODES = ("auto", "capsule", "sphere", "ellipsoid", "elliptical_capsule")


def register(sub: argparse._SubParsersAction) -> None:
    from ..fitting.fit import DEFAULT_MAX_OVERSHOOT

    p = sub.add_parser("fit", help="fit shapes to a robot's collision meshes and write the model (JSON)")
    add_robot_argument(p)
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="model file to write (elcaps.model/1 JSON)")
    p.add_argument("--shapes", default="auto", choices=MODES,
                   help="shape kind for every link, or auto: the least-volume kind per link (default: auto)")
    p.add_argument("--margin", type=non_negative_float, default=0.0, metavar="M",
                   help="inflate every shape by M >= 0 metres")
    p.add_argument("--max-overshoot", type=non_negative_float, default=DEFAULT_MAX_OVERSHOOT, metavar="M",
                   help="metres a shape may stand outside its link's convex hull before the link gets "
                        f"several shapes (default: {DEFAULT_MAX_OVERSHOOT})")
    p.add_argument("--max-shapes", type=positive_int, default=4, metavar="N", help="most shapes per link (default: 4)")
    p.add_argument("--keep-clear", choices=("reference", "none"), default="reference",
                   help="keep pairs apart that are apart on the hulls in the SRDF reference postures "
                        "(default: reference)")
    p.add_argument("--refine", type=non_negative_int, default=0, metavar="N",
                   help="rounds of pair-aware refinement on sampled configurations: pairs whose shapes "
                        "collide while their hulls are apart get separating half-spaces and are refitted "
                        "(fewer false positives, more shapes, slower; default: 0)")
    p.add_argument("--refine-samples", type=positive_int, default=None, metavar="N",
                   help="configurations sampled per refinement round (default: 300)")
    p.add_argument("--cover", choices=("hull", "mesh"), default="hull",
                   help="what each link's shapes contain: its convex hull (default; needed by --exact hulls) "
                        "or its mesh, every triangle in one shape (non-convex links get shapes that follow them)")
    add_json_argument(p)
    p.set_defaults(func=run)


def link_rows(robot: Robot, body) -> list[dict]:
    """One row per link: kind(s), shape count, total shape volume, hull volume, ratio."""
    from scipy.spatial import ConvexHull, QhullError

    rows = []
    for link in robot.links:
        shapes = body.shapes_of(link)
        try:
            hull = float(ConvexHull(robot.vertices(link)).volume)
        except (QhullError, ValueError):
            hull = 0.0
        volume = float(sum(s.volume for s in shapes))
        rows.append({"link": link, "shape": "+".join(s.kind for s in shapes), "count": len(shapes),
                     "volume": volume, "hull_volume": hull, "ratio": volume / hull if hull > 0 else None})
    return rows


def run(args: argparse.Namespace) -> int:
    from ..fitting.fit import fit

    output = check_output_file(args.output, "--output")  # before a fit that may take minutes
    robot = load_robot_from_args(args)
    srdf_hint(robot, args)
    extra = {} if args.refine_samples is None else {"refine_samples": args.refine_samples}
    body = fit(robot, shapes=args.shapes, margin=args.margin, max_overshoot=args.max_overshoot,
               max_shapes=args.max_shapes, keep_clear=None if args.keep_clear == "none" else "reference",
               refine=args.refine, progress=not args.json and sys.stderr.isatty(), cover=args.cover, **extra)
    path = body.save(output)
    rows = link_rows(robot, body)
    ratios = [r["ratio"] for r in rows if r["ratio"] is not None]
    median = float(np.median(ratios)) if ratios else None
    if args.json:
        print_json({"robot": robot.name, "model": str(path), "links": rows, "median_ratio": median,
                    "shapes": len(body.shapes), "pairs": len(body.pairs), "fit": body.fit})
        return 0
    print(format_table(rows, ["link", "shape", "volume", "hull_volume", "ratio"]))
    print(f"{robot.name}: {len(body.shapes)} shapes on {len(robot.links)} links, {len(body.pairs)} active pairs, "
          f"median volume / hull volume {median:.3f} (shape volumes summed per link); wrote {path}")
    return 0
