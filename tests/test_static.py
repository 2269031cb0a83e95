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


def _mypy() -> subprocess.CompletedProcess:
    pytest.importorskip("mypy", reason="mypy is not installed")
    return _run([sys.executable, "-m", "mypy", "src/elcaps"])


@pytest.mark.slow
def test_mypy_clean():
    out = _mypy()
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr
