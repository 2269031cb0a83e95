"""The kernels the wheel ships, for processes whose numba cache is not the package's own folder.

``pip install`` compiles elcaps's kernels into the ``__pycache__`` folders beside its modules
(setup.py, docs/cold_start.md). Numba reads them there only if it caches there: with
``NUMBA_CACHE_DIR`` set, or a package folder the user cannot write (a system-wide or container
install run by another user), it reads another folder, which starts empty. :func:`seed` copies the
shipped entries into that folder once, so those processes start warm too. It runs at
``import elcaps``, costs a few milliseconds when there is nothing to copy (a walk of the package's
folders; a marker file per seeded folder), and never fails the import.
``ELCAPS_SHIPPED_KERNELS=0`` turns it off (to measure an empty cache).
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from pathlib import Path
from typing import Any

ENV = "ELCAPS_SHIPPED_KERNELS"
MARKER = ".elcaps-seeded"  # in a seeded folder: the fingerprint of the shipped files it was seeded from
PACKAGE = Path(__file__).resolve().parent


def read_index(path: Path) -> tuple[str, Any, dict[Any, str]] | None:
    """(numba version, source stamp, {key: data file name}) of one numba index, or None if unreadable."""
    try:
        with open(path, "rb") as f:
            version = pickle.load(f)
            stamp, overloads = pickle.loads(f.read())
    except Exception:  # a torn or foreign index is never trusted
        return None
    return version, stamp, overloads


def _numba_folder(module: Path) -> Path | None:
    """The folder numba caches ``module``'s kernels in, or None when it is the package's own."""
    from numba.core import caching, config

    if getattr(config, "CACHE_LOCATOR_CLASSES", None):  # a user's own locators: leave them alone
        return None
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl")  # noqa: B009 - renamed in 0.68
    for cls in impl._locator_classes:
        locator = cls.from_function(_probe, str(module))
        if locator is not None:
            path = Path(locator.get_cache_path())
            return None if path == module.parent / "__pycache__" else path
    return None


def _probe() -> None:  # a function numba's locators take the line number of
    return None


def _copy(source: Path, target: Path) -> None:
    """Copy a file so that a reader sees the whole file or none (write beside it, then rename)."""
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=".elcaps-")
    try:
        with os.fdopen(fd, "wb") as out:
            out.write(source.read_bytes())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _cache_folders(root: Path) -> list[Path]:
    """The ``__pycache__`` folders under ``root`` that hold numba index files (the data is skipped)."""
    found = []
    for folder, subdirs, files in os.walk(root):
        subdirs[:] = [d for d in subdirs if d != "robot_data"]
        if os.path.basename(folder) == "__pycache__":
            subdirs[:] = []
            if any(f.endswith(".nbi") for f in files):
                found.append(Path(folder))
    return found


def _write_index(path: Path, version: str, stamp: Any, overloads: dict[Any, str]) -> None:
    """An index in numba's layout: its version pickled, then the pickled (stamp, overloads)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".elcaps-")
    try:
        with os.fdopen(fd, "wb") as out:
            pickle.dump(version, out, protocol=-1)
            out.write(pickle.dumps((stamp, overloads), protocol=-1))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def source_of(index: Path, package: Path | None = None) -> Path:
    """The module of index ``MOD.qualname-LINE.pyXY.nbi``: ``package/MOD.py`` (``package``: by default
    the folder above the index's ``__pycache__``)."""
    return (index.parent.parent if package is None else package) / (index.name.split(".", 1)[0] + ".py")


def fresh(entry: tuple[str, Any, dict[Any, str]] | None, source: Path) -> bool:
    """Whether an index entry (:func:`read_index`) was written for ``source`` as it is now (its stamp is
    the source's SHA-256; numba < 0.68 stamped file times, which are never fresh here)."""
    return entry is not None and source.is_file() and entry[1] == hashlib.sha256(source.read_bytes()).digest()


def merge_index(index: Path, target: Path, source: Path) -> int:
    """Bring one numba index (of module ``source``) and its data files into folder ``target``;
    return the files written.

    A target index for the same sources and numba keeps its entries and gains the ones it lacks
    (their data files renamed past its own); any other target index is replaced. An index whose
    stamp is not ``source``'s SHA-256 is of no use and is skipped.
    """
    ours = read_index(index)
    if ours is None or not fresh(ours, source):
        return 0  # written for other sources (or by a numba that stamps by file time): of no use
    version, stamp, shipped = ours
    theirs = read_index(target / index.name) if (target / index.name).exists() else None
    merged = dict(theirs[2]) if theirs is not None and theirs[:2] == (version, stamp) else {}
    taken = set(merged.values())
    written = 0
    stem = index.name[: -len(".nbi")]
    for key, name in shipped.items():
        if key in merged or not (index.parent / name).is_file():
            continue
        number = 1
        while f"{stem}.{number}.nbc" in taken:
            number += 1
        new_name = f"{stem}.{number}.nbc"
        _copy(index.parent / name, target / new_name)
        merged[key] = new_name
        taken.add(new_name)
        written += 1
    if written:
        _write_index(target / index.name, version, stamp, merged)
        written += 1
    return written


def _fingerprint(indexes: list[Path]) -> str:
    """What the shipped index files are (name, size, time), to tell a folder seeded from them."""
    parts = []
    for index in indexes:
        st = index.stat()
        parts.append(f"{index.name} {st.st_size} {st.st_mtime_ns}")
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()


def seed(root: Path = PACKAGE) -> int:
    """Copy the entries shipped under ``root`` into numba's cache folder where that is elsewhere.

    Returns the number of files written (0 when numba caches in the package's own folders, when
    every shipped entry is there already, or with ``ELCAPS_SHIPPED_KERNELS=0``).
    """
    if os.environ.get(ENV, "1") == "0":
        return 0
    written = 0
    try:
        for cache in _cache_folders(root):
            modules = sorted(cache.parent.glob("*.py"))
            target = _numba_folder(modules[0]) if modules else None
            if target is None:
                continue
            indexes = sorted(cache.glob("*.nbi"))
            marker, mark = target / MARKER, _fingerprint(indexes)
            if marker.is_file() and marker.read_text() == mark:
                continue  # this folder was seeded from these very files
            for index in indexes:
                written += merge_index(index, target, source_of(index))
            marker.write_text(mark)
    except Exception:  # a cache that cannot be seeded compiles, as without a shipped cache
        return written
    return written
