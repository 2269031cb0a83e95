"""The command line's contract: bad input is one line on stderr and exit status 2, never a traceback.

Every case runs ``elcaps.cli.main.main(argv)`` in-process (or, where the exit status of a real
process or a pipe matters, ``python -m elcaps.cli.main`` in a subprocess) and checks the exit
status, that stderr is one line naming the flag as typed, that there is no traceback, and that
nothing was written on disk. Output paths are checked before the work starts: the fit is replaced
by a function that fails the test if it is called.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from elcaps.cli.main import main

ROOT = Path(__file__).resolve().parents[1]


def run(argv: list[str], capsys) -> tuple[int, str, str]:
    """``main(argv)``: (exit status, stdout, stderr); argparse's SystemExit counts as a status."""
    try:
        status = main(argv)
    except SystemExit as exc:
        status = exc.code if isinstance(exc.code, int) else 1
    out, err = capsys.readouterr()
    return status, out, err


def one_line_error(err: str, *needles: str) -> str:
    """The single stderr error line, checked: no traceback, mentions every needle.

    One-line library warnings (``elcaps CMD: warning: ...``, e.g. an SRDF known to switch off colliding
    pairs) may come before it; each of them is one line too.
    """
    assert "Traceback" not in err, err
    lines = [line for line in err.strip().splitlines() if ": warning: " not in line]
    assert len(lines) == 1, err
    line = lines[0]
    assert line.startswith("elcaps"), line
    for needle in needles:
        assert needle in line, (needle, line)
    return line


