"""Output helpers of the library: atomic file writes (nothing half-written is ever left on disk) and JSON conversion."""

from __future__ import annotations

import errno
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ElcapsError


class OutputPathError(ElcapsError):
    """An output path that cannot be written: a directory, a missing folder, a read-only location.

    ``flag`` names the option as the user typed it (``--output``, ``--srdf-out``) or the
    parameter of a library call; the message says what is wrong and what is expected.
    """

    def __init__(self, flag: str, path: str | os.PathLike, problem: str, expected: str) -> None:
        self.flag = flag
        self.path = str(path)
        self.problem = problem
        self.expected = expected
        super().__init__(f"{flag} {self.path}: {problem}; expected {expected}")


def probe_writable_folder(folder: str | os.PathLike, flag: str, path: str | os.PathLike, expected: str) -> None:
    """Raise :class:`OutputPathError` unless a file can be created (and removed) in ``folder``.

    Creating a real temporary file is the only test that also holds for root (who ignores
    permission bits) and for read-only mounts (``EROFS``), which ``os.access`` does not see.
    """
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".elcaps-probe.", suffix=".tmp")
    except OSError as exc:
        # /proc answers ENOENT for a new file in an existing folder: say what it means
        reason = "no new files allowed here" if exc.errno == errno.ENOENT else (exc.strerror or type(exc).__name__)
        raise OutputPathError(flag, path, f"cannot write in {folder} ({reason})", expected) from None
    os.close(fd)
    Path(tmp).unlink(missing_ok=True)


def atomic_write(target: str | os.PathLike, write: Callable[[str], None]) -> Path:
    """Call ``write(tmp_path)`` on a temporary file next to ``target``, then rename it into place.

    The file gets the usual permissions (0666 minus the umask; ``mkstemp`` alone makes 0600). On
    any error the temporary file is removed and ``target`` is left as it was.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def atomic_write_text(target: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``target`` atomically."""

    def write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    return atomic_write(target, write)


def to_jsonable(obj: Any) -> Any:
    """``obj`` with numpy values turned into JSON types (NaN and inf as None)."""
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    return obj
