"""``--q`` (numbers or ``joint=value``), ``--state NAME`` and ``--q-file FILE``: configurations from the command line.

Each parser returns float64 configurations in Pinocchio's order, (nq,) or (N, nq), and raises
:class:`~elcaps.errors.InvalidValueError` naming the flag and what it expects.
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidValueError, RobotFileNotFoundError

if TYPE_CHECKING:
    from ..robot.model import Robot

__all__ = [
    "NEGATIVE_VECTOR", "accept_negative_vectors", "add_configuration_arguments", "configurations_from_args",
    "parse_configuration", "parse_joint_values", "parse_q_tokens", "read_q_file", "state_configuration",
]


def parse_configuration(text: str, robot: Robot, flag: str = "--q") -> np.ndarray:
    """A ``--q`` value, comma-separated numbers, as a checked (nq,) configuration of ``robot``.

    Raises :class:`~elcaps.errors.InvalidValueError` naming ``flag`` when a value is not a finite
    number or the count is not ``robot.nq`` ("needs 9 values (nq of panda), got 3").
    """
    parts = [v for v in text.replace(" ", "").split(",") if v != ""]
    expected = f"{robot.nq} comma-separated numbers (nq of {robot.name})"
    try:
        values = np.array([float(v) for v in parts], dtype=np.float64)
    except ValueError:
        raise InvalidValueError(flag, text, expected) from None
    if len(values) != robot.nq:
        raise InvalidValueError(flag, text, f"{expected}; got {len(values)} value{'s' * (len(values) != 1)}")
    if not np.all(np.isfinite(values)):
        raise InvalidValueError(flag, text, f"{expected}, all finite")
    return values


# -- configurations: --q (numbers or joint=value), --state, --q-file -------------------------------
NEGATIVE_VECTOR = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(,.*)?$")
"""A token such as ``-0.1,0.2`` that argparse must read as a value, not as an option."""


def accept_negative_vectors(parser: argparse.ArgumentParser) -> None:
    """Let ``--q -0.1,0.2,...`` through without the ``=`` (argparse only knows ``-0.1`` alone)."""
    parser._negative_number_matcher = NEGATIVE_VECTOR


def add_configuration_arguments(parser: argparse.ArgumentParser, group=None, q_file: bool = True) -> None:
    """``--q`` (numbers or ``joint=value`` tokens), ``--state NAME`` and, optionally, ``--q-file FILE``."""
    target = group if group is not None else parser
    target.add_argument("--q", nargs="+", default=None, metavar="Q",
                        help="one configuration: nq comma-separated numbers in Pinocchio order "
                             "(--q -0.1,0.2,... works), or joint=value tokens by joint name, the other joints "
                             "at neutral (--q arm_left_4_joint=-1.2 arm_right_4_joint=-1.2)")
    target.add_argument("--state", default=None, metavar="NAME",
                        help="a named configuration of the SRDF (e.g. half_sitting for talos)")
    if q_file:
        target.add_argument("--q-file", default=None, metavar="FILE",
                            help="configurations, one a row: a .npy array (N, nq) or a .csv of numbers "
                                 "(# comments allowed)")
    accept_negative_vectors(parser)


def parse_joint_values(tokens: Sequence[str], robot: Robot, flag: str = "--q") -> np.ndarray:
    """``joint=value`` tokens as a (nq,) configuration, the other joints at neutral.

    A value is the joint's angle (radians) or position (metres); a continuous joint's angle is
    stored as (cos, sin). Raises :class:`~elcaps.errors.InvalidValueError` naming the bad joint and
    listing the valid ones, or naming a value that is not a finite number.
    """
    columns = robot.joint_coordinates()
    one_dof = [n for n, (_, nq, kind) in columns.items() if nq == 1 or kind.startswith("JointModelRUB")
               or kind == "JointModelRevoluteUnboundedUnaligned"]
    q = robot.neutral().copy()
    seen: set[str] = set()
    for token in tokens:
        name, _, text = token.partition("=")
        name = name.strip()
        if name not in columns:
            raise InvalidValueError(f"{flag} joint", name, f"a joint of {robot.name}: " + ", ".join(one_dof))
        if name not in one_dof:
            raise InvalidValueError(f"{flag} joint", name, f"a joint with one coordinate ({columns[name][2]} "
                                    "takes a whole vector: give all nq numbers instead)")
        if name in seen:
            raise InvalidValueError(f"{flag} joint", name, "each joint once")
        seen.add(name)
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise InvalidValueError(f"{flag} {name}", text, "a finite number (radians or metres)")
        i, nq, _ = columns[name]
        if nq == 1:
            q[i] = value
        else:
            q[i], q[i + 1] = math.cos(value), math.sin(value)
    return q


def parse_q_tokens(tokens: Sequence[str] | str, robot: Robot, flag: str = "--q") -> np.ndarray:
    """A ``--q`` value: numbers (comma- or space-separated, nq of them) or ``joint=value`` tokens."""
    if isinstance(tokens, str):
        tokens = [tokens]
    named = ["=" in t for t in tokens]
    if all(named):
        return parse_joint_values(tokens, robot, flag)
    if any(named):
        raise InvalidValueError(flag, " ".join(tokens), "either nq numbers or joint=value tokens, not both")
    return parse_configuration(",".join(tokens), robot, flag)


def state_configuration(robot: Robot, name: str, flag: str = "--state") -> np.ndarray:
    """The SRDF's named configuration ``name`` (nq,); the error lists the states there are."""
    states = robot.reference_configurations()
    if name not in states:
        if robot.srdf_path is not None:
            where = f"a state of {robot.srdf_path.name}: " + (", ".join(states) or "(it names none)")
        else:
            where = f"a state of the SRDF ({robot.name} has no SRDF: pass --srdf FILE)"
        raise InvalidValueError(flag, name, where)
    return states[name]


