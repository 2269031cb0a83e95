"""What a job sends a worker instead of a robot and its models, and how the worker builds them again.

A robot travels as its spec (:func:`robot_spec`: a known name or a URDF path, plus its free-flyer
setting) and is loaded again on the worker by :func:`load_worker_robot`; a body model travels as its
JSON text (:func:`model_text`, a few kB) and is read back by :func:`model_from_text`, with the same
bits (a shape's rotation is kept as written, see ``geometry/shapes.py``).
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING

from ..errors import InvalidValueError

if TYPE_CHECKING:
    from ..body import BodyModel
    from ..robot.model import Robot


def robot_spec(robot: Robot) -> tuple[str, bool]:
    """What a worker needs to load ``robot`` again: (known name or URDF path, free flyer)."""
    from ..robot.files import KNOWN_ROBOTS, known_robot_paths

    model = robot.model
    free_flyer = model.njoints > 1 and model.joints[1].shortname() == "JointModelFreeFlyer"
    if robot.name in KNOWN_ROBOTS:
        try:
            if known_robot_paths(robot.name)[0].resolve() == robot.urdf_path.resolve():
                return robot.name, free_flyer
        except OSError:  # pragma: no cover - example-robot-data missing
            pass
    return str(robot.urdf_path.resolve()), free_flyer


def load_worker_robot(spec: str, package_dirs: Sequence[str] = (), free_flyer: bool | None = None,
                      srdf: str | None = None, nq: int | None = None) -> Robot:
    """``load_robot(spec, ...)`` on a worker, without the warnings the driver's own load showed already;
    :class:`InvalidValueError` if ``nq`` is given and the robot loads with another."""
    from ..robot.model import load_robot

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = load_robot(spec, package_dirs=list(package_dirs) or None, srdf=srdf, free_flyer=free_flyer)
    if nq is not None and robot.nq != nq:
        raise InvalidValueError("robot", spec, f"a robot with nq = {nq} (it loads with nq = {robot.nq}: another "
                                "free-flyer or mimic setting?)")
    return robot


def model_text(body: BodyModel) -> str:
    """``body`` as the JSON text a job carries (keys sorted, so equal models give equal texts)."""
    return json.dumps(body.to_dict(), sort_keys=True)


def model_from_text(text: str, name: str) -> BodyModel:
    """The :class:`~elcaps.body.BodyModel` of :func:`model_text`'s ``text`` (``name`` in its errors)."""
    from ..body import BodyModel

    return BodyModel.from_dict(json.loads(text), f"<job model {name}>")


__all__ = ["load_worker_robot", "model_from_text", "model_text", "robot_spec"]
