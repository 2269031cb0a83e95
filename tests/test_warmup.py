"""``elcaps warmup`` fills numba's cache: a second process (another robot) compiles nothing."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from elcaps.cli import warmup
from elcaps.cli.main import main

_CLI = "import sys; from elcaps.cli.main import main; sys.exit(main(sys.argv[1:]))"


def _warmup(cache, robot: str, cwd) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), ELCAPS_SHIPPED_KERNELS="0")  # an empty cache
    proc = subprocess.run([sys.executable, "-c", _CLI, "warmup", "--robot", robot, "--json"], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=3000)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.slow
@pytest.mark.heavy  # a whole cold compile, twice: minutes, out of CI's budget (run with -m heavy)
def test_warmup_fills_the_cache_for_every_robot(tmp_path):
    cache = tmp_path / "numba-cache"
    first = _warmup(cache, "panda", tmp_path)
    assert first["compiled"] > 50 and str(cache) in first["cache"]
    assert [s["step"] for s in first["steps"]][1].startswith("fit")
    assert any(cache.rglob("*.nbi")), "no index file written into NUMBA_CACHE_DIR"
    second = _warmup(cache, "ur5", tmp_path)  # another robot: the kernels depend on types only
    assert second["compiled"] == 0, [s for s in second["steps"] if s["compiled"]]
    assert second["loaded"] >= 10  # the kernels called from Python (their callees come with them)


def test_kernel_counts_see_the_fitter_and_checker_kernels():
    import elcaps.check.kernels
    import elcaps.fitting._kernels

    names = {d.py_func.__qualname__ for d in warmup._dispatchers()}
    assert {"nelder_mead", "distances_batch", "packed_in_collision"} <= names
    elcaps.fitting._kernels.rotvec_matrix(0.1, 0.2, 0.3)  # compiled or loaded now, if not before
    compiled, loaded = warmup.kernel_counts()  # every overload was either compiled or loaded
    assert compiled + loaded == sum(len(d.overloads) for d in warmup._dispatchers()) >= 1


def test_cache_location_names_numba_cache_dir(monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", "/some/where")
    assert warmup.cache_location().startswith("NUMBA_CACHE_DIR=/some/where")
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    assert warmup.cache_location().startswith("beside the package")


def test_unknown_robot_is_one_line_exit_2(capsys):
    assert main(["warmup", "--robot", "no-such-robot"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no-such-robot" in err[0]


def test_first_run_is_told_from_the_cache(tmp_path):
    """``elcaps.cli.first_run.kernels_cached``: False with an empty numba cache (a fresh process, a
    throw-away NUMBA_CACHE_DIR), and the note names where the cache is."""
    import os
    import subprocess
    import sys

    code = ("from elcaps.cli.first_run import kernels_cached, first_run_note; "
            "print(kernels_cached()); print(first_run_note())")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path), ELCAPS_SHIPPED_KERNELS="0")  # an empty cache
    out = subprocess.run([sys.executable, "-c", code], env=env,
                         capture_output=True, text=True, check=True).stdout.splitlines()
    assert out[0] == "False"
    assert str(tmp_path) in out[1] and "elcaps warmup" in out[1]


def test_the_build_halves_name_real_steps_and_cover_every_step():
    """kernel_cache runs warmup.PARTS at once, then every step: a half naming no step, or leaving one
    to the last (serial) pass, would only cost build time, so it is checked here."""
    steps = warmup._steps("panda")
    assert all(key in steps for part in warmup.PARTS for key in part)
    assert set(warmup.EVERY_STEP) <= set().union(*warmup.PARTS) <= set(steps)
    assert all(part[0] == "load" for part in warmup.PARTS) and warmup.EVERY_STEP[0] == "load"