def read_q_file(path: str, robot: Robot, flag: str = "--q-file") -> np.ndarray:
    """Configurations (N, nq) from a ``.npy`` array or a ``.csv`` of numbers, one configuration a row."""
    p = Path(path)
    if not p.is_file():
        raise RobotFileNotFoundError(str(path), "configuration file")
    expected = f"(N, {robot.nq}) numbers, one configuration of {robot.name} a row"
    try:
        if p.suffix.lower() == ".npy":
            arr = np.load(p, allow_pickle=False)
        elif p.suffix.lower() in (".csv", ".txt"):
            arr = np.loadtxt(p, delimiter=",", comments="#", ndmin=2, dtype=np.float64)
        else:
            raise InvalidValueError(flag, path, "a .npy or .csv file")
    except (ValueError, OSError) as exc:
        raise InvalidValueError(flag, path, f"{expected} ({' '.join(str(exc).split())[:80]})") from None
    if arr.dtype.kind not in "iuf":
        raise InvalidValueError(flag, path, f"{expected}, not {arr.dtype}")
    arr = np.atleast_2d(np.asarray(arr, dtype=np.float64))
    if arr.ndim != 2 or arr.shape[1] != robot.nq or arr.shape[0] == 0:
        raise InvalidValueError(flag, path, f"{expected}; got shape {tuple(arr.shape)}")
    if not np.all(np.isfinite(arr)):
        raise InvalidValueError(flag, path, f"{expected}, all finite")
    return arr


def configurations_from_args(robot: Robot, args: argparse.Namespace) -> np.ndarray | None:
    """(N, nq) from ``--q`` / ``--state`` / ``--q-file`` (whichever was given), or None."""
    if getattr(args, "q", None) is not None:
        return parse_q_tokens(args.q, robot)[None, :]
    if getattr(args, "state", None) is not None:
        return state_configuration(robot, args.state)[None, :]
    if getattr(args, "q_file", None) is not None:
        return read_q_file(args.q_file, robot)
    return None
