"""Compiled kernels shipped in the wheel: fill the package's own numba cache at build time.

``pip install .`` builds a wheel; its build step (``setup.py``) runs :func:`build` on the staged
package (``build/lib``) in a fresh process. :func:`build` runs ``elcaps warmup`` there, so numba
writes every kernel's compiled code into the ``__pycache__`` folders beside the staged modules,
then :func:`prune` drops what does not belong to the sources being shipped. The wheel carries
those folders, so the installed package finds its kernels in numba's cache on the first call.

This works because numba (from 0.68 on) stamps a cache index with the SHA-256 of its source file, not
the file's time: the installed copy of a module has the same bytes, hence the same stamp, as the
staged one it was compiled from. An entry is also keyed by the numba version, the Python
bytecode and the CPU (name and features); where any of those differ (a wheel copied to another
machine, another numba), numba ignores the entry and compiles as before. Where numba caches in
another folder (``NUMBA_CACHE_DIR``, a read-only install), ``elcaps._shipped_kernels.seed`` copies
the entries there at import. See docs/cold_start.md.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

from .._shipped_kernels import read_index


def _source_of(index: Path) -> Path:
    """The module an index belongs to: ``pkg/__pycache__/MOD.qualname-LINE.pyXY.nbi`` -> ``pkg/MOD.py``."""
    return index.parent.parent / (index.name.split(".", 1)[0] + ".py")


def prune(root: Path) -> dict[str, int]:
    """Remove stale numba cache files under ``root``; return counts of what is kept and removed.

    An index is stale when its stamp is not the SHA-256 of its module as it is now; a data file
    (``.nbc``) is stale when no fresh index names it. Python's own ``.pyc`` files are removed too:
    they are keyed by file time, so an installed copy recompiles them anyway.
    """
    kept = removed = 0
    for cache in root.rglob("__pycache__"):
        referenced: set[str] = set()
        for index in cache.glob("*.nbi"):
            entry = read_index(index)
            source = _source_of(index)
            fresh = (entry is not None and source.is_file()
                     and entry[1] == hashlib.sha256(source.read_bytes()).digest())
            if fresh and entry is not None:
                referenced |= set(entry[2].values())
                kept += 1
            else:
                index.unlink()
                removed += 1
        for path in [*cache.glob("*.nbc"), *cache.glob("*.pyc")]:
            if path.suffix == ".nbc" and path.name in referenced:
                kept += 1
            else:
                path.unlink()
                removed += 1
    return {"kept": kept, "removed": removed}


SOURCES_STAMP = "elcaps-kernel-sources.sha256"  # beside the staged tree (build/), never in the wheel


def sources_digest(package: Path) -> str:
    """SHA-256 over every module of ``package`` (paths and bytes): what one set of kernels was built from."""
    h = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        h.update(str(path.relative_to(package)).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def wipe(root: Path) -> int:
    """Remove every numba cache file under ``root``; return how many."""
    paths = [p for cache in root.rglob("__pycache__") for p in [*cache.glob("*.nbi"), *cache.glob("*.nbc")]]
    for path in paths:
        path.unlink()
    return len(paths)


def build(root: str | os.PathLike[str]) -> int:
    """Compile every kernel into the numba cache of the ``elcaps`` package staged under ``root``.

    Runs in its own process with ``root`` first on ``sys.path`` and ``NUMBA_CACHE_DIR`` unset (the
    build step arranges both). A staged tree whose sources differ in any module from the last build
    starts from no cache at all: numba keys a kernel by its own file only, and its cached code has
    its callees inlined, so an edit of a callee alone would ship stale code. Returns the exit
    status: 0, or 1 after one line on stderr.
    """
    root = Path(root).resolve()
    import elcaps

    if Path(elcaps.__file__).resolve().parent != root / "elcaps":
        print(f"elcaps build: the staged package is not the one imported ({elcaps.__file__})", file=sys.stderr)
        return 1
    from .warmup import warmup

    stamp, digest = root.parent / SOURCES_STAMP, sources_digest(root / "elcaps")
    if not stamp.is_file() or stamp.read_text() != digest:
        wipe(root)  # a kernel's cached code inlines its callees, whose edits numba does not see
    out = warmup("panda", say=lambda text: print(f"elcaps build: {text}", flush=True))
    stamp.write_text(digest)
    counts = prune(root)
    print(f"elcaps build: {out['compiled']} kernel signatures compiled into the wheel's cache "
          f"({counts['kept']} files kept, {counts['removed']} stale removed)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(build(sys.argv[1]))
