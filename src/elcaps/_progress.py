"""The one progress-bar helper and the one count check of the library.

:func:`progress_bar` is a tqdm bar on stderr (hidden when ``enabled`` is False or there is nothing
to do); :func:`check_count` is the rule every ``samples=`` / ``refine=`` style argument follows.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

from .errors import InvalidValueError


def progress_bar(total: int, desc: str, enabled: bool, unit: str = "cfg") -> Any:
    """A tqdm progress bar on stderr for ``total`` steps, shown only when ``enabled`` and ``total > 0``.

    Use it as a context manager and call ``bar.update(k)``; it leaves no line behind.
    """
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, disable=not enabled or total == 0, leave=False)


def check_count(name: str, value: Any, minimum: int) -> int:
    """``value`` as an int; :class:`InvalidValueError` naming ``name`` unless it is an integer >= ``minimum``.

    Booleans are refused (``True`` is not a count).
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidValueError(name, value, f"an integer >= {minimum}")
    return int(value)
