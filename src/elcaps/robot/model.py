"""``Robot``: a URDF loaded into Pinocchio, with each link's collision vertices and the link tree."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import (
    InvalidValueError,
    MalformedURDFError,
    NoCollisionGeometryError,
    UnknownLinkError,
    UnknownRobotError,
)
from .files import (
    KNOWN_ROBOTS,
    check_file,
    default_package_dirs,
    known_robot_paths,
    parse_urdf_tree,
)
from .primitives import geometry_vertices

UNIT_NORM_TOLERANCE = 1e-3
"""A quaternion or (cos, sin) pair whose norm is within this of 1 is normalised; farther, rejected."""
_EXACT = 2e-12  # |norm² - 1| below this counts as unit (Pinocchio's isNormalized default is 1e-12 on the norm)
_UNIT_COMPLEX = ("JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned")
_SAMPLE_BLOCK = 65536  # configurations drawn per block by random_configurations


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
        groups = []
        for j, joint in enumerate(self.model.joints):
            kind, i = joint.shortname(), joint.idx_q
            if kind == "JointModelFreeFlyer":
                groups.append((self.model.names[j], "free-flyer quaternion", slice(i + 3, i + 7)))
            elif kind == "JointModelSpherical":
                groups.append((self.model.names[j], "spherical-joint quaternion", slice(i, i + 4)))
            elif kind == "JointModelPlanar":
                groups.append((self.model.names[j], "planar (cos, sin) pair", slice(i + 2, i + 4)))
            elif kind in _UNIT_COMPLEX:
                groups.append((self.model.names[j], "continuous-joint (cos, sin) pair", slice(i, i + 2)))
        self._unit_groups = groups
        self._unit_slices = [sl for _, _, sl in groups]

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
        if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 0:
            raise InvalidValueError("number of configurations", n, "a non-negative integer")
        if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InvalidValueError("seed", seed, "a non-negative integer")
        n = int(n)
        rng = np.random.default_rng(int(seed))
        plan = self._sampling_plan()
        width = sum(k for _, _, k, _, _ in plan)
        q = np.zeros((n, self.nq))
        for start in range(0, n, _SAMPLE_BLOCK):
            rows = q[start:start + _SAMPLE_BLOCK]
            u = rng.random((len(rows), width))
            for kind, i, k, lo, hi in plan:
                w = u[:, :k]
                u = u[:, k:]
                if kind == "uniform":
                    rows[:, i:i + k] = lo + (hi - lo) * w
                elif kind == "angle":
                    ang = 2.0 * np.pi * w[:, 0] - np.pi
                    rows[:, i] = np.cos(ang)
                    rows[:, i + 1] = np.sin(ang)
                else:  # "quaternion": Shoemake, uniform on SO(3), stored (x, y, z, w)
                    r1, r2 = np.sqrt(1.0 - w[:, 0]), np.sqrt(w[:, 0])
                    t1, t2 = 2.0 * np.pi * w[:, 1], 2.0 * np.pi * w[:, 2]
                    quat = np.column_stack([r1 * np.sin(t1), r1 * np.cos(t1), r2 * np.sin(t2), r2 * np.cos(t2)])
                    rows[:, i:i + 4] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        return q

    def _sampling_plan(self) -> list[tuple[str, int, int, np.ndarray, np.ndarray]]:
        """Per joint: (how, first q index written, uniforms consumed per configuration, lo, hi)."""
        lo_all, hi_all = self.lower, self.upper
        none = np.zeros(0)
        plan = []
        for joint in self.model.joints[1:]:
            i, k, kind = joint.idx_q, joint.nq, joint.shortname()
            if kind in ("JointModelFreeFlyer", "JointModelSpherical"):
                plan.append(("quaternion", i + k - 4, 3, none, none))
            elif kind == "JointModelPlanar" or kind in _UNIT_COMPLEX:
                plan.append(("angle", i + k - 2, 1, none, none))
            else:
                lo = np.where(np.isfinite(lo_all[i:i + k]), lo_all[i:i + k], -np.pi)
                hi = np.where(np.isfinite(hi_all[i:i + k]), hi_all[i:i + k], np.pi)
                plan.append(("uniform", i, k, lo, hi))
        return plan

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
        if type(q) is np.ndarray and q.dtype == np.float64:
            arr = q
        else:
            arr = self._numeric(q)
        single = arr.ndim == 1
        if single:
            arr = arr.reshape(1, -1)
        if arr.ndim != 2 or arr.shape[1] != self.nq:
            got = (f"{arr.shape[-1]} values" if single else
                   f"an array of shape {tuple(arr.shape)}")
            raise InvalidValueError(
                "q", q, f"a configuration of {self.nq} values (nq of {self.name}), as ({self.nq},) "
                f"or (N, {self.nq}) for N configurations", shown=got)
        if len(arr) == 1:  # one configuration: plain Python floats are cheaper than numpy calls
            values = arr[0].tolist()
            finite = math.isfinite(sum(values))  # nan and inf propagate through the sum
        else:
            values = None
            with np.errstate(over="ignore", invalid="ignore"):
                finite = math.isfinite(arr.sum())
        if not finite and not np.all(np.isfinite(arr)):  # a huge finite sum can overflow: re-check
            bad = tuple(int(x) for x in np.argwhere(~np.isfinite(arr))[0])
            where = f"q[{bad[1]}]" if single else f"q[{bad[0]}, {bad[1]}]"
            raise InvalidValueError("q", f"non-finite {where} = {arr[bad]}", "finite configuration values",
                                    shown=f"non-finite {where} = {arr[bad]}")
        if self._unit_slices:
            arr = self._normalised(arr, single, values)
        return arr, single

    def _numeric(self, q: object) -> np.ndarray:
        """``q`` as float64, refusing anything that is not numbers (strings, booleans, objects)."""
        try:
            raw = np.asarray(q)
        except (TypeError, ValueError):  # ragged nesting
            raw = None
        if raw is None or raw.dtype.kind not in "iuf":
            preview = repr(q)
            preview = preview if len(preview) <= 60 else preview[:57] + "..."
            raise InvalidValueError("q", q, f"numbers: a configuration of {self.nq} values (nq of {self.name}) "
                                    f"or an (N, {self.nq}) array", shown=preview)
        return raw.astype(np.float64, copy=False)

    def _normalised(self, arr: np.ndarray, single: bool, values: list[float] | None) -> np.ndarray:
        """``arr`` (N, nq) with its unit-norm groups checked, and normalised on a copy if needed.

        ``values`` is ``arr[0].tolist()`` when N = 1 (the cheap path), else None.
        """
        if values is not None:
            n2 = []
            unit = True
            for sl in self._unit_slices:
                total = 0.0
                for x in values[sl]:
                    total += x * x
                n2.append(total)
                unit = unit and abs(total - 1.0) <= _EXACT
            if unit:
                return arr
            sq = np.array(n2)[None, :]
        else:
            sq = np.empty((len(arr), len(self._unit_slices)))
            for g, sl in enumerate(self._unit_slices):
                part = arr[:, sl]
                np.einsum("ij,ij->i", part, part, out=sq[:, g])
            if len(arr) == 0 or np.abs(sq - 1.0).max() <= _EXACT:
                return arr
        norm = np.sqrt(sq)
        bad = np.abs(norm - 1.0) > UNIT_NORM_TOLERANCE
        if bad.any():
            k, g = (int(x) for x in np.argwhere(bad)[0])
            name, what, sl = self._unit_groups[g]
            where = "" if single else f"configuration {k}, "
            raise InvalidValueError(
                "q", float(norm[k, g]),
                f"a unit {what} (norm within {UNIT_NORM_TOLERANCE:g} of 1, which elcaps normalises; "
                "Pinocchio's convention)",
                shown=f"{where}joint {name!r} {what} q[{sl.start}:{sl.stop}] has norm {norm[k, g]:.6g}")
        out = arr.copy()
        for g, sl in enumerate(self._unit_slices):
            out[:, sl] /= norm[:, g:g + 1]
        return out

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

    link_parent, joint_type = parse_urdf_tree(urdf, dirs)
    try:
        root_joint = [pin.JointModelFreeFlyer()] if ff else []
        # relative mesh paths are resolved against the URDF's folder, as the URDF spec intends
        model, collision = _build_models(urdf, root_joint, [str(urdf.parent), *dirs], bool(mimic))
    except (RuntimeError, ValueError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise MalformedURDFError(str(urdf), reason) from None
    vertices: dict[str, list[np.ndarray]] = {}
    geometries: dict[str, list[int]] = {}
    frame_ids: dict[str, int] = {}
    for gid, geom in enumerate(collision.geometryObjects):
        frame = model.frames[geom.parentFrame]
        link = frame.name
        frame_ids[link] = geom.parentFrame
        # geometry placement is relative to the parent joint; express the vertices in the link frame
        link_from_geom = frame.placement.inverse() * geom.placement
        local = geometry_vertices(geom.geometry)
        verts = local @ link_from_geom.rotation.T + link_from_geom.translation
        vertices.setdefault(link, []).append(verts)
        geometries.setdefault(link, []).append(gid)
    links = [link for link in link_parent if link in vertices]
    if not links:
        raise NoCollisionGeometryError(str(urdf), _count_visual_links(urdf))
    merged = {}
    for link in links:
        arr = np.ascontiguousarray(np.vstack(vertices[link]))
        arr.flags.writeable = False
        merged[link] = arr
    robot = Robot(
        name=name, urdf_path=urdf, srdf_path=srdf_path, model=model, collision_model=collision,
        links=links, link_parent=link_parent, link_joint_type=joint_type, frame_ids=frame_ids,
        _vertices=merged, _geometries=geometries, accept_srdf=bool(accept_srdf),
    )
    if srdf_path is not None:
        _load_srdf(robot, srdf_path)
    return robot


def _load_srdf(robot: Robot, srdf_path: Path) -> None:
    """Check the SRDF against the robot (may raise), warn once if unsafe, load its reference states."""
    import warnings

    from .srdf import SRDFNameWarning
    from .structure import srdf_checks

    rejected: Exception | None = None
    try:  # first: the unsafe-pair check looks at the reference postures (structure.reference_contacts)
        pin.loadReferenceConfigurations(robot.model, str(srdf_path), False)
    except (RuntimeError, ValueError) as exc:
        rejected = exc
    srdf_checks(robot, srdf_path, stacklevel=4)  # MalformedSRDFError for a broken or foreign file
    if rejected is not None:
        exc = rejected
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        warnings.warn(f"{srdf_path}: Pinocchio rejected its group states ({reason}); no reference "
                      f"configurations loaded, its disabled pairs are still used", SRDFNameWarning, stacklevel=4)


class MimicJointWarning(UserWarning):
    """A URDF ``<mimic>`` joint loaded otherwise than Pinocchio's ``mimic=True`` would (see load_robot)."""


