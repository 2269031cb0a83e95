"""SRDF ``<disable_collisions>``: read a robot's disabled link pairs, write them back with reasons."""

from __future__ import annotations

import hashlib
import os
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

from .._io import atomic_write_text
from ..errors import InvalidValueError, MalformedSRDFError, RobotFileNotFoundError

Pair = tuple[str, str]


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


ELCAPS_MARK = "written by elcaps: disabled link pairs with their reasons"


def written_by_elcaps(srdf_path: str | os.PathLike) -> bool:
    """Whether an SRDF was written by :func:`write_srdf` (``elcaps pairs --srdf-out``): then it lists
    every pair its matrix switched off, adjacent ones included, and nothing else is off."""
    try:
        with open(srdf_path, encoding="utf-8", errors="replace") as f:
            return ELCAPS_MARK in f.read(512)
    except OSError:
        return False


def postures_xml(srdf_path: str | os.PathLike | None) -> list[str]:
    """The ``<group>`` and ``<group_state>`` elements of an SRDF, as XML strings ([] without one).

    A generated SRDF carries them over, so the robot's reference postures (Talos's ``half_sitting``)
    stay known when it is loaded instead of the original (they decide contact by design).
    """
    if srdf_path is None:
        return []
    try:
        root = ET.parse(srdf_path).getroot()
    except (OSError, ET.ParseError):
        return []
    return ["  " + ET.tostring(el, encoding="unicode").strip() for el in root if el.tag in ("group", "group_state")]


def srdf_text(robot_name: str, disabled: Mapping[tuple[str, str], str], extra: Sequence[str] = ()) -> str:
    """The SRDF document (a string) with one ``<disable_collisions>`` per entry of ``disabled``;
    ``extra``: further elements, as XML strings (e.g. :func:`postures_xml`)."""
    lines = ['<?xml version="1.0" encoding="utf-8"?>',
             f"<!-- {ELCAPS_MARK} -->",
             f"<robot name={quoteattr(str(robot_name))}>"]
    for pair, reason in disabled.items():
        if len(pair) != 2 or not all(isinstance(x, str) and x for x in pair):
            raise InvalidValueError("disabled pair", pair, "a pair of two link names")
        a, b = pair
        lines.append(f"  <disable_collisions link1={quoteattr(a)} link2={quoteattr(b)} "
                     f"reason={quoteattr(str(reason))}/>")
    lines.extend(extra)
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def write_srdf(path: str | os.PathLike, robot_name: str, disabled: Mapping[tuple[str, str], str],
               extra: Sequence[str] = ()) -> Path:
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
    text = srdf_text(robot_name, disabled, extra)
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise RobotFileNotFoundError(str(folder), "output folder")
    return atomic_write_text(path, text)


class UnsafeSRDFWarning(UserWarning):
    """An SRDF switches off link pairs whose meshes are known to collide (an audit found them)."""


class SRDFNameWarning(UserWarning):
    """An SRDF names links or joints the robot does not have; those entries were ignored."""


_WARNED: set[tuple[str, type[Warning], str]] = set()
"""(resolved file, category, message) of the SRDF warnings already shown in this process."""


def warn_once(srdf_path: str | os.PathLike, message: str, category: type[Warning], stacklevel: int = 2) -> None:
    """``warnings.warn`` once per (file, category, message) per process.

    Every :func:`load_robot` of a robot re-checks its SRDF, so without this a process that loads
    Talos a thousand times says the same thing a thousand times. A filter that asks for every
    occurrence (``"always"`` or ``"error"``, e.g. ``pytest.warns`` or ``-W error``) is obeyed
    each time; one that hides the warning (``"ignore"``) does not count it as shown.
    ``stacklevel`` counts from the caller of this function.
    """
    action = _filter_action(message, category)
    key = (str(Path(srdf_path).resolve()), category, message)
    if action == "ignore" or (action not in ("always", "error") and key in _WARNED):
        return
    if action not in ("always", "error"):
        _WARNED.add(key)
    warnings.warn(message, category, stacklevel=stacklevel + 1)


def _filter_action(message: str, category: type[Warning]) -> str:
    """The action of the first filter in ``warnings.filters`` that matches (module-specific filters
    are passed over: they decide inside ``warnings.warn``)."""
    for action, msg, cat, mod, lineno in warnings.filters:
        if mod is not None or lineno:
            continue
        if issubclass(category, cat) and (msg is None or msg.match(message)):
            return str(action)
    return str(warnings.defaultaction)  # type: ignore[attr-defined]


