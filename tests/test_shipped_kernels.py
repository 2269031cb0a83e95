"""The wheel ships compiled kernels (setup.py, elcaps.cli.kernel_cache, docs/cold_start.md).

Checked here without building a wheel (which compiles every kernel, minutes): that the build's
requirements name the runtime dependencies, that numba finds a cache written beside a module
again after the module's files are copied with new file times (what installing a wheel does),
and that pruning keeps exactly the entries of the sources as they are.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

import numba
import pytest
import tomllib

import elcaps
from elcaps._shipped_kernels import seed
from elcaps.cli.kernel_cache import merge_parts, prune, sources_digest, wipe

ROOT = Path(__file__).resolve().parents[1]
content_stamps = pytest.mark.skipif(tuple(int(v) for v in numba.__version__.split(".")[:2]) < (0, 68),
                                    reason="numba < 0.68 stamps its cache by file time: a shipped cache never applies")

MODULE = textwrap.dedent("""
    import numba

    @numba.njit(cache=True)
    def twice(x):
        return 2.0 * x

    if __name__ == "__main__":
        twice(1.5)
        print(sum(twice._cache_hits.values()), sum(twice._cache_misses.values()))
""")


def _names(requirements: list[str]) -> set[str]:
    return {re.split(r"[<>=!~;\[ ]", r, maxsplit=1)[0].lower() for r in requirements}


def test_the_build_requires_every_runtime_dependency() -> None:
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    build = _names(meta["build-system"]["requires"])
    runtime = _names(meta["project"]["dependencies"])
    assert runtime <= build, f"setup.py runs elcaps warmup at build time; add {sorted(runtime - build)}"
    assert build - runtime == {"setuptools", "wheel"}


def _run(folder: Path, **env_vars: str) -> tuple[int, int]:
    """(cache hits, misses) of one fresh process calling the kernel in ``folder/mod.py``."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"} | env_vars
    out = subprocess.run([sys.executable, str(folder / "mod.py")], env=env, capture_output=True, text=True,
                         check=True)
    hits, misses = out.stdout.split()
    return int(hits), int(misses)


@content_stamps
def test_a_cache_built_beside_a_module_survives_copying_it(tmp_path: Path) -> None:
    built, installed = tmp_path / "built", tmp_path / "installed"
    built.mkdir()
    (built / "mod.py").write_text(MODULE)
    assert _run(built) == (0, 1)  # compiled into built/__pycache__
    assert prune(built)["removed"] == 0  # no .pyc: the module ran as a script
    installed.mkdir()
    shutil.copy(built / "mod.py", installed / "mod.py")  # new file time, same bytes
    shutil.copytree(built / "__pycache__", installed / "__pycache__")
    os.utime(installed / "mod.py", (1e9, 1e9))
    assert _run(installed) == (1, 0), "numba did not load the copied cache"


def test_prune_keeps_the_fresh_entries_and_removes_the_stale(tmp_path: Path) -> None:
    (tmp_path / "mod.py").write_text(MODULE)
    _run(tmp_path)
    cache = tmp_path / "__pycache__"
    (cache / "mod.cpython-311.pyc").write_bytes(b"stale")
    (cache / "mod.gone-3.py311.nbi").write_bytes(b"torn")
    (cache / "mod.twice-4.py311.99.nbc").write_bytes(b"orphan")
    kept = sorted(p.name for p in cache.iterdir() if p.name.startswith("mod.twice") and "99" not in p.name)
    assert prune(tmp_path) == {"kept": len(kept), "removed": 3}
    assert sorted(p.name for p in cache.iterdir()) == kept
    (tmp_path / "mod.py").write_text(MODULE + "\n# edited\n")  # the entries no longer belong to the source
    assert prune(tmp_path) == {"kept": 0, "removed": len(kept)}
    assert not any(cache.iterdir())


def _seed(root: Path, **env_vars: str) -> int:
    """``seed(root)`` in a fresh process (numba reads ``NUMBA_CACHE_DIR`` at import)."""
    env = dict(os.environ) | env_vars
    code = f"from pathlib import Path; from elcaps._shipped_kernels import seed; print(seed(Path({str(root)!r})))"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return int(out.stdout.split()[-1])


