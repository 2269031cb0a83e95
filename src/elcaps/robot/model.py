"""``Robot``: a URDF loaded into Pinocchio, with each link's collision vertices and the link tree.

:func:`load_robot` resolves a known name or a path and builds the :class:`Robot`; reading the files is
:mod:`.loading`'s, checking and sampling configurations :mod:`.configurations`'.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import InvalidValueError, UnknownLinkError, UnknownRobotError
from . import configurations
from .configurations import UNIT_NORM_TOLERANCE
from .files import KNOWN_ROBOTS, check_file, default_package_dirs, known_robot_paths
from .loading import MimicJointWarning, load_srdf, read_urdf

__all__ = ["UNIT_NORM_TOLERANCE", "MimicJointWarning", "Robot", "load_robot"]


@dataclass(eq=False)
class Robot:
    """A robot: Pinocchio model, collision geometry, per-link vertices and the link tree.

    Attributes
    ----------
    name : str
        The known name, or the URDF file's stem.
    urdf_path, srdf_path : Path, Path | None
    model : pinocchio.Model
    collision_model : pinocchio.GeometryModel
        The URDF's collision geometry (coal meshes and primitives), no pairs added.
    links : list[str]
        Names of the links that have collision geometry, in URDF order.
    link_parent : dict[str, str | None]
        Every URDF link's parent link (None for the root), fixed joints included.
    frame_ids : dict[str, int]
        Pinocchio frame index of every link in ``links``.
    accept_srdf : bool
        Follow the SRDF's ``<disable_collisions>`` exactly, known-colliding pairs included
        (:func:`elcaps.robot.structure.default_pairs`); default False: those pairs stay active.
    """

    name: str
    urdf_path: Path
    srdf_path: Path | None
    model: pin.Model
    collision_model: pin.GeometryModel
    links: list[str]
    link_parent: dict[str, str | None]
    link_joint_type: dict[str, str]
    frame_ids: dict[str, int]
    _vertices: dict[str, np.ndarray] = field(repr=False)
    _geometries: dict[str, list[int]] = field(repr=False)
    accept_srdf: bool = False
    _unit_groups: list[tuple[str, str, slice]] = field(init=False, repr=False)
    _unit_slices: list[slice] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # unit-norm coordinate groups (quaternions, (cos, sin) pairs), precomputed for check_configurations
        self._unit_groups = configurations.unit_groups(self.model)
        self._unit_slices = [sl for _, _, sl in self._unit_groups]

    # -- geometry ------------------------------------------------------------------------------
    def __repr__(self) -> str:
        """One line: name, nq, links with collision geometry, candidate link pairs, the SRDF."""
        n = len(self.links)
        srdf = self.srdf_path.name if self.srdf_path is not None else "no SRDF"
        return f"Robot({self.name!r}, nq={self.nq}, {n} links, {n * (n - 1) // 2} link pairs, {srdf})"

    def vertices(self, link: str) -> np.ndarray:
        """(K, 3) collision vertices of ``link`` in the link's frame (read-only)."""
        self._check_link(link)
        return self._vertices[link]

    def geometry_ids(self, link: str) -> list[int]:
        """Indices in ``collision_model.geometryObjects`` of ``link``'s collision geometries."""
        self._check_link(link)
        return list(self._geometries[link])

    def _check_link(self, link: str) -> None:
        if link not in self._vertices:
            raise UnknownLinkError(link, self.links)

    def parent_with_geometry(self, link: str) -> str | None:
        """Nearest ancestor of ``link`` that has collision geometry (None if there is none)."""
        if link not in self.link_parent:
            raise UnknownLinkError(link, self.link_parent)
        p = self.link_parent[link]
        while p is not None and p not in self._vertices:
            p = self.link_parent[p]
        return p

    # -- configurations ------------------------------------------------------------------------
    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def lower(self) -> np.ndarray:
        """(nq,) lower position limits (±inf where there are none)."""
        return np.where(np.abs(self.model.lowerPositionLimit) > 1e300, -np.inf, self.model.lowerPositionLimit)

    @property
    def upper(self) -> np.ndarray:
        """(nq,) upper position limits (±inf where there are none)."""
        return np.where(np.abs(self.model.upperPositionLimit) > 1e300, np.inf, self.model.upperPositionLimit)

    def neutral(self) -> np.ndarray:
        """(nq,) Pinocchio's neutral configuration."""
        return pin.neutral(self.model)

    def reference_configurations(self) -> dict[str, np.ndarray]:
        """The SRDF's named configurations, name -> (nq,) (empty without an SRDF)."""
        out = {}
        for item in self.model.referenceConfigurations:
            name, q = (item.key(), item.data()) if hasattr(item, "key") else item
            out[str(name)] = np.array(q, dtype=np.float64)
        return out

    def reference_configuration(self, name: str) -> np.ndarray:
        """(nq,) a named configuration from the SRDF (e.g. Talos's ``half_sitting``)."""
        refs = self.reference_configurations()
        if name not in refs:
            raise InvalidValueError("reference configuration", name, "one of: " + (", ".join(refs) or "(none)"))
        return refs[name]

    def outside_limits(self, q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """Which coordinates of ``q`` (nq,) or (N, nq) lie outside the joint limits by more than ``tol``.

        Returns the same shape as ``q``, bool. Coordinates without limits (±inf) are never outside.
        The checker does not enforce limits (a configuration outside them is still checked, as coal
        and Pinocchio do); this is for callers that want to warn, as ``elcaps check`` does.
        """
        Q = np.asarray(q, dtype=np.float64)
        return (Q < self.lower - tol) | (Q > self.upper + tol)

    def joint_coordinates(self) -> dict[str, tuple[int, int, str]]:
        """Joint name -> (idx_q, nq, Pinocchio short name) of every joint, the universe left out, in
        Pinocchio's order: the joint owns ``q[idx_q : idx_q + nq]``."""
        model = self.model
        return {str(model.names[j]): (model.joints[j].idx_q, model.joints[j].nq, model.joints[j].shortname())
                for j in range(1, model.njoints)}

    def joint_of_coordinate(self, i: int) -> str:
        """Name of the joint that owns configuration coordinate ``q[i]``."""
        for name, (idx_q, nq, _) in self.joint_coordinates().items():
            if idx_q <= i < idx_q + nq:
                return name
        raise InvalidValueError("configuration coordinate", i, f"an index in [0, {self.nq})")

    def random_configurations(self, n: int, seed: int = 0) -> np.ndarray:
        """(n, nq) configurations drawn uniformly within the joint limits.

        Bounded joints are uniform in their limits (±π where a limit is missing); continuous
        joints get a uniform angle (stored as cos, sin); free-flyer and planar bases get zero
        translation and a uniform random orientation (self-collision does not depend on the
        base pose); spherical joints a uniform random orientation (Shoemake's method).

        Configuration ``i`` depends only on ``seed`` and ``i``, never on ``n``: every
        configuration consumes the same fixed number of uniform draws, in order, from
        ``numpy.random.default_rng(seed)``, so ``random_configurations(40, s)`` is the first 40
        rows of ``random_configurations(100, s)`` (``--random 40`` is a prefix of
        ``--random 100``). Drawn in blocks, so memory stays bounded for large ``n``.
        """
        plan = configurations.sampling_plan(self.model, self.lower, self.upper)
        return configurations.random_configurations(plan, self.nq, n, seed)

    def check_configurations(self, q: object) -> tuple[np.ndarray, bool]:
        """Validate ``q`` (nq,) or (N, nq); return it as (N, nq) float64 and whether it was single.

        Raises :class:`InvalidValueError` for non-numeric input (strings, booleans, objects,
        ragged lists), a wrong number of values, or non-finite values.

        Unit-norm coordinates follow Pinocchio (``pin.isNormalized`` / ``pin.normalize``): the
        quaternion of a free-flyer or spherical joint and the (cos, sin) pair of a continuous
        (revolute-unbounded) or planar joint must have norm 1. A norm within
        :data:`UNIT_NORM_TOLERANCE` (1e-3) of 1 is normalised (on a copy: ``q`` itself is never
        changed; norms already within 1e-12 of 1 are left bit-identical); a norm farther from 1
        (including a zero quaternion) raises :class:`InvalidValueError` naming the joint, the
        configuration and the norm.
        """
        return configurations.check_configurations(q, self.nq, self.name, self._unit_groups, self._unit_slices)

    # -- kinematics (reference implementation through Pinocchio) -------------------------------
    def link_placements(self, q: np.ndarray) -> dict[str, pin.SE3]:
        """World placement of every link with geometry at one configuration ``q`` (nq,)."""
        data = self.model.createData()
        pin.forwardKinematics(self.model, data, np.asarray(q, dtype=np.float64))
        pin.updateFramePlacements(self.model, data)
        return {link: data.oMf[fid].copy() for link, fid in self.frame_ids.items()}

    def geometry_identity(self) -> dict:
        """What a model file records of the URDF it was fitted to (``urdf_identity``).

        ``{"urdf": file name, "links": {link: [vertex count, xmin, ymin, zmin, xmax, ymax, zmax]}}``
        for every link with collision geometry, the bounds of its collision vertices in the link
        frame (metres). :meth:`elcaps.body.BodyModel.check_robot` compares it within
        :data:`elcaps.body.IDENTITY_TOLERANCE`.
        """
        links = {}
        for link in self.links:
            v = self._vertices[link]
            links[link] = [len(v), *(float(x) for x in v.min(axis=0)), *(float(x) for x in v.max(axis=0))]
        return {"urdf": self.urdf_path.name, "links": links}

    def summary(self) -> list[dict]:
        """One row per link with geometry: link, geometry count and kinds, vertex count."""
        rows = []
        for link in self.links:
            kinds = sorted({type(self.collision_model.geometryObjects[g].geometry).__name__
                            for g in self._geometries[link]})
            rows.append({"link": link, "geometries": len(self._geometries[link]),
                         "kinds": ",".join(kinds), "vertices": len(self._vertices[link])})
        return rows


def load_robot(
    name_or_path: str | os.PathLike,
    package_dirs: Sequence[str | os.PathLike] | None = None,
    srdf: str | os.PathLike | None = None,
    free_flyer: bool | None = None,
    accept_srdf: bool = False,
    mimic: bool = False,
) -> Robot:
    """Load a robot by known name (``talos``, ``g1``, ``panda``, ``ur5``, ``paper-humanoid``) or URDF path.

    Parameters
    ----------
    name_or_path : a known name or the path of a URDF file.
    package_dirs : extra folders searched for ``package://`` URIs (example-robot-data's share
        folder is always searched).
    srdf : an SRDF file; known robots default to their shipped SRDF.
    free_flyer : give the root a free-flyer joint; known robots default to what their
        example-robot-data loader does, URDF paths to False.
    accept_srdf : follow the SRDF's disabled pairs exactly, also those the shipped audit table
        (``elcaps.robot.srdf.KNOWN_UNSAFE_SRDF``) saw collide on the meshes (default: they stay active).
    mimic : load URDF ``<mimic>`` joints as Pinocchio mimic joints (default False; see docs/mimic.md).
        False is Pinocchio's and example-robot-data's convention (Panda has nq 9): each mimic joint is
        an independent joint with its own coordinate and limits, which covers every configuration the
        coupled robot can reach (so no collision of the real robot is missed) plus some it cannot.
        True couples them: they have no coordinate of their own
        (``q_secondary = multiplier * q_primary + offset``), so ``nq`` counts only the primaries
        (Panda: 8). If Pinocchio cannot build them (it needs every primary before its mimics in
        its depth-first joint order), they are loaded as independent
        joints and a ``MimicJointWarning`` names them. A ``fixed`` joint with a ``<mimic>`` (Talos's
        grippers in ``talos_reduced.urdf``) stays fixed, as the URDF declares, with a
        ``MimicJointWarning``. False: Pinocchio's ``mimic=False`` (mimic joints independent).

    The SRDF is checked once the robot is built (``elcaps.robot.structure.check_srdf``): another robot's
    SRDF raises :class:`MalformedSRDFError`, unknown names give an ``SRDFNameWarning``, a
    known-unsafe file an ``UnsafeSRDFWarning``. When Pinocchio rejects the SRDF's group states
    (``loadReferenceConfigurations``), the file's disabled pairs are still used and an
    ``SRDFNameWarning`` names the file and Pinocchio's reason (no reference configurations).
    Each SRDF warning is shown once per file and message in a process
    (:func:`elcaps.robot.srdf.warn_once`), however often the robot is loaded.
    """
    key = str(name_or_path)
    if key in KNOWN_ROBOTS:
        urdf, default_srdf = known_robot_paths(key)
        name, ff = key, KNOWN_ROBOTS[key].free_flyer
        srdf = srdf if srdf is not None else default_srdf
    elif key.lower().endswith((".urdf", ".xml")) or os.sep in key or Path(key).exists():
        urdf = check_file(key, "URDF file")
        name, ff = urdf.stem, False
    else:
        raise UnknownRobotError(key, KNOWN_ROBOTS)
    if free_flyer is not None:
        ff = free_flyer
    urdf = check_file(urdf, "URDF file")
    srdf_path = check_file(srdf, "SRDF file") if srdf is not None else None
    dirs = [str(Path(d)) for d in (package_dirs or [])] + default_package_dirs()
    robot = Robot(name=name, urdf_path=urdf, srdf_path=srdf_path, accept_srdf=bool(accept_srdf),
                  **read_urdf(urdf, bool(ff), dirs, bool(mimic)))
    if srdf_path is not None:
        load_srdf(robot, srdf_path)
    return robot
