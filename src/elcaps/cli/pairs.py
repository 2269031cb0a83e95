"""``elcaps pairs ROBOT``: a generated collision matrix, the active pairs and why the others are off;
``--audit``: how often the pairs an SRDF (or the generated matrix) switches off collide on the meshes."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from .common import (
    SHIPPED_HELP,
    add_json_argument,
    add_robot_argument,
    check_output_file,
    format_table,
    load_robot_from_args,
    model_file,
    non_negative_int,
    positive_int,
    print_json,
    seed,
)

if TYPE_CHECKING:
    from ..robot.model import Robot

#: Default sample count of the command: Talos (1,326 pairs on the meshes) in about a minute on 2 cores.
CLI_SAMPLES = 10_000
#: Default size of the audit's fresh sample.
AUDIT_SAMPLES = 10_000


def _check_flags(args: argparse.Namespace) -> None:
    """The numeric flags, checked before any work; errors name the flag as typed."""
    from ..errors import InvalidValueError

    if args.always_fraction is not None and not 0.0 < args.always_fraction <= 1.0:
        raise InvalidValueError("--always-fraction", args.always_fraction, "a number in (0, 1]")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("pairs", help="the active pairs and why others are off; --audit checks an SRDF's choices")
    add_robot_argument(p)
    p.add_argument("--srdf-out", default=None, metavar="FILE",
                   help="write the disabled pairs as an SRDF with reason=\"…\"")
    p.add_argument("--samples", type=non_negative_int, default=CLI_SAMPLES, metavar="N",
                   help=f"random configurations sampled for every rule (default: {CLI_SAMPLES})")
    p.add_argument("--seed", type=seed, default=0, metavar="S", help="seed of the samples (default: 0)")
    p.add_argument("--oracle", choices=("meshes", "shapes"), default="meshes",
                   help="collision test: coal on the meshes (default, as MoveIt) or the fitted shapes "
                        "(quicker, but it can disable pairs whose meshes collide)")
    p.add_argument("--model", default=None, metavar="FILE",
                   help="a model file whose shapes the shapes oracle uses (default: fit now)" + SHIPPED_HELP)
    p.add_argument("--always-fraction", type=float, default=None, metavar="F",
                   help="fraction of samples in collision for Always/Default (default: 1.0, every sample; "
                        "0.95 with --moveit-default)")
    p.add_argument("--moveit-default", action="store_true",
                   help="MoveIt's rules: a pair colliding at the default pose, and every adjacent pair, is "
                        "off by that alone (can hide collisions)")
    p.add_argument("--drop-never", action="store_true",
                   help="disable the pairs that never collided in the samples (default: keep them active)")
    p.add_argument("--disable", nargs=2, action="append", default=None, metavar=("LINK_A", "LINK_B"),
                   help="disable a pair with reason User (repeatable)")
    p.add_argument("--default-config", default=None, metavar="NAME",
                   help="SRDF reference configuration that decides Default (e.g. half_sitting); "
                        "default: the neutral configuration within the limits")
    p.add_argument("--audit", action="store_true",
                   help="audit the pairs the SRDF (--srdf, or the robot's own) switches off on the meshes "
                        "(a robot without SRDF: the generated matrix's); exit 1 if one collides")
    p.add_argument("--audit-samples", type=positive_int, default=AUDIT_SAMPLES, metavar="N",
                   help=f"fresh configurations of the audit (default: {AUDIT_SAMPLES})")
    p.add_argument("--audit-seed", type=seed, default=None, metavar="S",
                   help="seed of the audit's configurations (default: 1, or --seed + 1)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_json_argument(p)
    from .scale_args import add_scale_arguments

    add_scale_arguments(p)
    p.set_defaults(func=run)


def _default_config(robot: Robot, name: str | None):
    from ..errors import InvalidValueError

    if name is None:
        return None
    refs = [str(item.key()) for item in robot.model.referenceConfigurations]
    if name not in refs:
        raise InvalidValueError("--default-config", name,
                                f"a reference configuration of the SRDF: {', '.join(refs) or '(none)'}")
    return name


def run(args: argparse.Namespace) -> int:
    from ..collision_matrix import SHAPES_WARNING, compare_with_srdf, generate_pairs
    from ..robot.structure import default_pairs
    from .scale_args import scale_options

    _check_flags(args)
    options = scale_options(args)
    if args.srdf_out is not None:
        check_output_file(args.srdf_out, "--srdf-out")
    robot = load_robot_from_args(args)
    default_q = _default_config(robot, args.default_config)
    if args.audit and robot.srdf_path is not None and args.srdf_out is None:
        return _audit(args, robot, None)
    body = None
    if args.model is not None:
        from ..body import BodyModel

        body = BodyModel.load(model_file(args.model, robot), robot.links)
    matrix = generate_pairs(
        robot, body=body, samples=args.samples, seed=args.seed, oracle=args.oracle,
        always_fraction=args.always_fraction, drop_never=args.drop_never,
        progress=not args.no_progress, moveit_default=args.moveit_default,
        user_disabled=[tuple(p) for p in (args.disable or [])], default_q=default_q,
        package_dirs=args.package_dir, **(options.kwargs() if options is not None else {}),
    )
    if args.audit:
        return _audit(args, robot, matrix)
    out = matrix.to_dict()
    out["default_pairs"] = len(default_pairs(robot))
    out["default_config"] = args.default_config or "neutral"
    if robot.srdf_path is not None:
        agree = compare_with_srdf(robot, matrix, count_never=True)
        out["srdf"] = {"path": str(robot.srdf_path),
                       **{k: v for k, v in agree.items() if not k.endswith("_pairs")}}
    if args.srdf_out is not None:
        out["srdf_out"] = str(matrix.write_srdf(args.srdf_out, robot.name))
    if args.json:
        print_json(out)
        return 0
    rows = [{"reason": r, "pairs": n} for r, n in matrix.reasons.items()]
    rules = "MoveIt's rules" if matrix.moveit_default else "safe rules"
    print(f"{robot.name}: {matrix.n_pairs} link pairs, {len(matrix.active)} active, "
          f"{len(matrix.disabled)} disabled ({matrix.samples} samples, seed {matrix.seed}, "
          f"oracle {matrix.oracle}, {rules})")
    if matrix.sharding:
        sh = matrix.sharding
        print(f"sampled in {sh['shards']} shards of {sh['shard_size']} ({sh['computed']} computed, "
              f"{sh['resumed']} resumed)")
    if matrix.oracle == "shapes":
        print(f"WARNING: {SHAPES_WARNING}")
    print(format_table(rows))
    kept = "dropped" if matrix.drop_never else "kept active"
    print(f"Never (no collision in {matrix.samples} samples): {len(matrix.never)} pairs, {kept}")
    for (a, b), why in matrix.kept.items():
        print(f"kept active: {a} – {b}: {why}")
    print(f"active pairs a model is fitted with (elcaps fit, default_pairs): {out['default_pairs']}; "
          f"active pairs here: {len(matrix.active)}")
    if "srdf" in out:
        s = out["srdf"]
        print(f"vs the shipped SRDF (Never counted as disabled): both {s['both']}, "
              f"only ours {s['only_ours']}, only theirs {s['only_theirs']}")
    if args.srdf_out is not None:
        print(f"wrote {out['srdf_out']}")
    return 0


def _audit(args: argparse.Namespace, robot: Robot, matrix) -> int:
    from ..collision_matrix import audit_pairs
    from ..robot.structure import srdf_disabled_pairs

    seed = args.audit_seed if args.audit_seed is not None else (args.seed + 1 if matrix is not None else 1)
    if matrix is None:
        disabled, source = srdf_disabled_pairs(robot), str(robot.srdf_path)
    else:
        disabled, source = matrix.disabled, "generated"
    audit = audit_pairs(robot, disabled, samples=args.audit_samples, seed=seed,
                        progress=not args.no_progress, source=source)
    if args.json:
        doc = {"audit": audit.to_dict()}
        if matrix is not None:
            doc["matrix"] = matrix.to_dict()
        print_json(doc)
    else:
        print("\n".join(audit.lines()))
    return 0 if audit.safe else 1
