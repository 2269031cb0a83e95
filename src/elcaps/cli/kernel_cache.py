"""Compiled kernels shipped in the wheel: fill the package's own numba cache at build time.

``pip install .`` builds a wheel; its build step (``setup.py``) runs :func:`build` on the staged
package (``build/lib``) in a fresh process. :func:`build` runs ``elcaps warmup`` there, so numba
writes every kernel's compiled code into the ``__pycache__`` folders beside the staged modules,
then :func:`prune` drops what does not belong to the sources being shipped. The wheel carries
those folders, so the installed package finds its kernels in numba's cache on the first call.

Numba compiles on one core, so on a machine with more, the two halves of the warmup
(``warmup.PARTS``) first run at once, each in a process with a cache folder of its own
(:func:`run_parts`), and are merged into the staged folders (:func:`merge_parts`); the whole
warmup then runs on the result, loading what the halves compiled and compiling what they missed.
``ELCAPS_BUILD_JOBS=1`` runs it on one core.

This works because numba (from 0.68 on) stamps a cache index with the SHA-256 of its source file,
not the file's time: the installed copy of a module has the same bytes, hence the same stamp, as the
staged one it was compiled from. An entry is also keyed by the numba version, the Python
bytecode and the CPU (name and features); where any of those differ (a wheel copied to another
machine, another numba), numba ignores the entry and compiles as before. Where numba caches in
another folder (``NUMBA_CACHE_DIR``, a read-only install), ``elcaps._shipped_kernels.seed`` copies
the entries there at import. See docs/cold_start.md.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from .._shipped_kernels import fresh, merge_index, read_index, source_of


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
            if entry is not None and fresh(entry, source_of(index)):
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


def _packages(root: Path) -> list[Path]:
    """The folders of ``root/elcaps`` that hold modules (the robot data left out)."""
    return sorted({p.parent for p in (root / "elcaps").rglob("*.py") if "robot_data" not in p.parts})


def run_parts(root: Path, caches: Path) -> list[int]:
    """Run the halves of the warmup (``warmup.PARTS``) at once, each in a process of its own with its
    own cache folder ``caches/part<N>`` (no two processes write one index); their exit statuses."""
    from .warmup import PARTS

    procs = [subprocess.Popen([sys.executable, "-m", "elcaps.cli.kernel_cache", "--part", str(part), str(root)],
                              env=dict(os.environ, NUMBA_CACHE_DIR=str(caches / f"part{part}")))
             for part in range(len(PARTS))]
    return [p.wait() for p in procs]


def merge_parts(root: Path, caches: Path) -> int:
    """Merge the part caches under ``caches`` into the ``__pycache__`` folders of the staged
    modules (:func:`elcaps._shipped_kernels.merge_index`); the files written."""
    from numba.core import caching

    subpath = getattr(caching, "_CacheLocator").get_suitable_cache_subpath  # noqa: B009 - numba's own naming
    written = 0
    for package in _packages(root):
        folders = [part / subpath(str(package / "x.py")) for part in sorted(caches.iterdir())]
        for folder in (f for f in folders if f.is_dir()):
            target = package / "__pycache__"
            target.mkdir(exist_ok=True)
            for index in sorted(folder.glob("*.nbi")):
                written += merge_index(index, target, source_of(index, package))
    return written


def _say(text: str) -> None:
    print(f"elcaps build: {text}", flush=True)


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
    if (os.cpu_count() or 1) > 1 and os.environ.get("ELCAPS_BUILD_JOBS") != "1":
        with tempfile.TemporaryDirectory(prefix="elcaps-build-") as caches:
            codes = run_parts(root, Path(caches))
            merged = merge_parts(root, Path(caches))
        _say(f"the two halves ran at once (exit statuses {codes}); {merged} cache files merged")
    # the whole warmup on the merged cache: it loads what the halves compiled and compiles what
    # they did not (nothing, unless a half failed), so the wheel holds every kernel either way
    out = warmup("panda", say=_say)
    stamp.write_text(digest)
    counts = prune(root)
    _say(f"{out['compiled']} kernel signatures compiled in the last pass, {out['loaded']} loaded "
         f"({counts['kept']} cache files kept, {counts['removed']} stale removed)")
    return 0


def _part(part: int) -> int:
    """One half of the warmup (run by :func:`run_parts`)."""
    from .warmup import warmup

    warmup("panda", say=lambda text: _say(f"[half {part + 1}] {text}"), part=part)
    return 0


if __name__ == "__main__":
    if sys.argv[1] == "--part":
        sys.exit(_part(int(sys.argv[2])))
    sys.exit(build(sys.argv[1]))
