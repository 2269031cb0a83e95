"""The wheel ships every subpackage: pyproject's explicit package list matches the source tree.

CI installs with ``pip install .`` (not editable), so a subpackage missing from the list would be
left out of the install and fail only there.
"""

from __future__ import annotations

from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_listed_in_pyproject():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    src = ROOT / "src"
    found = {".".join(p.parent.relative_to(src).parts) for p in (src / "elcaps").rglob("__init__.py")
             if "__pycache__" not in p.parts}
    assert found - listed == set(), f"subpackages missing from pyproject's packages: {sorted(found - listed)}"
    assert listed - found - {"elcaps.robot_data"} == set(), f"listed but absent: {sorted(listed - found)}"
    assert (ROOT / config["package-dir"]["elcaps.robot_data"] / "__init__.py").is_file()
