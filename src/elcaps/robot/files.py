"""Where robots come from: example-robot-data's share folder, the project's ``robots/`` folder."""

from __future__ import annotations

import importlib.metadata
import importlib.resources
import json
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from ..errors import MalformedURDFError, MissingMeshError, RobotFileNotFoundError


@dataclass(frozen=True)
class KnownRobot:
    """A robot elcaps can load by name."""

    name: str
    urdf: str  # relative to its root (example-robot-data's robots/ folder, or elcaps' robots/)
    srdf: str | None
    free_flyer: bool
    shipped: bool = False  # True: lives in elcaps' own robots/ folder


KNOWN_ROBOTS: dict[str, KnownRobot] = {
    r.name: r
    for r in (
        KnownRobot("talos", "talos_data/robots/talos_reduced.urdf", "talos_data/srdf/talos.srdf", True),
        KnownRobot("g1", "g1_description/urdf/g1_29dof_rev_1_0.urdf", None, True),
        KnownRobot("panda", "panda_description/urdf/panda.urdf", "panda_description/srdf/panda.srdf", False),
        KnownRobot("ur5", "ur_description/urdf/ur5_robot.urdf", "ur_description/srdf/ur5.srdf", False),
        KnownRobot("paper-humanoid", "paper_humanoid/paper_humanoid.urdf", None, False, shipped=True),
    )
}


def example_robot_data_share() -> Path:
    """The ``share`` folder that holds ``example-robot-data/robots`` (package:// root)."""
    dist = importlib.metadata.distribution("example-robot-data")
    for candidate in ("cmeel.prefix/share", "share"):
        path = Path(str(dist.locate_file(candidate)))
        if (path / "example-robot-data" / "robots").is_dir():
            return path
    raise RobotFileNotFoundError("example-robot-data/robots in the installed example-robot-data",
                                 "robot data folder")


def example_robot_data_robots() -> Path:
    """example-robot-data's ``robots`` folder."""
    return example_robot_data_share() / "example-robot-data" / "robots"


def shipped_robots_dir() -> Path:
    """elcaps' own ``robots/`` folder (installed as the ``elcaps.robot_data`` package)."""
    return Path(str(importlib.resources.files("elcaps.robot_data")))


#: The file in a shipped robot's folder that states its active pairs (the paper humanoid's Table I).
PAIRS_FILE = "pairs.json"


def shipped_pairs(name: str) -> list[tuple[str, str]] | None:
    """The pair list a shipped robot's folder states (:data:`PAIRS_FILE`), else None.

    Only robots of :data:`KNOWN_ROBOTS` shipped with elcaps (``robots/``) can have one; the paper
    humanoid's is its Table I likely pairs, written by :func:`elcaps.paper.humanoid_files.write_robot_files`.
    """
    known = KNOWN_ROBOTS.get(name)
    if known is None or not known.shipped:
        return None
    path = (shipped_robots_dir() / known.urdf).parent / PAIRS_FILE
    if not path.is_file():
        return None
    return [(str(a), str(b)) for a, b in json.loads(path.read_text())["pairs"]]


def known_robot_paths(name: str) -> tuple[Path, Path | None]:
    """URDF and SRDF paths of a known robot."""
    known = KNOWN_ROBOTS[name]
    root = shipped_robots_dir() if known.shipped else example_robot_data_robots()
    return root / known.urdf, (root / known.srdf if known.srdf else None)


SHIPPED_MODELS = ("talos", "g1", "panda", "ur5")


def shipped_model_path(name: str) -> Path:
    """The fitted (refined) model elcaps ships for a known robot: ``robots/models/<name>.json``."""
    from ..errors import InvalidValueError

    if name not in SHIPPED_MODELS:
        raise InvalidValueError("robot with a shipped model", name, "one of " + ", ".join(SHIPPED_MODELS))
    return shipped_robots_dir() / "models" / f"{name}.json"


def default_package_dirs() -> list[str]:
    """Folders searched for ``package://`` URIs when none are given."""
    return [str(example_robot_data_share()), str(shipped_robots_dir())]


_PACKAGE = re.compile(r"^package://([^/]+)/(.*)$")


def resolve_uri(uri: str, urdf_dir: Path, package_dirs: list[str]) -> Path | None:
    """Resolve a URDF mesh ``filename`` to an existing path, or None."""
    m = _PACKAGE.match(uri)
    if m:
        pkg, rest = m.groups()
        for base in package_dirs:
            for candidate in (Path(base) / pkg / rest, Path(base) / rest):
                if candidate.is_file():
                    return candidate
        return None
    path = Path(uri[len("file://"):] if uri.startswith("file://") else uri)
    if not path.is_absolute():
        path = urdf_dir / path
    return path if path.is_file() else None


def parse_urdf_tree(urdf: Path, package_dirs: list[str]) -> tuple[dict[str, str | None], dict[str, str]]:
    """Read the link tree and check every collision mesh exists.

    Returns ``(parent, joint_type)``: each link's parent link (None for the root) and the type of
    the joint joining it to its parent. Raises :class:`MalformedURDFError` or
    :class:`MissingMeshError`.
    """
    try:
        root = ET.parse(urdf).getroot()
    except ET.ParseError as exc:
        raise MalformedURDFError(str(urdf), f"XML error: {exc}") from None
    if root.tag != "robot":
        raise MalformedURDFError(str(urdf), f"root element is <{root.tag}>, expected <robot>")
    names = [el.get("name") for el in root.findall("link")]
    links = [n for n in names if n]
    if not links or len(links) < len(names):
        raise MalformedURDFError(str(urdf), "no <link> elements, or a <link> without a name")
    parent: dict[str, str | None] = {n: None for n in links}
    joint_type: dict[str, str] = {}
    for joint in root.findall("joint"):
        p, c = joint.find("parent"), joint.find("child")
        plink, clink = (None if p is None else p.get("link")), (None if c is None else c.get("link"))
        if plink not in parent or clink not in parent or plink is None or clink is None:
            raise MalformedURDFError(str(urdf), f"joint {joint.get('name')!r} names a link that does not exist")
        parent[clink] = plink
        joint_type[clink] = joint.get("type", "")
    for link in root.findall("link"):
        for mesh in link.findall("collision/geometry/mesh"):
            uri = mesh.get("filename", "")
            if resolve_uri(uri, urdf.parent, package_dirs) is None:
                raise MissingMeshError(uri, link.get("name", ""))
    return parent, joint_type


def check_file(path: str | os.PathLike, what: str) -> Path:
    p = Path(path).expanduser()
    if not p.is_file():
        raise RobotFileNotFoundError(str(path), what)
    return p.resolve()