# -- what is known about shipped SRDFs ----------------------------------------------------------
#: Audits of SRDF files, keyed by the SHA-256 of the file's bytes: {pair: collision rate} of the
#: pairs the file switches off that collide on the meshes. Measured with
#: ``elcaps pairs ROBOT --audit --audit-samples 20000`` (seed 1); see docs/pairs.md.
KNOWN_UNSAFE_SRDF: dict[str, dict[str, Any]] = {
    # example-robot-data's talos_data/srdf/talos.srdf (10,000 configurations, seed 1)
    "0082d97735c07b5002e0a5095e855cebf1e40cc28cd73e56c5160c66b86c881d": {
        "robot": "talos", "samples": 10_000, "seed": 1, "unsafe": [
            ("torso_2_link", "base_link", 0.7642),
            ("gripper_left_motor_double_link", "gripper_left_fingertip_2_link", 0.4644),
            ("gripper_right_motor_double_link", "gripper_right_fingertip_2_link", 0.4591),
            ("gripper_right_motor_double_link", "gripper_right_fingertip_1_link", 0.1692),
            ("gripper_left_motor_double_link", "gripper_left_fingertip_1_link", 0.1686),
            ("arm_right_5_link", "wrist_right_ft_link", 0.1186),
            ("arm_left_5_link", "wrist_left_ft_link", 0.1139)]},
    # example-robot-data's panda_description/srdf/panda.srdf (10,000 configurations, seed 1)
    "9b2de971460f19c13bc8cc437b674581e83ac0f2d717b47abf69e158b5591f6e": {
        "robot": "panda", "samples": 10_000, "seed": 1, "unsafe": [
            ("panda_link5", "panda_hand", 0.0705),
            ("panda_link5", "panda_link7", 0.0634)]},
    # example-robot-data's ur_description/srdf/ur5.srdf (10,000 configurations, seed 1)
    "795fac2b33de90b3e950c84b5b4105b80f5195924fc678e9a8c42e4430e8e76c": {
        "robot": "ur5", "samples": 10_000, "seed": 1, "unsafe": [
            ("forearm_link", "wrist_3_link", 0.0770),
            ("forearm_link", "wrist_2_link", 0.0450),
            ("base_link", "upper_arm_link", 0.0354)]},
}


def file_digest(path: str | Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def known_unsafe_pairs(srdf_path: str | Path) -> dict[Pair, float]:
    """{(a, b): rate} of the pairs an SRDF switches off that an earlier audit saw collide ({} if unknown)."""
    try:
        entry = KNOWN_UNSAFE_SRDF.get(file_digest(srdf_path))
    except OSError:
        return {}
    if not entry:
        return {}
    return {(a, b): float(r) for a, b, r in entry["unsafe"]}


def warn_if_unsafe(srdf_path: str | Path, stacklevel: int = 3, kept_active: bool = True,
                   in_contact: set[frozenset[str]] | None = None) -> dict[Pair, float]:
    """Warn (:class:`UnsafeSRDFWarning`) when an SRDF is known to switch off colliding pairs; return them.

    ``kept_active``: the message says elcaps keeps those pairs active (the default policy of
    :func:`default_pairs`); False: it says their collisions are missed (the SRDF was accepted).
    ``in_contact``: pairs (as frozensets) in contact at the robot's own reference posture
    (``elcaps.robot.structure.reference_contacts``): they stay off as the SRDF says, and are
    named apart. Returns the pairs that collide and are not in contact by design.
    """
    known = known_unsafe_pairs(srdf_path)
    posture = {p: r for p, r in known.items() if frozenset(p) in (in_contact or set())}
    bad = {p: r for p, r in known.items() if p not in posture}
    if bad:
        entry = KNOWN_UNSAFE_SRDF[file_digest(srdf_path)]
        names = ", ".join(f"{a}–{b} ({100 * r:.1f} %)" for (a, b), r in bad.items())
        also = ""
        if posture:
            also = (f" ({len(posture)} more collide at the robot's reference posture, contact by design, and stay "
                    f"off: {', '.join(f'{a}–{b}' for a, b in posture)})")
        head = (f"{srdf_path} switches off {len(bad)} link pairs whose meshes collide (audit of {entry['samples']} "
                f"configurations, seed {entry['seed']}): {names}{also}; ")
        if kept_active:
            tail = ("elcaps keeps them active (default_pairs, fit, check --srdf, validate); pass accept_srdf=True "
                    "/ --accept-srdf to switch them off as the SRDF says and miss their collisions.")
        else:
            tail = (f"the SRDF was accepted (accept_srdf), so their collisions are missed. Generate pairs with "
                    f"`elcaps pairs {entry['robot']} --srdf-out FILE` instead.")
        warn_once(srdf_path, head + tail, UnsafeSRDFWarning, stacklevel=stacklevel)
    return bad


