"""SRDF ``<disable_collisions>``: read a robot's disabled link pairs, write them back with reasons."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from xml.sax.saxutils import quoteattr

from .._io import atomic_write_text
from ..errors import InvalidValueError, MalformedSRDFError, RobotFileNotFoundError


def read_disabled_pairs(srdf_path: str | os.PathLike) -> dict[tuple[str, str], str]:
    """The ``<disable_collisions link1= link2= reason=>`` entries of an SRDF file.

    Parameters
    ----------
    srdf_path : path of the SRDF file.

    Returns
    -------
    dict[(link1, link2), reason]
        Keys are the link names as written in the file (``(link1, link2)``); an unordered pair that
        appears twice keeps its first entry. A missing ``reason`` attribute reads as ``""``. Link
        names are not checked against any robot (an SRDF may name links without geometry).

    Raises
    ------
    RobotFileNotFoundError : the file does not exist.
    MalformedSRDFError : the file is not XML, or an entry lacks ``link1``/``link2``.
    """
    path = Path(srdf_path)
    root = _root(path)
    out: dict[tuple[str, str], str] = {}
    seen: set[frozenset[str]] = set()
    for elem in root.iter("disable_collisions"):
        a, b = elem.get("link1"), elem.get("link2")
        if not a or not b:
            raise MalformedSRDFError(str(path), f"<disable_collisions> without link1/link2: {ET.tostring(elem)!r}")
        key = frozenset((a, b))
        if key in seen:
            continue
        seen.add(key)
        out[(a, b)] = elem.get("reason", "")
    return out


def read_group_state_joints(srdf_path: str | os.PathLike) -> dict[str, list[str]]:
    """``<group_state name=>`` -> the joint names of its ``<joint name=>`` entries, as written.

    Raises
    ------
    RobotFileNotFoundError, MalformedSRDFError : as :func:`read_disabled_pairs`.
    """
    root = _root(srdf_path)
    out: dict[str, list[str]] = {}
    for state in root.iter("group_state"):
        name = state.get("name") or "(unnamed)"
        out.setdefault(name, []).extend(j.get("name") or "(unnamed)" for j in state.iter("joint"))
    return out


def _root(srdf_path: str | os.PathLike) -> ET.Element:
    path = Path(srdf_path)
    if not path.is_file():
        raise RobotFileNotFoundError(str(path), "SRDF file")
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise MalformedSRDFError(str(path), str(exc)) from None
    except (ValueError, LookupError, UnicodeError) as exc:  # e.g. an unknown encoding in the declaration
        raise MalformedSRDFError(str(path), f"{type(exc).__name__}: {exc}") from None


def srdf_text(robot_name: str, disabled: Mapping[tuple[str, str], str]) -> str:
    """The SRDF document (a string) with one ``<disable_collisions>`` per entry of ``disabled``."""
    lines = ['<?xml version="1.0" encoding="utf-8"?>',
             "<!-- written by elcaps: disabled link pairs with their reasons -->",
             f"<robot name={quoteattr(str(robot_name))}>"]
    for pair, reason in disabled.items():
        if len(pair) != 2 or not all(isinstance(x, str) and x for x in pair):
            raise InvalidValueError("disabled pair", pair, "a pair of two link names")
        a, b = pair
        lines.append(f"  <disable_collisions link1={quoteattr(a)} link2={quoteattr(b)} "
                     f"reason={quoteattr(str(reason))}/>")
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def write_srdf(path: str | os.PathLike, robot_name: str, disabled: Mapping[tuple[str, str], str]) -> Path:
    """Write an SRDF with ``<disable_collisions link1= link2= reason=>`` for every disabled pair.

    The file is written atomically (a temporary file in the same folder, then ``os.replace``).
    Pinocchio's ``removeCollisionPairs`` accepts it.

    Parameters
    ----------
    path : the SRDF file to write.
    robot_name : the ``<robot name=>`` attribute.
    disabled : {(link_a, link_b): reason}, e.g. :attr:`PairMatrix.disabled`.

    Returns
    -------
    Path : the path written.
    """
    text = srdf_text(robot_name, disabled)
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise RobotFileNotFoundError(str(folder), "output folder")
    return atomic_write_text(path, text)
