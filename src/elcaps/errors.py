"""The exception hierarchy: one base, specific subclasses that name the bad value."""

from __future__ import annotations

from collections.abc import Iterable


class ElcapsError(Exception):
    """Base class of every error elcaps raises on bad input."""


class RobotFileNotFoundError(ElcapsError, FileNotFoundError):
    """A URDF, SRDF or model file does not exist."""

    def __init__(self, path: str, what: str = "file") -> None:
        self.path = str(path)
        super().__init__(f"{what} not found: {path}")


class MalformedURDFError(ElcapsError, ValueError):
    """A URDF file cannot be parsed into a kinematic model."""

    def __init__(self, path: str, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"malformed URDF {path}: {reason}")


class MissingMeshError(ElcapsError, FileNotFoundError):
    """A collision mesh referenced by a link cannot be found."""

    def __init__(self, mesh: str, link: str) -> None:
        self.mesh = mesh
        self.link = link
        super().__init__(f"collision mesh {mesh!r} of link {link!r} not found")


class UnknownRobotError(ElcapsError, KeyError):
    """A robot name that is neither known nor an existing URDF path."""

    def __init__(self, name: str, known: Iterable[str]) -> None:
        self.name = name
        self.known = sorted(known)
        super().__init__(f"unknown robot {name!r}; known robots: {', '.join(self.known)} (or a URDF path)")

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class InvalidValueError(ElcapsError, ValueError):
    """A parameter has a value outside what is accepted."""

    def __init__(self, name: str, value: object, expected: str, shown: str | None = None) -> None:
        self.name = name
        self.value = value
        self.expected = expected
        shown = repr(value) if shown is None else shown
        super().__init__(f"invalid {name}: {shown}; expected {expected}")


class UnknownLinkError(ElcapsError, KeyError):
    """A link name the robot does not have (or that has no collision geometry)."""

    def __init__(self, link: str, known: Iterable[str]) -> None:
        self.link = link
        self.known = sorted(known)
        preview = ", ".join(self.known[:8]) + (", …" if len(self.known) > 8 else "")
        super().__init__(f"unknown link {link!r}; links with collision geometry: {preview}")

    def __str__(self) -> str:
        return str(self.args[0])


class ModelFormatError(ElcapsError, ValueError):
    """A model file that is not a valid ``elcaps.model/1`` document."""

    def __init__(self, path: str, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"invalid model file {path}: {reason}")


class UnsupportedJointError(ElcapsError, NotImplementedError):
    """A joint type the compiled kinematics does not handle."""

    def __init__(self, joint: str, kind: str, supported: Iterable[str]) -> None:
        self.joint = joint
        self.kind = kind
        super().__init__(
            f"joint {joint!r} has unsupported type {kind}; supported: {', '.join(sorted(supported))}"
        )


class MalformedSRDFError(ElcapsError, ValueError):
    """An SRDF file that cannot be read (not XML, or a ``<disable_collisions>`` without links)."""

    def __init__(self, path: str, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"malformed SRDF {path}: {reason}")


class NoCollisionGeometryError(ElcapsError, ValueError):
    """A URDF none of whose links has ``<collision>`` geometry: there is nothing to check."""

    def __init__(self, path: str, visual_links: int = 0) -> None:
        self.path = str(path)
        self.visual_links = visual_links
        seen = f" ({visual_links} links have only <visual> geometry)" if visual_links else ""
        super().__init__(
            f"URDF {path} has no collision geometry{seen}; expected at least one link with a "
            "<collision> element (elcaps fits and checks collision geometry, never visual meshes)"
        )


class ModelMismatchError(ElcapsError, ValueError):
    """A model file fitted to another URDF than the robot it is used with."""

    def __init__(self, path: str, urdf: str, reason: str) -> None:
        self.path = str(path)
        self.urdf = str(urdf)
        self.reason = reason
        super().__init__(
            f"model file {path} does not match the collision geometry of {urdf}: {reason}; "
            "expected a model fitted to this URDF (re-run `elcaps fit` on it)"
        )


class ElcapsWarning(UserWarning):
    """Something elcaps could not check and says so (the answer is not affected)."""