@content_stamps
def test_shipped_kernels_seed_a_cache_folder_set_elsewhere(tmp_path: Path) -> None:
    package, elsewhere = tmp_path / "pkg", tmp_path / "numba-cache"
    package.mkdir()
    (package / "mod.py").write_text(MODULE)
    _run(package)  # the "wheel": compiled into pkg/__pycache__
    assert _run(package, NUMBA_CACHE_DIR=str(elsewhere), ELCAPS_SHIPPED_KERNELS="0") == (0, 1)  # not seen there
    shutil.rmtree(elsewhere)
    assert _seed(package, NUMBA_CACHE_DIR=str(elsewhere), ELCAPS_SHIPPED_KERNELS="0") == 0
    assert _seed(package, NUMBA_CACHE_DIR=str(elsewhere)) == 2  # one data file, then the index
    assert _seed(package, NUMBA_CACHE_DIR=str(elsewhere)) == 0  # already there
    assert _run(package, NUMBA_CACHE_DIR=str(elsewhere)) == (1, 0), "numba did not load the seeded cache"
    assert seed(package) == 0  # this process caches in the package's folder (no NUMBA_CACHE_DIR): nothing to do


def test_an_edited_module_anywhere_makes_the_build_start_from_no_cache(tmp_path: Path) -> None:
    """A caller's cached code inlines its callees: the build keys the whole cache on every module."""
    package = tmp_path / "elcaps"
    (package / "sub").mkdir(parents=True)
    (package / "a.py").write_text("x = 1\n")
    (package / "sub" / "b.py").write_text("y = 2\n")
    before = sources_digest(package)
    assert sources_digest(package) == before
    (package / "sub" / "b.py").write_text("y = 3\n")
    assert sources_digest(package) != before
    cache = package / "sub" / "__pycache__"
    cache.mkdir()
    for name in ("b.f-1.py311.nbi", "b.f-1.py311.1.nbc", "b.cpython-311.pyc"):
        (cache / name).write_bytes(b"x")
    assert wipe(tmp_path) == 2
    assert [p.name for p in cache.iterdir()] == ["b.cpython-311.pyc"]


@content_stamps
def test_the_halves_caches_merge_into_the_staged_package(tmp_path: Path) -> None:
    """The build's two halves compile into folders of their own; merged, numba finds them in-tree."""
    package, caches = tmp_path / "lib" / "elcaps", tmp_path / "caches"
    package.mkdir(parents=True)
    (package / "mod.py").write_text(MODULE)
    assert _run(package, NUMBA_CACHE_DIR=str(caches / "part0"), ELCAPS_SHIPPED_KERNELS="0") == (0, 1)
    assert not (package / "__pycache__").exists() or not any((package / "__pycache__").glob("*.nbi"))
    assert merge_parts(tmp_path / "lib", caches) == 2  # one data file, then the index
    assert _run(package) == (1, 0), "numba did not load the merged cache"


def _installed_from_a_wheel() -> bool:
    """Whether the elcaps under test is a regular (not editable) install, as CI's ``pip install .``."""
    try:
        url = json.loads(distribution("elcaps").read_text("direct_url.json") or "{}")
    except (PackageNotFoundError, ValueError):
        return False
    return not url.get("dir_info", {}).get("editable", False) and "site-packages" in Path(elcaps.__file__).parts


@content_stamps
@pytest.mark.skipif(not _installed_from_a_wheel() or os.environ.get("ELCAPS_PRECOMPILE") == "0",
                    reason="checks an install built by `pip install .` with the kernel step on")
def test_the_installed_package_starts_with_its_kernels_compiled() -> None:
    """A build step that failed only warns (in pip's output, hidden by default): catch it here. The
    wheel's file list (RECORD) must name the kernels, and numba must find them for these sources."""
    from elcaps.cli.first_run import SENTINELS

    shipped = {Path(str(f)).name.split(".")[0] + "." + Path(str(f)).name.split(".")[1].split("-")[0]
               for f in distribution("elcaps").files or [] if str(f).endswith(".nbi")}
    for module, name in SENTINELS:
        assert f"{module.rsplit('.', 1)[1]}.{name}" in shipped, f"the wheel ships no compiled {module}.{name}"
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    code = "from elcaps.cli.first_run import kernels_cached; print(kernels_cached())"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split()[-1] == "True", f"the installed elcaps ({elcaps.__file__}) has no compiled kernels"
