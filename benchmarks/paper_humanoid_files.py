"""Regenerate the paper humanoid's shipped files in ``robots/paper_humanoid/``.

``python benchmarks/paper_humanoid_files.py [DIR]`` writes the URDF, its STL meshes, both body
models, DIMENSIONS.md and pairs.json (the paper's Table I likely pairs) from ``DIMENSIONS`` in
``src/elcaps/paper/humanoid.py`` (default DIR: the repository's ``robots/paper_humanoid``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from elcaps.paper.humanoid_files import write_robot_files

DEFAULT_DIR = Path(__file__).resolve().parents[1] / "robots" / "paper_humanoid"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("directory", nargs="?", default=str(DEFAULT_DIR), help="output folder")
    args = parser.parse_args()
    print(write_robot_files(args.directory))


if __name__ == "__main__":
    main()
