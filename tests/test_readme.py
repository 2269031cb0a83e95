"""The README stays in sync with the code and with CI (robot-descriptions style)."""

from __future__ import annotations

import re
from pathlib import Path

from elcaps.cli.main import COMMAND_MODULES, build_parser
from elcaps.robot.files import KNOWN_ROBOTS

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def quick_start_commands() -> list[str]:
    section = README.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```bash\n(.+?)\n```", section, flags=re.S)


def test_quick_start_has_two_commands_run_verbatim_by_ci():
    commands = quick_start_commands()
    assert len(commands) == 2
    assert "elcaps demo" in commands[0] and "pytest" in commands[1]
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    for command in commands:
        assert command.strip() in [line.strip() for line in ci], command


def test_every_cli_command_is_documented_and_registered():
    parser = build_parser()
    registered = set(parser._subparsers._group_actions[0].choices)
    assert registered == set(COMMAND_MODULES)
    for name in COMMAND_MODULES:
        assert f"`elcaps {name}" in README, name


def test_every_known_robot_is_in_the_readme():
    for name in KNOWN_ROBOTS:
        assert f"`{name}`" in README, name


def test_shipped_models_load_for_their_robots(load_cached):
    from elcaps.body import BodyModel
    from elcaps.cli.main import main
    from elcaps.robot.files import SHIPPED_MODELS, shipped_model_path

    for name in SHIPPED_MODELS:
        body = BodyModel.load(shipped_model_path(name), load_cached(name).links)
        assert body.shapes and body.pairs
    assert main(["check", "panda", "--model", "shipped", "--random", "2", "--json"]) == 0
    assert main(["check", "paper-humanoid", "--model", "shipped", "--random", "1"]) == 2
