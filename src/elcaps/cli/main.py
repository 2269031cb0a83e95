"""``elcaps`` entry point: argparse subcommands, ``main(argv=None) -> int``.

Each subcommand lives in its own module of this package with ``register(subparsers)``, which
adds a parser and sets ``func`` to a ``run(args) -> int``.

Exit statuses and what is printed:

- 0: done; 1: the command's documented failure (``validate``/``demo``: a check did not pass);
- 2: bad input: an argparse error, any :class:`~elcaps.errors.ElcapsError` (a bad value, a
  missing or malformed file, an output path that cannot be written, checked before the work
  starts) or an ``OSError`` while reading or writing a file. One line on stderr, no traceback;
  argparse's line ends with the command to get the usage;
- 1, quietly: stdout was closed early (``elcaps check ... | head``): Python's documented recipe
  for ``BrokenPipeError`` (stdout sent to ``os.devnull``, nothing on stderr);
- 130: interrupted (Ctrl-C).

Python warnings raised by the library (an unsafe SRDF, an old model file without a URDF identity)
are printed as one line each, ``elcaps CMD: warning: ...``, on stderr.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings
from collections.abc import Sequence

from ..errors import ElcapsError

# Subcommand modules, in the order ``elcaps --help`` lists them.
COMMAND_MODULES = ("demo", "fit", "check", "pairs", "validate", "workspace", "bench", "render", "export", "view",
                   "warmup")

EXIT_BAD_INPUT = 2
EXIT_BROKEN_PIPE = 1


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        message = " ".join(message.split())  # one line, whatever argparse composed
        sys.stderr.write(f"{self.prog}: error: {message} (see '{self.prog} --help')\n")
        raise SystemExit(EXIT_BAD_INPUT)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="elcaps", description="Fast, exact robot self-collision checking with elliptical and "
                     "circular capsules fitted to a URDF robot's collision meshes.")
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"elcaps {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(f"{__package__}.{name}").register(sub)
    return parser


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _os_error_message(exc: OSError) -> str:
    """``[Errno 28] No space left on device: 'out.json'`` as ``out.json: No space left on device``.

    For a rename (``tmp -> target``) the target is named: the temporary file is gone by then.
    """
    reason = exc.strerror or type(exc).__name__
    name = exc.filename2 if exc.filename2 is not None else exc.filename
    return f"{name}: {reason}" if name is not None else _one_line(str(exc) or reason)


def _quiet_broken_pipe() -> int:
    """Python's recipe: point stdout at devnull so the interpreter's final flush does not raise again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout without a file descriptor (captured in tests)
        pass
    return EXIT_BROKEN_PIPE


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (see the module docstring)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    prefix = f"elcaps {args.command}: error:"

    def one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
        sys.stderr.write(f"elcaps {args.command}: warning: {_one_line(str(message))}\n")

    from .first_run import first_run_note

    note = first_run_note() if sys.stderr.isatty() else None  # for a person at a terminal; logs keep one line
    if note:
        sys.stderr.write(f"elcaps {args.command}: {note}\n")
    try:
        with warnings.catch_warnings():
            warnings.showwarning = one_line_warning
            status = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, not at exit
        return status
    except BrokenPipeError:
        return _quiet_broken_pipe()
    except ElcapsError as exc:
        sys.stderr.write(f"{prefix} {_one_line(str(exc))}\n")
        return EXIT_BAD_INPUT
    except OSError as exc:
        sys.stderr.write(f"{prefix} {_os_error_message(exc)}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
