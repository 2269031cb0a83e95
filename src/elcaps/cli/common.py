"""Helpers shared by the subcommands: robot argument, output paths, JSON output, tables."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._io import OutputPathError, probe_writable_folder, to_jsonable

if TYPE_CHECKING:
    from ..robot.model import Robot

__all__ = [
    "OutputPathError", "check_output_dir", "check_output_file", "finite_float", "non_negative_float",
    "non_negative_int", "positive_float", "positive_int", "seed",
]


# -- argparse ``type=`` functions: one rule per kind of value, one message per rule ---------------
# argparse prints "elcaps CMD: error: argument --FLAG: <message>", so the flag is named as typed.
def _integer(text: str, expected: str) -> int:
    try:
        return int(text.strip())
    except (ValueError, AttributeError):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None


def positive_int(text: str) -> int:
    """An integer >= 1 (counts of samples, configurations, shapes)."""
    expected = "a positive integer (1, 2, ...)"
    value = _integer(text, expected)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


def non_negative_int(text: str) -> int:
    """An integer >= 0 (rounds, optional counts)."""
    expected = "a non-negative integer (0, 1, 2, ...)"
    value = _integer(text, expected)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


def seed(text: str) -> int:
    """A random seed: an integer >= 0 (numpy's rule for ``default_rng`` seeds)."""
    expected = "a non-negative integer seed (numpy's rule)"
    value = _integer(text, expected)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


def _float(text: str, expected: str) -> float:
    try:
        value = float(text)
    except (ValueError, TypeError):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


def finite_float(text: str) -> float:
    """A finite number (no nan, no inf)."""
    return _float(text, "a finite number")


def non_negative_float(text: str) -> float:
    """A finite number >= 0 (metres of margin, cutoff)."""
    expected = "a finite number >= 0"
    value = _float(text, expected)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0 (steps)."""
    expected = "a finite number > 0"
    value = _float(text, expected)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


def parse_configuration(text: str, robot: Robot, flag: str = "--q") -> np.ndarray:
    """A ``--q`` value, comma-separated numbers, as a checked (nq,) configuration of ``robot``.

    Raises :class:`~elcaps.errors.InvalidValueError` naming ``flag`` when a value is not a finite
    number or the count is not ``robot.nq`` ("needs 9 values (nq of panda), got 3").
    """
    from ..errors import InvalidValueError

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


def _joint_columns(robot: Robot) -> dict[str, tuple[int, int, str]]:
    """Joint name -> (idx_q, nq, Pinocchio short name) for the robot's joints (the universe left out)."""
    model = robot.model
    return {model.names[j]: (model.joints[j].idx_q, model.joints[j].nq, model.joints[j].shortname())
            for j in range(1, model.njoints)}


def parse_joint_values(tokens: Sequence[str], robot: Robot, flag: str = "--q") -> np.ndarray:
    """``joint=value`` tokens as a (nq,) configuration, the other joints at neutral.

    A value is the joint's angle (radians) or position (metres); a continuous joint's angle is
    stored as (cos, sin). Raises :class:`~elcaps.errors.InvalidValueError` naming the bad joint and
    listing the valid ones, or naming a value that is not a finite number.
    """
    from ..errors import InvalidValueError

    columns = _joint_columns(robot)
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
    from ..errors import InvalidValueError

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
    from ..errors import InvalidValueError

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
    from ..errors import InvalidValueError, RobotFileNotFoundError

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


def joint_names(robot: Robot) -> list[str]:
    """Names of the robot's joints in Pinocchio order (the universe left out)."""
    return list(robot.model.names[1:])


def check_output_file(path: str, flag: str) -> Path:
    """Check, before any work starts, that ``path`` can be written as a file; return it as a Path.

    Raises :class:`~elcaps._io.OutputPathError` (an :class:`~elcaps.errors.ElcapsError`) naming
    ``flag`` (the option as typed, e.g. ``"--output"``) when ``path`` is empty, is an existing
    directory or other non-regular file (a device, a FIFO), when its folder does not exist or is not
    a folder, or when no file can be created in the folder (permissions, read-only mount).
    Nothing is left on disk: the write test creates and removes a temporary file.
    """
    expected = "a file path in an existing, writable folder"
    if not str(path):
        raise OutputPathError(flag, repr(path), "empty path", expected)
    target = Path(path)
    if target.is_dir():
        raise OutputPathError(flag, path, "is a directory", "a file path (e.g. DIR/name)")
    if target.exists() and not target.is_file():
        raise OutputPathError(flag, path, "exists and is not a regular file", expected)
    folder = target.parent
    if not folder.exists():
        raise OutputPathError(flag, path, f"folder {folder} does not exist", expected)
    if not folder.is_dir():
        raise OutputPathError(flag, path, f"{folder} is not a folder", expected)
    probe_writable_folder(folder, flag, path, expected)
    return target


def check_output_dir(path: str, flag: str) -> Path:
    """Check, before any work starts, that ``path`` can be used as an output folder; return it as a Path.

    The folder may not exist yet (it is created at the write, with its missing parents); then its
    nearest existing ancestor must be a writable folder. Raises
    :class:`~elcaps._io.OutputPathError` naming ``flag`` when ``path`` is empty, is an existing
    file, or when nothing can be created where it points (permissions, read-only mount, a file in
    the way). Nothing is left on disk.
    """
    expected = "a folder path in a writable location"
    if not str(path):
        raise OutputPathError(flag, repr(path), "empty path", expected)
    target = Path(path)
    if target.exists() and not target.is_dir():
        raise OutputPathError(flag, path, "is a file, not a folder", expected)
    existing = target
    while not existing.exists():
        if existing.parent == existing:  # pragma: no cover - the root always exists
            break
        existing = existing.parent
    if not existing.is_dir():
        raise OutputPathError(flag, path, f"{existing} is a file, not a folder", expected)
    probe_writable_folder(existing, flag, path, expected)
    return target


def add_robot_argument(parser: argparse.ArgumentParser, optional: bool = False, default: str = "talos") -> None:
    """ROBOT: a known name or a URDF path, plus --package-dir and --srdf."""
    if optional:
        parser.add_argument("robot", nargs="?", default=default, metavar="ROBOT",
                            help=f"known robot name or URDF path (default: {default})")
    else:
        parser.add_argument("robot", metavar="ROBOT", help="known robot name or URDF path")
    parser.add_argument("--package-dir", action="append", default=None, metavar="DIR",
                        help="extra folder for package:// URIs (repeatable)")
    parser.add_argument("--srdf", default=None, metavar="FILE", help="SRDF file (known robots have one)")
    if not any("--accept-srdf" in a.option_strings for a in parser._actions):
        parser.add_argument("--accept-srdf", action="store_true",
                            help="switch off every pair the SRDF disables, even those known to collide on the "
                                 "meshes (default: such pairs stay active)")


SHIPPED_HELP = "; 'shipped': the model elcaps ships for talos, g1, panda, ur5"


def model_file(value: str, robot: Robot) -> str:
    """A ``--model`` value as a path: ``shipped`` names the model elcaps ships for a known robot."""
    if value == "shipped":
        from ..robot.files import shipped_model_path

        return str(shipped_model_path(robot.name))
    return value


def add_json_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def srdf_hint(robot: Robot, args: argparse.Namespace) -> None:
    """One line on stderr for a robot without an SRDF: how to generate its pair list."""
    if robot.srdf_path is None and getattr(args, "srdf", None) is None and not getattr(args, "json", False):
        print(f"hint: {robot.name} has no SRDF; write one with 'elcaps pairs {args.robot} --srdf-out "
              f"{robot.name}.srdf' and pass it with --srdf", file=sys.stderr)


def load_robot_from_args(args: argparse.Namespace):
    from ..robot.model import load_robot

    return load_robot(args.robot, package_dirs=args.package_dir, srdf=args.srdf,
                      accept_srdf=bool(getattr(args, "accept_srdf", False)))


def print_json(obj: dict[str, Any]) -> None:
    """Print ``obj`` as one JSON object on stdout (numpy values converted, NaN/inf as null)."""
    sys.stdout.write(json.dumps(to_jsonable(obj)) + "\n")


def format_table(rows: Sequence[dict[str, Any]], columns: Sequence[str] | None = None) -> str:
    """A plain-text table of ``rows`` (dicts), numbers formatted compactly."""
    if not rows:
        return "(none)"
    cols = list(columns or rows[0].keys())

    def fmt(v: Any) -> str:
        if isinstance(v, (float, np.floating)):
            return f"{v:.4g}"
        return str(v)

    cells = [[fmt(r.get(c, "")) for c in cols] for r in rows]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(cols)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(cols, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(v.ljust(w) for v, w in zip(row, widths, strict=True)) for row in cells]
    return "\n".join(lines)
