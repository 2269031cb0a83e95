"""``BodyModel``: the fitted shapes of a robot's links and the active link pairs, and its JSON file."""

from __future__ import annotations

import json
import math
import os
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ._io import atomic_write_text
from .errors import (
    ElcapsError,
    ElcapsWarning,
    InvalidValueError,
    ModelFormatError,
    ModelMismatchError,
    RobotFileNotFoundError,
    UnknownLinkError,
)
from .geometry.shapes import Shape, shape_from_dict

if TYPE_CHECKING:
    from .robot.model import Robot

FORMAT = "elcaps.model/1"
IDENTITY_TOLERANCE = 1e-6
"""Metres: link vertex bounds recorded in ``urdf_identity`` and the robot's may differ by this much."""


@dataclass(frozen=True)
class LinkShape:
    """One shape attached to a link, in the link's frame."""

    link: str
    shape: Shape


@dataclass(eq=False)
class BodyModel:
    """Shapes per link plus active pairs (the ``elcaps.model/1`` document).

    Attributes
    ----------
    robot : str
        The robot's name.
    urdf : str
        The URDF the model was fitted to (informational).
    shapes : list[LinkShape]
        A link may carry several shapes.
    pairs : list[tuple[str, str]]
        Active link pairs, each sorted by the robot's link order when fitted.
    fit : dict
        How the model was made (method, margin, …).
    extra : dict
        Unknown top-level keys, kept on save.
    urdf_identity : dict | None
        What the model records of the URDF's collision geometry
        (:meth:`elcaps.robot.model.Robot.geometry_identity`: file name, and per link the vertex count and
        bounds), checked by :meth:`check_robot`. None in files written before it existed (still
        ``elcaps.model/1``: they load, and the check is skipped with an :class:`ElcapsWarning`).
    """

    robot: str
    urdf: str
    shapes: list[LinkShape]
    pairs: list[tuple[str, str]] = field(default_factory=list)
    fit: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)
    urdf_identity: dict[str, Any] | None = None

    @property
    def cover(self) -> str:
        """What the shapes of each link contain: ``"hull"`` (the link's convex hull; files without a
        ``fit.cover`` entry) or ``"mesh"`` (every triangle and primitive, :mod:`elcaps.fitting.cover`)."""
        return str(self.fit.get("cover", "hull"))

    @property
    def links(self) -> list[str]:
        """Links that carry at least one shape, in order of first appearance."""
        return list(dict.fromkeys(s.link for s in self.shapes))

    def shapes_of(self, link: str) -> list[Shape]:
        """The shapes attached to ``link``."""
        return [s.shape for s in self.shapes if s.link == link]

    def with_pairs(self, pairs: Iterable[Sequence[str]]) -> BodyModel:
        """A copy with another active pair list (each pair two link names, else :class:`InvalidValueError`)."""
        checked = []
        for p in pairs:
            pair = tuple(p)
            if len(pair) != 2 or not all(isinstance(x, str) for x in pair):
                raise InvalidValueError("pair", _preview(p), "two link names (link_a, link_b)")
            checked.append((pair[0], pair[1]))
        return BodyModel(self.robot, self.urdf, list(self.shapes), checked,
                         dict(self.fit), dict(self.extra), self.urdf_identity)

    def stamped(self, robot: Robot) -> BodyModel:
        """A copy recording ``robot``'s collision geometry (``urdf_identity``); fitters call this."""
        return BodyModel(self.robot, self.urdf, list(self.shapes), list(self.pairs), dict(self.fit),
                         dict(self.extra), robot.geometry_identity())

    def check_robot(self, robot: Robot, source: str = "<model>") -> str | None:
        """Check the model belongs to ``robot``: its links, then its URDF's collision geometry.

        Raises :class:`UnknownLinkError` if a shape or pair names a link the robot lacks, and
        :class:`ModelMismatchError` if the recorded ``urdf_identity`` differs from
        ``robot.geometry_identity()``: a link with collision geometry the model does not know (it
        would go unchecked), a link the robot lacks, or a link whose vertex count or bounds differ
        by more than :data:`IDENTITY_TOLERANCE` (e.g. a model fitted to ``panda.urdf`` used on
        ``panda_collision.urdf``). A different URDF file name alone is not an error.

        Returns None when checked; for a model that records no identity (older files) the
        geometry check is skipped, an :class:`ElcapsWarning` says so, and the same sentence is
        returned.
        """
        self.check_links(robot.links)
        if self.urdf_identity is None:
            note = (f"{source} records no urdf_identity (written before elcaps recorded it): "
                    f"not checked against the collision geometry of {robot.urdf_path.name}")
            warnings.warn(note, ElcapsWarning, stacklevel=2)
            return note
        urdf = str(robot.urdf_path)
        mine, theirs = self.urdf_identity["links"], robot.geometry_identity()["links"]
        unknown = [link for link in theirs if link not in mine]
        if unknown:
            raise ModelMismatchError(source, urdf, f"link {unknown[0]!r} has collision geometry in the URDF "
                                     f"but none when the model was fitted to {self.urdf_identity['urdf']}"
                                     + (f" ({len(unknown)} such links)" if len(unknown) > 1 else ""))
        gone = [link for link in mine if link not in theirs]
        if gone:
            raise ModelMismatchError(source, urdf, f"link {gone[0]!r} had collision geometry when fitted "
                                     "but has none in this URDF")
        for link, rec in mine.items():
            now = theirs[link]
            if rec[0] != now[0]:
                raise ModelMismatchError(source, urdf, f"link {link!r} has {now[0]} collision vertices, "
                                         f"{rec[0]} when fitted to {self.urdf_identity['urdf']}")
            worst = max(abs(x - y) for x, y in zip(rec[1:], now[1:], strict=True))
            if worst > IDENTITY_TOLERANCE:
                raise ModelMismatchError(source, urdf, f"link {link!r}: collision geometry bounds moved by "
                                         f"{worst:.3g} m since the fit (tolerance {IDENTITY_TOLERANCE:g} m)")
        return None

    def check_links(self, robot_links: Iterable[str]) -> None:
        """Raise :class:`UnknownLinkError` if a shape or pair names a link not in ``robot_links``."""
        known = set(robot_links)
        for link in self.links + [l for p in self.pairs for l in p]:
            if link not in known:
                raise UnknownLinkError(link, known)

    # -- file format ---------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        doc = dict(self.extra)
        doc.update({
            "format": FORMAT,
            "robot": self.robot,
            "urdf": self.urdf,
            "shapes": [{"link": s.link, **s.shape.to_dict()} for s in self.shapes],
            "pairs": [list(p) for p in self.pairs],
            "fit": self.fit,
        })
        if self.urdf_identity is not None:
            doc["urdf_identity"] = self.urdf_identity
        return doc

    @classmethod
    def from_dict(cls, doc: Any, source: str = "<dict>") -> BodyModel:
        """Read an ``elcaps.model/1`` document; every malformed part raises :class:`ModelFormatError`.

        Each shape field must be a JSON number (not a string, a boolean or null), finite, within
        the shapes' limits (see :mod:`elcaps.geometry.shapes`: sizes > 0 except lengths ≥ 0, rotations
        orthonormal within 1e-6); pairs are two different links that carry shapes, each pair
        once.
        """
        if not isinstance(doc, dict):
            raise ModelFormatError(source, "the top level is not a JSON object")
        if doc.get("format") != FORMAT:
            raise ModelFormatError(source, f"format is {doc.get('format')!r}, expected {FORMAT!r}")
        for key in ("robot", "shapes", "pairs"):
            if key not in doc:
                raise ModelFormatError(source, f"missing key {key!r}")
        for key, kind, name in (("robot", str, "a string"), ("urdf", str, "a string"),
                                ("shapes", list, "a list"), ("pairs", list, "a list"),
                                ("fit", dict, "an object")):
            if key in doc and not isinstance(doc[key], kind):
                raise ModelFormatError(source, f"{key!r} is {_preview(doc[key])}, expected {name}")
        shapes = []
        for i, entry in enumerate(doc["shapes"]):
            if not isinstance(entry, dict) or "link" not in entry:
                raise ModelFormatError(source, f"shapes[{i}] has no 'link'")
            link = entry["link"]
            if not isinstance(link, str) or not link:
                raise ModelFormatError(source, f"shapes[{i}] 'link' is {_preview(link)}, expected a link name")
            try:
                shapes.append(LinkShape(link, shape_from_dict(entry)))
            except ElcapsError as exc:
                raise ModelFormatError(source, f"shapes[{i}] ({entry.get('shape')} on {link}): {exc}") from None
        with_shapes = {s.link for s in shapes}
        pairs: list[tuple[str, str]] = []
        seen: set[frozenset[str]] = set()
        for i, p in enumerate(doc["pairs"]):
            if not (isinstance(p, (list, tuple)) and len(p) == 2 and all(isinstance(x, str) for x in p)):
                raise ModelFormatError(source, f"pairs[{i}] is {_preview(p)}, expected [link_a, link_b]")
            if p[0] == p[1]:
                raise ModelFormatError(source, f"pairs[{i}] is {p!r}: a link paired with itself")
            for link in p:
                if link not in with_shapes:
                    raise ModelFormatError(source, f"pairs[{i}] names {link!r}, which carries no shape")
            if frozenset(p) in seen:
                raise ModelFormatError(source, f"pairs[{i}] {p!r} is listed twice")
            seen.add(frozenset(p))
            pairs.append((p[0], p[1]))
        cover = doc.get("fit", {}).get("cover", "hull")
        if cover not in ("hull", "mesh"):
            raise ModelFormatError(source, f"fit.cover is {_preview(cover)}, expected 'hull' or 'mesh'")
        identity = _identity(doc["urdf_identity"], source) if "urdf_identity" in doc else None
        known = {"format", "robot", "urdf", "shapes", "pairs", "fit", "urdf_identity"}
        extra = {k: v for k, v in doc.items() if k not in known}
        return cls(doc["robot"], doc.get("urdf", ""), shapes, pairs, dict(doc.get("fit", {})), extra, identity)

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model as JSON atomically (a temporary file renamed into place)."""
        return atomic_write_text(path, json.dumps(self.to_dict(), indent=1) + "\n")

    @classmethod
    def load(cls, path: str | os.PathLike, robot_links: Iterable[str] | None = None,
             robot: Robot | None = None) -> BodyModel:
        """Read a model file; with ``robot_links``, also check it names only those links; with
        ``robot``, run :meth:`check_robot` (links and collision geometry)."""
        p = Path(path)
        if not p.is_file():
            raise RobotFileNotFoundError(str(path), "model file")
        try:
            doc = json.loads(p.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ModelFormatError(str(path), f"not JSON: {exc}") from None
        except RecursionError:
            raise ModelFormatError(str(path), "not JSON: nested too deeply") from None
        except OSError as exc:
            raise ModelFormatError(str(path), f"cannot be read: {exc.strerror or exc}") from None
        body = cls.from_dict(doc, str(path))
        if robot_links is not None:
            body.check_links(robot_links)
        if robot is not None:
            body.check_robot(robot, str(path))
        return body


def _preview(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _identity(value: Any, source: str) -> dict[str, Any]:
    """Validate a document's ``urdf_identity``: {"urdf": str, "links": {link: [count, 6 bounds]}}."""
    ok = isinstance(value, dict) and isinstance(value.get("urdf"), str) and isinstance(value.get("links"), dict)
    if ok:
        for link, rec in value["links"].items():
            ok = ok and isinstance(link, str) and isinstance(rec, list) and len(rec) == 7
            ok = ok and isinstance(rec[0], int) and not isinstance(rec[0], bool) and rec[0] > 0
            ok = ok and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                            for x in rec[1:])
            if not ok:
                raise ModelFormatError(source, f"urdf_identity link {link!r} is {_preview(rec)}, expected "
                                       "[vertex count, xmin, ymin, zmin, xmax, ymax, zmax]")
        return {"urdf": value["urdf"], "links": {k: list(v) for k, v in value["links"].items()}}
    raise ModelFormatError(source, f"urdf_identity is {_preview(value)}, expected "
                           '{"urdf": file name, "links": {link: [vertex count, 6 bounds]}}')
