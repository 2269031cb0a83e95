"""elcaps: robot self-collision checking with elliptical and circular capsules fitted to URDF meshes.

The public API, by task (each name's home module in brackets):

- **Robots** — :func:`load_robot`, :class:`Robot`, :data:`KNOWN_ROBOTS` (``elcaps.robot``).
- **Shapes** — :class:`Sphere`, :class:`Capsule`, :class:`Ellipsoid`, :class:`EllipticalCapsule`,
  :class:`Shape`, :func:`shape_from_dict` (``elcaps.geometry.shapes``); :func:`distance`,
  :class:`Contact`, :class:`PaperContact` (``elcaps.geometry.narrowphase``).
- **Body models** — :func:`fit` (``elcaps.fitting``), :class:`BodyModel`, :class:`LinkShape` (``elcaps.body``).
- **Checking** — :class:`Checker` (``elcaps.check.checker``).
- **Export** — :func:`to_geometry_model` (``elcaps.export``): a Pinocchio GeometryModel of coal primitives.
- **Link pairs** — :func:`default_pairs` (``elcaps.robot.structure``), :func:`generate_pairs`,
  :class:`PairMatrix` (``elcaps.collision_matrix``), :func:`read_disabled_pairs`, :func:`write_srdf`
  (``elcaps.robot.srdf``).
- **Validation** — :func:`validate`, :class:`ValidationResult` (``elcaps.validation.validate``).
- **Errors** — :class:`ElcapsError` and its subclasses (``elcaps.errors``).

The paper's case study lives in :mod:`elcaps.paper` (``paper_workspace``, ``arm_workspace``), motion
checks in :mod:`elcaps.check.motion`, the exact tier in :mod:`elcaps.check.exact`. See
``docs/architecture.md`` for the package layout.
"""

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _version

from ._shipped_kernels import seed as _seed_kernels
from .body import BodyModel, LinkShape
from .check.checker import Checker
from .collision_matrix import PairMatrix, generate_pairs
from .errors import (
    ElcapsError,
    InvalidValueError,
    MalformedURDFError,
    MissingMeshError,
    ModelFormatError,
    RobotFileNotFoundError,
    UnknownLinkError,
    UnknownRobotError,
    UnsupportedJointError,
)
from .export import to_geometry_model
from .fitting import fit
from .geometry.narrowphase import Contact, PaperContact, distance
from .geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Shape, Sphere, shape_from_dict
from .robot import KNOWN_ROBOTS, Robot, load_robot
from .robot.srdf import read_disabled_pairs, write_srdf
from .robot.structure import default_pairs
from .validation.validate import ValidationResult, validate

_seed_kernels()  # the wheel's compiled kernels, where numba caches elsewhere (read at the first call)

try:
    __version__ = _version("elcaps")  # written once, in pyproject.toml
except PackageNotFoundError:  # pragma: no cover - running from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = [  # noqa: RUF022 - grouped by task, as the docstring
    # robots
    "KNOWN_ROBOTS",
    "Robot",
    "load_robot",
    # shapes and distances
    "Capsule",
    "Contact",
    "Ellipsoid",
    "EllipticalCapsule",
    "PaperContact",
    "Shape",
    "Sphere",
    "distance",
    "shape_from_dict",
    # body models
    "BodyModel",
    "LinkShape",
    "fit",
    # checking
    "Checker",
    "to_geometry_model",
    # link pairs
    "PairMatrix",
    "default_pairs",
    "generate_pairs",
    "read_disabled_pairs",
    "write_srdf",
    # validation
    "ValidationResult",
    "validate",
    # errors
    "ElcapsError",
    "InvalidValueError",
    "MalformedURDFError",
    "MissingMeshError",
    "ModelFormatError",
    "RobotFileNotFoundError",
    "UnknownLinkError",
    "UnknownRobotError",
    "UnsupportedJointError",
]
