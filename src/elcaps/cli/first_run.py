"""A one-line note when a command is about to compile the kernels (the first run in an environment).

From an empty numba cache the first fit and the first checks of a process compile elcaps's kernels,
which takes minutes (docs/cold_start.md). Without a word, a new user sees ``fitting ...`` and waits.
:func:`kernels_cached` asks numba's cache index of a few kernels that every command needs (the
fitter's, the checker's and the narrow phase's) whether it holds compiled code for the installed
sources; :func:`first_run_note` turns a "no" into one line for stderr.
"""

from __future__ import annotations

import importlib
from typing import Any

SENTINELS = (("elcaps.fitting._kernels", "nelder_mead"), ("elcaps.check.kernels", "config_distances"),
             ("elcaps.geometry.narrowphase.epa", "epa_depth"))


def kernels_cached() -> bool | None:
    """True if numba's on-disk cache holds compiled code of every sentinel kernel for the installed
    sources, False if one has none, None if that cannot be told (caching off, another numba layout)."""
    try:
        for module, name in SENTINELS:
            cache = getattr(importlib.import_module(module), name)._cache
            if not getattr(cache, "_enabled", False):
                return None
            if not cache._cache_file._load_index():  # {} for a missing index or one of other sources
                return False
        return True
    except Exception:  # numba's private cache API: no note rather than a failure
        return None


def cache_location() -> str:
    """Where numba keeps the checker's compiled kernels (a folder)."""
    from ..check import kernels

    dispatcher: Any = kernels.config_distances
    return str(dispatcher._cache._cache_path)


def first_run_note() -> str | None:
    """The note to print before a command that compiles, or None when the kernels are cached."""
    if kernels_cached() is not False:
        return None
    return (f"first run in this environment: numba compiles elcaps's kernels into its cache ({cache_location()}); "
            "this takes a few minutes once ('elcaps warmup' does it ahead of time, docs/cold_start.md)")


__all__ = ["SENTINELS", "cache_location", "first_run_note", "kernels_cached"]