def _build_models(urdf: Path, root_joint: list, package_dirs: list[str], mimic: bool
                  ) -> tuple[pin.Model, pin.GeometryModel]:
    """Pinocchio model and collision model of ``urdf``, mimic joints as :func:`load_robot` documents."""
    import warnings

    if mimic:
        frozen = _fixed_mimics(urdf)
        if frozen:
            warnings.warn(f"{urdf.name}: fixed joints carry a <mimic> of a moving joint; the URDF declares them "
                          f"fixed, so their links do not follow the primary (Pinocchio 4.1 cannot build them as "
                          f"mimics here): {', '.join(frozen)}", MimicJointWarning, stacklevel=4)
    try:
        model = pin.buildModelFromUrdf(str(urdf), *root_joint, mimic=mimic)
    except (RuntimeError, ValueError) as exc:
        if not mimic or "mimic" not in str(exc).lower():
            raise
        model = pin.buildModelFromUrdf(str(urdf), *root_joint)
        warnings.warn(f"{urdf.name}: Pinocchio cannot build its mimic joints ({str(exc).splitlines()[0]}); "
                      f"they are loaded as independent joints with their own coordinates: "
                      f"{', '.join(_mimic_joint_names(urdf))}", MimicJointWarning, stacklevel=4)
    collision = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION, package_dirs=package_dirs)
    return model, collision


def _fixed_mimics(urdf: Path) -> list[str]:
    """Names of the fixed joints of ``urdf`` that carry a ``<mimic>`` of a moving joint."""
    import xml.etree.ElementTree as ET

    joints = ET.parse(urdf).getroot().findall("joint")  # parse_urdf_tree has already checked the XML
    kinds = {j.get("name"): j.get("type") for j in joints}
    return [j.get("name", "") for j in joints if j.get("type") == "fixed" and j.find("mimic") is not None
            and kinds.get(j.find("mimic").get("joint")) in ("revolute", "continuous", "prismatic")]


def _mimic_joint_names(urdf: Path) -> list[str]:
    """Names of the joints of ``urdf`` that carry a ``<mimic>``."""
    import xml.etree.ElementTree as ET

    return [j.get("name", "") for j in ET.parse(urdf).getroot().findall("joint") if j.find("mimic") is not None]


def _count_visual_links(urdf: Path) -> int:
    """How many links of ``urdf`` have ``<visual>`` elements (for the no-collision message)."""
    import xml.etree.ElementTree as ET

    try:
        return sum(1 for link in ET.parse(urdf).getroot().findall("link") if link.find("visual") is not None)
    except ET.ParseError:
        return 0
