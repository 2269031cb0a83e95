"""``elcaps render ROBOT -o FILE.png``: the fitted shapes drawn over the collision meshes."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidValueError
from .common import (
    add_json_argument,
    add_model_argument,
    add_robot_argument,
    check_output_file,
    load_robot_from_args,
    model_file,
    print_json,
)
from .configurations import add_configuration_arguments, parse_q_tokens, state_configuration
from .fit import MODES

if TYPE_CHECKING:
    from ..robot.model import Robot


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("render", help="a picture of the fitted shapes over the meshes")
    add_robot_argument(p)
    p.add_argument("-o", "--output", required=True, metavar="FILE.png", help="PNG file to write")
    add_model_argument(p, "a model file (default: fit now)")
    p.add_argument("--shapes", default="auto", choices=MODES, help="fit mode when no --model is given (default: auto)")
    p.add_argument("--config", default=None, metavar="NAME", help="the same as --state (kept for old scripts)")
    add_configuration_arguments(p, q_file=False)
    add_json_argument(p)
    p.set_defaults(func=run)


def configuration_from_args(robot: Robot, config: str | None, q) -> np.ndarray:
    """The configuration named by ``--state``/``--config`` or ``--q`` (nq,), neutral when neither is given."""
    if q is not None:
        return parse_q_tokens(q, robot)
    if config is not None:
        return state_configuration(robot, config)
    return robot.neutral()


def run(args: argparse.Namespace) -> int:
    from ..body import BodyModel
    from ..fitting import fit
    from ..tools.render import render

    if not args.output.lower().endswith(".png"):
        raise InvalidValueError("--output", args.output, "a file name ending in .png")
    output = check_output_file(args.output, "--output")
    robot = load_robot_from_args(args)
    q = configuration_from_args(robot, args.state or args.config, args.q)  # bad input fails before any fitting
    body = BodyModel.load(model_file(args.model, robot), robot.links) if args.model else fit(robot, shapes=args.shapes)
    path = render(robot, body, q, output, highlight=args.q is not None or args.state is not None)
    if args.json:
        print_json({"robot": robot.name, "output": str(path), "shapes": len(body.shapes)})
    else:
        print(f"wrote {path} ({len(body.shapes)} shapes on {len(body.links)} links)")
    return 0