def files_under(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*"))


@pytest.fixture()
def no_fit(monkeypatch):
    """Fail the test if a fit starts: output paths and values must be checked before the work."""

    def refuse(*args, **kwargs):
        raise AssertionError("the fit started before the bad input was reported")

    import elcaps.fitting

    monkeypatch.setattr(elcaps.fitting, "fit", refuse)
    monkeypatch.setattr(sys.modules["elcaps.fitting.fit"], "fit", refuse)


@pytest.fixture()
def in_tmp(tmp_path, monkeypatch):
    """Run in an empty folder; the test asserts it is still empty at the end."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


# -- output paths -------------------------------------------------------------------------------
def test_fit_output_is_a_directory(capsys, in_tmp, no_fit):
    status, _, err = run(["fit", "panda", "-o", str(in_tmp)], capsys)
    assert status == 2
    one_line_error(err, "--output", str(in_tmp), "is a directory")
    assert files_under(in_tmp) == []


def test_fit_output_folder_missing(capsys, in_tmp, no_fit):
    target = in_tmp / "no-such-folder" / "panda.json"
    status, _, err = run(["fit", "panda", "-o", str(target)], capsys)
    assert status == 2
    one_line_error(err, "--output", "does not exist")
    assert files_under(in_tmp) == []


def test_fit_output_under_a_regular_file(capsys, in_tmp, no_fit):
    (in_tmp / "plain").write_text("x")
    status, _, err = run(["fit", "panda", "-o", str(in_tmp / "plain" / "panda.json")], capsys)
    assert status == 2
    one_line_error(err, "--output", "not a folder")
    assert files_under(in_tmp) == [in_tmp / "plain"]


@pytest.mark.parametrize("folder", ["/proc", "/sys"])
def test_fit_output_in_a_read_only_location(capsys, no_fit, folder):
    """/proc and /sys refuse new files even to root (who ignores permission bits)."""
    if not Path(folder).is_dir():
        pytest.skip(f"no {folder} here")
    status, _, err = run(["fit", "panda", "-o", f"{folder}/elcaps-model.json"], capsys)
    assert status == 2
    one_line_error(err, "--output", f"cannot write in {folder}")


def test_render_output_checked_before_the_fit(capsys, in_tmp, no_fit):
    (in_tmp / "picture.png").mkdir()
    status, _, err = run(["render", "panda", "-o", str(in_tmp / "picture.png")], capsys)
    assert status == 2
    one_line_error(err, "--output", "is a directory")
    status, _, err = run(["render", "panda", "-o", "/proc/elcaps.png"], capsys)
    assert status == 2
    one_line_error(err, "--output", "cannot write in /proc")
    assert files_under(in_tmp) == [in_tmp / "picture.png"]


def test_demo_and_workspace_out_must_be_a_folder(capsys, in_tmp, no_fit):
    (in_tmp / "plain").write_text("x")
    status, _, err = run(["demo", "--robot", "panda", "--out", str(in_tmp / "plain")], capsys)
    assert status == 2
    one_line_error(err, "--out", "is a file, not a folder")
    status, _, err = run(["workspace", "--out", str(in_tmp / "plain" / "figures")], capsys)
    assert status == 2
    one_line_error(err, "--out", "is a file, not a folder")
    assert files_under(in_tmp) == [in_tmp / "plain"]


def test_pairs_srdf_out_is_a_directory(capsys, in_tmp):
    status, _, err = run(["pairs", "panda", "--model", "shipped", "--oracle", "shapes", "--samples", "20",
                          "--no-progress", "--srdf-out", str(in_tmp)], capsys)
    assert status == 2
    one_line_error(err, "--srdf-out", "is a directory")
    assert files_under(in_tmp) == []


def test_an_os_error_at_the_write_is_one_line(capsys, in_tmp, monkeypatch):
    """A disk that fills up between the check and the write: one line naming the file, exit 2."""
    import elcaps.tools.render

    def full(robot, body, q, path, **kwargs):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(elcaps.tools.render, "render", full)
    status, _, err = run(["render", "panda", "--model", "shipped", "-o", str(in_tmp / "p.png")], capsys)
    assert status == 2
    one_line_error(err, "p.png", "No space left on device")
    assert files_under(in_tmp) == []


# -- values: one rule per kind, named as typed ------------------------------------------------------
@pytest.mark.parametrize("argv", [
    ["check", "panda", "--model", "shipped", "--seed", "-1"],
    ["bench", "panda", "--seed", "-1"],
    ["demo", "--robot", "panda", "--seed", "-1"],
])
def test_negative_seed(capsys, argv, no_fit):
    status, _, err = run(argv, capsys)
    assert status == 2
    one_line_error(err, "--seed", "non-negative integer", "'-1'")


@pytest.mark.parametrize("argv, flag", [
    (["bench", "panda", "--samples"], "--samples"),
    (["bench", "panda", "--slow-samples"], "--slow-samples"),
    (["demo", "--robot", "panda", "--samples"], "--samples"),
    (["check", "panda", "--model", "shipped", "--random"], "--random"),
    (["fit", "panda", "-o", "m.json", "--max-shapes"], "--max-shapes"),
])
def test_zero_and_negative_counts_give_the_same_message(capsys, in_tmp, no_fit, argv, flag):
    lines = []
    for value in ("0", "-3", "two"):
        status, _, err = run(argv + [value], capsys)
        assert status == 2, (value, err)
        lines.append(one_line_error(err, flag, f"'{value}'"))
    rules = {line.replace("'0'", "V").replace("'-3'", "V").replace("'two'", "V") for line in lines}
    assert len(rules) == 1, lines
    assert files_under(in_tmp) == []


@pytest.mark.parametrize("argv, flag", [
    (["check", "panda", "--model", "shipped", "--cutoff", "-1"], "--cutoff"),
    (["check", "panda", "--model", "shipped", "--cutoff", "nan"], "--cutoff"),
    (["fit", "panda", "-o", "m.json", "--margin", "-0.01"], "--margin"),
    (["fit", "panda", "-o", "m.json", "--refine", "-1"], "--refine"),
    (["workspace", "--step", "0"], "--step"),
    (["workspace", "--step", "-5"], "--step"),
])
def test_out_of_range_numbers(capsys, in_tmp, no_fit, argv, flag):
    status, _, err = run(argv, capsys)
    assert status == 2
    one_line_error(err, flag, "expected")
    assert files_under(in_tmp) == []


def test_q_with_the_wrong_count_says_how_many(capsys, no_fit):
    status, _, err = run(["check", "panda", "--model", "shipped", "--q=0,0,0"], capsys)
    assert status == 2
    one_line_error(err, "--q", "9 comma-separated numbers (nq of panda)", "got 3 values")
    status, _, err = run(["render", "panda", "--model", "shipped", "-o", "/tmp/never-written.png",
                          "--q=0,0"], capsys)
    assert status == 2
    one_line_error(err, "--q", "9 comma-separated numbers (nq of panda)", "got 2 values")
    assert not Path("/tmp/never-written.png").exists()


def test_q_with_words_names_the_flag(capsys):
    status, _, err = run(["check", "panda", "--model", "shipped", "--q=a,b,c,d,e,f,g,h,i"], capsys)
    assert status == 2
    one_line_error(err, "--q", "9 comma-separated numbers")


def test_argparse_errors_are_one_line_that_points_at_the_help(capsys):
    status, _, err = run(["check", "panda", "--method", "nope"], capsys)
    assert status == 2
    one_line_error(err, "--method", "elcaps check --help")


# -- check says which pairs it checks -----------------------------------------------------------------
def test_check_states_its_pairs_and_their_source(capsys, in_tmp):
    """The model's pairs by default; with --srdf, the SRDF's matrix, the number ``pairs`` prints."""
    from elcaps.robot.files import shipped_model_path

    status, out, err = run(["check", "panda", "--model", "shipped", "--random", "2", "--json"], capsys)
    assert status == 0, err
    model_pairs = json.loads(out)["pairs"]
    with open(shipped_model_path("panda")) as fh:
        assert model_pairs == json.load(fh)["pairs"]
    status, out, _ = run(["check", "panda", "--model", "shipped", "--random", "2"], capsys)
    assert f"checking {len(model_pairs)} active link pairs (the model's, from " in out.splitlines()[0]

    srdf = in_tmp / "panda.srdf"
    status, out, err = run(["pairs", "panda", "--model", "shipped", "--oracle", "shapes", "--samples", "50",
                            "--no-progress", "--json", "--srdf-out", str(srdf)], capsys)
    assert status == 0, err
    doc = json.loads(out)
    active = doc["active"] if isinstance(doc["active"], int) else len(doc["active"])
    status, out, err = run(["check", "panda", "--model", "shipped", "--random", "2", "--srdf", str(srdf)], capsys)
    assert status == 0, err
    first = out.splitlines()[0]
    assert f"checking {active} active link pairs (from the SRDF {srdf}" in first, first
    assert f"the model holds {len(model_pairs)}" in first, first


# -- real processes: exit status and pipes -------------------------------------------------------------
def cli(*argv: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "elcaps.cli.main", *argv],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kwargs)


def test_broken_pipe_exits_quietly(tmp_path):
    """``elcaps check panda --random 5000 | head -1``: exit 1, nothing on stderr."""
    proc = cli("check", "panda", "--model", "shipped", "--random", "5000", cwd=tmp_path)
    assert proc.stdout is not None and proc.stderr is not None
    first = proc.stdout.readline()  # what head -1 reads, then it closes the pipe
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 1, err
    assert b"active link pairs" in first
    # nothing about the pipe: no traceback, no error line (one-line library warnings may precede it)
    assert "Traceback" not in err and "Broken pipe" not in err and "BrokenPipe" not in err, err
    assert all(": warning: " in line for line in err.splitlines()), err


def test_bad_output_exit_status_in_a_real_process(tmp_path):
    proc = cli("fit", "panda", "-o", str(tmp_path), cwd=tmp_path)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 2
    one_line_error(err.decode(), "--output", "is a directory")
    assert out == b"" and files_under(tmp_path) == []
