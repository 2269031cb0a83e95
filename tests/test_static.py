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


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="mypy src/elcaps reports 47 errors in 19 files (measured after brief R2, "
                   "all in geometry/, fitting/, check/, robot/model, validation/, tools/, scale/): not yet clean; "
                   "strict: this test fails once they are fixed, so drop the mark then")
def test_mypy_clean():
    pytest.importorskip("mypy", reason="mypy is not installed")
    out = _run([sys.executable, "-m", "mypy", "src/elcaps"])
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr
