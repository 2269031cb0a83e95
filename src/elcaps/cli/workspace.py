"""``elcaps workspace``: the paper's case study, the self-collision-free workspace of an arm."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from .common import (
    SHIPPED_HELP,
    add_json_argument,
    add_robot_argument,
    check_output_dir,
    format_table,
    model_file,
    positive_float,
    print_json,
)

if TYPE_CHECKING:
    from ..robot.model import Robot

PAPER = "paper-humanoid"
PAPER_REDUCTION = 2.5  # percent, the paper's Section IV-A


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "workspace", help="the paper's case study: self-collision-free arm workspace, elliptical vs circular torso",
        description="Cycle an arm's joints over their ranges, drop the configurations in self-collision, map "
                    "the wrist to a 2 cm grid and count the points, for the elliptical torso and a circular "
                    "one. Default: the paper's humanoid, right arm.")
    add_robot_argument(p, optional=True, default=PAPER)
    p.add_argument("--step", type=positive_float, default=5.0, metavar="DEG",
                   help="joint grid step in degrees, > 0 (default 5)")
    p.add_argument("--torso", choices=("elliptical", "circular", "both"), default="both",
                   help="which torso model(s) (default both); on other robots 'circular' replaces the "
                        "elliptical capsules of the links the joints do not move by circular capsules of "
                        "radius max(a, b), same centre, axis and total height")
    p.add_argument("--joints", nargs="+", default=None, metavar="JOINT",
                   help="the arm's revolute joints, cycled over their ranges (default: the paper humanoid's "
                        "right arm, or its left with --side left)")
    p.add_argument("--tip", default=None, metavar="FRAME", help="wrist frame (default: the last joint's link)")
    p.add_argument("--elbow", default=None, metavar="FRAME", help="elbow frame (default: the last joint's link)")
    p.add_argument("--side", choices=("right", "left"), default="right", help="paper humanoid: which arm")
    p.add_argument("--model", default=None, metavar="FILE",
                   help="BodyModel file (other robots; default: elcaps.fitting.fit of the robot)" + SHIPPED_HELP)
    p.add_argument("--all-pairs", action="store_true",
                   help="paper humanoid: also Table I's unlikely pairs (default: the likely ones)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=METRES", dest="overrides",
                   help="paper humanoid: replace a dimension of elcaps.paper.humanoid.DIMENSIONS (repeatable), "
                        "e.g. --set torso_cap_height=0.10; kinematic ones (lengths, offsets) rebuild the URDF")
    p.add_argument("--out", default=None, metavar="DIR", help="write the PNG cross-sections (Figs. 6-8) here")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr (sharded runs)")
    add_json_argument(p)
    from ..paper.workspace_job import WorkspaceJob
    from .scale_args import add_scale_arguments

    add_scale_arguments(p, shard_default=WorkspaceJob.shard_size)
    p.set_defaults(func=run)


def _last_link(robot: Robot, joint: str) -> str:
    import pinocchio as pin

    model = robot.model
    jid = model.getJointId(joint)
    for f in model.frames:
        if f.parentJoint == jid and f.type == pin.FrameType.BODY:
            return f.name
    return model.frames[-1].name  # pragma: no cover - a joint always has a child body


def _workspace(args, robot: Robot, bodies, joints, tip, elbow, q0, overrides=None):
    """``(arm_workspace(...), None)``, or its sharded run with ``--workers / --scheduler / --checkpoint /
    --shard-size``: ``(result, {"shards", "computed", "resumed"})``."""
    from ..paper.workspace import arm_workspace
    from .scale_args import scale_options

    options = scale_options(args)
    if options is None:
        return arm_workspace(robot, bodies, joints, tip, elbow, args.step, q0=q0), None
    from ..paper.workspace_job import sharded_workspace

    result, done = sharded_workspace(robot, bodies, joints, tip, elbow, args.step, q0=q0,
                                     package_dirs=args.package_dir, overrides=overrides,
                                     progress=not args.no_progress, **options.kwargs())
    return result, {"shards": done.shards, "computed": done.computed, "resumed": done.resumed}


def _generic(args, robot: Robot):
    from ..body import BodyModel
    from ..errors import InvalidValueError
    from ..paper.workspace import base_configuration, circular_variant, joint_values, static_links

    if not args.joints:
        raise InvalidValueError("--joints", None, "the arm's joints for a robot other than paper-humanoid")
    joint_values(robot, args.joints, args.step)  # validate names and step before fitting
    if args.model:
        body = BodyModel.load(model_file(args.model, robot), robot.links)
    else:
        from ..fitting import fit

        body = fit(robot)
    names = ("elliptical", "circular") if args.torso == "both" else (args.torso,)
    still = static_links(robot, body, args.joints)
    bodies = {n: (body if n == "elliptical" else circular_variant(body, still)) for n in names}
    tip = args.tip or _last_link(robot, args.joints[-1])
    elbow = args.elbow or _last_link(robot, args.joints[-1])
    q0 = base_configuration(robot)
    result, sharding = _workspace(args, robot, bodies, args.joints, tip, elbow, q0, _overrides(args.overrides) or None)
    return result, sharding, bodies, q0


def _overrides(items: list[str]) -> dict[str, float]:
    from ..errors import InvalidValueError

    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            raise InvalidValueError("--set", item, "NAME=METRES, e.g. torso_cap_height=0.10")
    return out


def run(args: argparse.Namespace) -> int:
    from ..errors import InvalidValueError
    from ..paper.figures import save_figures
    from ..paper.humanoid import paper_humanoid_body
    from ..robot.model import load_robot

    if args.out is not None:
        check_output_dir(args.out, "--out")  # before the workspace is computed
    from .scale_args import scale_options

    scale_options(args)  # bad scale options (--resume without --checkpoint) stop here, before any work
    overrides = _overrides(args.overrides)
    if overrides and args.robot != PAPER:
        raise InvalidValueError("--set", args.overrides, f"only with the robot {PAPER}")
    if overrides:
        import tempfile

        from ..paper.humanoid_files import write_robot_files

        tmp = tempfile.TemporaryDirectory(prefix="elcaps-humanoid-")
        robot = load_robot(write_robot_files(tmp.name, overrides))
        robot.name = PAPER
    else:
        robot = load_robot(args.robot, package_dirs=args.package_dir, srdf=args.srdf)
    if args.robot == PAPER and not args.model:
        from ..paper.humanoid import arm_joint_names

        # the analytic models; the pairs are Table I's that move with the joints (arm_pairs for an arm)
        names = ("elliptical", "circular") if args.torso == "both" else (args.torso,)
        bodies = {n: paper_humanoid_body(n, overrides, likely_only=not args.all_pairs) for n in names}
        side = args.side
        joints = args.joints or arm_joint_names(side)
        last = _last_link(robot, joints[-1]) if args.joints else None
        q0 = robot.neutral()
        result, sharding = _workspace(args, robot, bodies, joints, args.tip or last or f"{side}_wrist",
                                      args.elbow or last or f"{side}_lower_arm", q0, overrides)
    else:
        result, sharding, bodies, q0 = _generic(args, robot)
    figures = save_figures(result, robot, bodies, args.out, q0) if args.out else []
    summary = result.summary()
    summary["figures"] = figures
    summary["dimensions"] = overrides
    if sharding is not None:
        summary["sharding"] = sharding
    if robot.name == PAPER:
        summary["paper_reduction_percent"] = PAPER_REDUCTION
    if args.json:
        print_json(summary)
        return 0
    rows = [{"torso": k, "points": v.n_points, "free configurations": v.n_free,
             "elbow points": len(v.elbow_points), "pairs": len(v.pairs)} for k, v in result.bodies.items()]
    print(f"{result.robot}: joints {' '.join(result.joints)}, tip {result.tip}, step {result.step_deg:g}°, "
          f"{result.n_configurations} configurations, {len(result.all_points)} wrist points without the "
          f"collision check ({summary['seconds']['total']:.1f} s)")
    print(format_table(rows))
    red = result.reduction_percent()
    if red is not None:
        paper = f" (the paper: {PAPER_REDUCTION}%)" if robot.name == PAPER else ""
        print(f"circular torso: {red:.2f}% fewer feasible points than the elliptical one{paper}; "
              f"{summary['only_elliptical']} points only with the elliptical, {summary['only_circular']} only "
              "with the circular")
    for f in figures:
        print(f"wrote {f}", file=sys.stderr)
    return 0
