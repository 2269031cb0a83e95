"""``elcaps export ROBOT --model FILE --to urdf|mjcf|srdf -o OUT``: the fitted model in other formats."""

from __future__ import annotations

import argparse
from typing import Any

from .common import (
    add_json_argument,
    add_model_argument,
    add_robot_argument,
    body_from_args,
    check_output_file,
    int_between,
    load_robot_from_args,
    print_json,
)

FORMATS = ("urdf", "mjcf", "srdf")


_subdivisions = int_between(1, 5, "an integer from 1 to 5")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "export", help="write the fitted model as a URDF, an MJCF or an SRDF",
        description="Export a fitted model: urdf = the robot's URDF with each link's collision elements "
                    "replaced by its shapes (capsule = cylinder + two spheres; ellipsoids and elliptical "
                    "capsules as enclosing convex meshes in OUT_meshes/); mjcf = a MuJoCo model with native "
                    "geoms and the active pairs; srdf = the pairs the model does not check, disabled.")
    add_robot_argument(p)
    add_model_argument(p)
    p.add_argument("--to", required=True, choices=FORMATS, help="output format")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="file to write")
    p.add_argument("--capsule-tags", action="store_true",
                   help="urdf: write <capsule radius length> instead of a cylinder and two spheres "
                        "(for parsers that read it; Pinocchio and yourdfpy do not)")
    p.add_argument("--subdivisions", type=_subdivisions, default=3, metavar="N",
                   help="icosphere subdivisions of the enclosing meshes, 1 to 5 (default 3: within 0.455%% "
                        "of the largest semi-axis)")
    add_json_argument(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:

    output = check_output_file(args.output, "--output")
    robot = load_robot_from_args(args)
    body = body_from_args(args, robot)
    out: dict[str, Any] = {"robot": robot.name, "to": args.to, "shapes": len(body.shapes),
                              "pairs": len(body.pairs)}
    if args.to == "urdf":
        from ..export.urdf import export_urdf

        res = export_urdf(robot, body, output, capsule_tags=args.capsule_tags, subdivisions=args.subdivisions)
        out.update({"output": str(res.urdf), "meshes": [str(m) for m in res.meshes],
                    "max_mesh_tolerance_m": max(res.tolerance.values(), default=0.0)})
    elif args.to == "mjcf":
        from ..export.geometry_model import shape_tolerances
        from ..export.mjcf import export_mjcf

        out.update({"output": str(export_mjcf(robot, body, output, args.subdivisions)),
                    "max_mesh_tolerance_m": max(shape_tolerances(body, args.subdivisions), default=0.0)})
    else:
        from ..export.srdf import export_srdf, inactive_pairs

        out.update({"output": str(export_srdf(robot, body, output)), "disabled": len(inactive_pairs(robot, body))})
    if args.json:
        print_json(out)
        return 0
    print(f"wrote {out['output']} ({args.to}: {len(body.shapes)} shapes on {len(body.links)} links, "
          f"{len(body.pairs)} active pairs)")
    if out.get("meshes"):
        print(f"wrote {len(out['meshes'])} enclosing meshes in {res.meshes[0].parent}")
    if out.get("max_mesh_tolerance_m"):
        print(f"meshed shapes enclose their shape within {out['max_mesh_tolerance_m'] * 1e3:.3g} mm at most")
    return 0
