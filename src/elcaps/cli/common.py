"""Helpers shared by the subcommands: robot argument, output paths, JSON output, tables."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._io import OutputPathError, probe_writable_folder, to_jsonable
from .configurations import parse_q_tokens, read_q_file, state_configuration

if TYPE_CHECKING:
    from ..body import BodyModel
    from ..robot.model import Robot

__all__ = [
    "OutputPathError", "check_output_dir", "check_output_file", "finite_float", "non_negative_float",
    "non_negative_int", "parse_q_tokens", "positive_float", "positive_int", "read_q_file", "seed",
    "state_configuration",
]


# -- argparse ``type=`` functions: one rule per kind of value, one message per rule ---------------
# argparse prints "elcaps CMD: error: argument --FLAG: <message>", so the flag is named as typed.
def _integer(text: str, expected: str, low: int, high: int | None = None) -> int:
    """``text`` as an integer from ``low`` (to ``high``), else argparse's error ``expected {expected}, got 'text'``."""
    try:
        value = int(text.strip())
    except (ValueError, AttributeError):
        value = low - 1
    if value < low or (high is not None and value > high):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


def int_between(low: int, high: int, expected: str) -> Callable[[str], int]:
    """An argparse ``type=``: an integer from ``low`` to ``high``; ``expected`` names it in the error."""
    return lambda text: _integer(text, expected, low, high)


def positive_int(text: str) -> int:
    """An integer >= 1 (counts of samples, configurations, shapes)."""
    return _integer(text, "a positive integer (1, 2, ...)", 1)


def non_negative_int(text: str) -> int:
    """An integer >= 0 (rounds, optional counts)."""
    return _integer(text, "a non-negative integer (0, 1, 2, ...)", 0)


def seed(text: str) -> int:
    """A random seed: an integer >= 0 (numpy's rule for ``default_rng`` seeds)."""
    return _integer(text, "a non-negative integer seed (numpy's rule)", 0)


def _float(text: str, expected: str, accept: Callable[[float], bool] = math.isfinite) -> float:
    """``text`` as a finite float that ``accept``s, else argparse's error naming ``expected``."""
    try:
        value = float(text)
    except (ValueError, TypeError):
        value = math.nan
    if not (math.isfinite(value) and accept(value)):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


def finite_float(text: str) -> float:
    """A finite number (no nan, no inf)."""
    return _float(text, "a finite number")


def non_negative_float(text: str) -> float:
    """A finite number >= 0 (metres of margin, cutoff)."""
    return _float(text, "a finite number >= 0", lambda v: v >= 0)


def positive_float(text: str) -> float:
    """A finite number > 0 (steps)."""
    return _float(text, "a finite number > 0", lambda v: v > 0)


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
MODEL_HELP = "model file (elcaps.model/1); default: fit one now (shapes=auto)"
EXACT_TIERS = ("hulls", "meshes")
"""The ``--exact`` choices: the exact tier on each geometry's convex hull, or coal on the meshes."""


def add_model_argument(parser: argparse.ArgumentParser, help: str = MODEL_HELP) -> None:
    """``--model FILE`` (or ``shipped``, see :func:`model_file`); ``help`` gets :data:`SHIPPED_HELP` appended."""
    parser.add_argument("--model", default=None, metavar="FILE", help=help + SHIPPED_HELP)


def add_seed_argument(parser: argparse.ArgumentParser, help: str, metavar: str | None = None) -> None:
    """``--seed`` (an integer >= 0, default 0)."""
    parser.add_argument("--seed", type=seed, default=0, metavar=metavar, help=help)


def add_exact_argument(parser: argparse.ArgumentParser, help: str, default: str | None = None) -> None:
    """``--exact hulls|meshes`` (:data:`EXACT_TIERS`)."""
    parser.add_argument("--exact", choices=EXACT_TIERS, default=default, help=help)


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


def load_robot_from_args(args: argparse.Namespace) -> Robot:
    """The robot of ``ROBOT``, ``--package-dir``, ``--srdf`` and ``--accept-srdf``."""
    from ..robot.model import load_robot

    return load_robot(args.robot, package_dirs=args.package_dir, srdf=args.srdf,
                      accept_srdf=bool(getattr(args, "accept_srdf", False)))


def body_from_args(args: argparse.Namespace, robot: Robot, hint: bool = False) -> BodyModel:
    """The ``--model`` file, or ``fit(robot)`` now with a "fitting ..." line on stderr (not with ``--json``).

    ``hint``: also :func:`srdf_hint` before fitting a robot without an SRDF.
    """
    from ..body import BodyModel

    if args.model:
        return BodyModel.load(model_file(args.model, robot), robot_links=robot.links)
    from ..fitting import fit

    if not getattr(args, "json", False):
        print(f"fitting {robot.name} (use --model FILE to skip this)...", file=sys.stderr)
        if hint:
            srdf_hint(robot, args)
    return fit(robot)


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
