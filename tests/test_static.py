"""Static checks in the test command: ruff on the code and tests, mypy on the library (issue 14)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=600)


def test_ruff_clean():
    ruff = shutil.which("ruff") or shutil.which("ruff", path=str(Path(sys.executable).parent))
    if ruff is None:
        pytest.skip("ruff is not installed")
    out = _run([ruff, "check", "src", "tests", "benchmarks", "examples"])
    assert out.returncode == 0, out.stdout + out.stderr


#: Where mypy still reports errors (40 in 15 files, measured after brief R3); every other file is clean
#: and must stay so (test_mypy_clean_elsewhere). A fixed area leaves the list.
MYPY_PENDING = ("src/elcaps/check/", "src/elcaps/fitting/",
                "src/elcaps/tools/bench_exact.py")


def _mypy() -> subprocess.CompletedProcess:
    pytest.importorskip("mypy", reason="mypy is not installed")
    return _run([sys.executable, "-m", "mypy", "src/elcaps"])


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="mypy src/elcaps reports 40 errors in 15 files (measured after brief R3, "
                   "all in check/, fitting/, scale/runner.py, tools/bench_exact.py): not yet clean; "
                   "strict: this test fails once they are fixed, so drop the mark then")
def test_mypy_clean():
    out = _mypy()
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr


@pytest.mark.slow
def test_mypy_clean_elsewhere():
    """No mypy error outside MYPY_PENDING (the same run as test_mypy_clean, read per file)."""
    out = _mypy()
    errors = [line for line in out.stdout.splitlines() if ": error:" in line]
    assert out.returncode == 0 or errors, out.stdout[-4000:] + out.stderr  # a crash is not a pass
    elsewhere = [line for line in errors if not line.startswith(MYPY_PENDING)]
    assert not elsewhere, "\n".join(elsewhere)
    pending = {p for p in MYPY_PENDING if any(line.startswith(p) for line in errors)}
    assert pending == set(MYPY_PENDING), f"clean now, remove from MYPY_PENDING: {set(MYPY_PENDING) - pending}"
