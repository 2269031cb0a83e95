"""elcaps: robot self-collision checking with elliptical and circular capsules fitted to URDF meshes."""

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
from .fitting import fit
from .geometry.narrowphase import Contact, PaperContact, distance
from .geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Shape, Sphere, shape_from_dict
from .paper.workspace import WorkspaceResult, arm_workspace, paper_workspace
from .robot.files import KNOWN_ROBOTS
from .robot.model import Robot, load_robot
from .robot.srdf import read_disabled_pairs, write_srdf
from .robot.structure import default_pairs
from .validation.validate import ValidationResult, validate

__version__ = "0.1.0"

__all__ = [
    "KNOWN_ROBOTS",
    "BodyModel",
    "Capsule",
    "Checker",
    "Contact",
    "ElcapsError",
    "Ellipsoid",
    "EllipticalCapsule",
    "InvalidValueError",
    "LinkShape",
    "MalformedURDFError",
    "MissingMeshError",
    "ModelFormatError",
    "PairMatrix",
    "PaperContact",
    "Robot",
    "RobotFileNotFoundError",
    "Shape",
    "Sphere",
    "UnknownLinkError",
    "UnknownRobotError",
    "UnsupportedJointError",
    "ValidationResult",
    "WorkspaceResult",
    "arm_workspace",
    "default_pairs",
    "distance",
    "fit",
    "generate_pairs",
    "load_robot",
    "paper_workspace",
    "read_disabled_pairs",
    "shape_from_dict",
    "validate",
    "write_srdf",
]
