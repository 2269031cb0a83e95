"""``elcaps view ROBOT [--model FILE]``: an interactive viewer in the browser (viser, ``elcaps[view]``)."""

from __future__ import annotations

import argparse
import time

from .common import add_model_argument, add_robot_argument, body_from_args, int_between, load_robot_from_args

_port = int_between(0, 65535, "a port number from 0 to 65535")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "view", help="an interactive viewer (viser): joint sliders, closest pair, collisions in red",
        description="Serve an interactive 3D view of ROBOT's collision meshes and fitted shapes: a slider per "
                    "joint, buttons for the SRDF's named states and a random free configuration, the closest "
                    "pair with its witness points and distance, colliding pairs in red. Runs headless; open "
                    "the printed address in a browser. Needs the 'view' extra (pip install 'elcaps[view]').")
    add_robot_argument(p)
    add_model_argument(p)
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default: 127.0.0.1)")
    p.add_argument("--port", type=_port, default=8080, help="port (default: 8080; 0 = any free port)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..tools.view import Viewer, require_viser

    require_viser()
    robot = load_robot_from_args(args)
    body = body_from_args(args, robot)
    viewer = Viewer(robot, body, host=args.host, port=args.port)
    print(f"elcaps view: {robot.name} at {viewer.address} (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(1.0)
    finally:
        viewer.stop()
