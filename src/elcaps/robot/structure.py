"""Structural pair rules: which link pairs a robot's link tree, its joints and its SRDF rule out.

Every pair is a tuple ``(a, b)`` of two links of ``robot.links`` with ``a`` before ``b`` in that
order, and pair lists are sorted by ``(index(a), index(b))``. These rules need no sampling; the
sampled matrix with MoveIt's reasons is :mod:`elcaps.collision_matrix`.
"""

from __future__ import annotations

import weakref
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InvalidValueError, MalformedSRDFError, UnknownLinkError
from .srdf import (
    Pair,
    SRDFNameWarning,
    known_unsafe_pairs,
    read_disabled_pairs,
    read_group_state_joints,
    warn_if_unsafe,
    warn_once,
    written_by_elcaps,
)

if TYPE_CHECKING:
    from .model import Robot



# -- the link tree ------------------------------------------------------------------------------
def link_index(robot: Robot) -> dict[str, int]:
    return {link: i for i, link in enumerate(robot.links)}


def ordered_pair(robot: Robot, a: str, b: str) -> Pair:
    """``(a, b)`` ordered by ``robot.links``; raises :class:`UnknownLinkError` or InvalidValueError."""
    idx = link_index(robot)
    for link in (a, b):
        if link not in idx:
            raise UnknownLinkError(link, robot.links)
    if a == b:
        raise InvalidValueError("pair", (a, b), "two different links")
    return (a, b) if idx[a] < idx[b] else (b, a)


def sort_pairs(robot: Robot, pairs: Iterable[Pair]) -> list[Pair]:
    idx = link_index(robot)
    return sorted(pairs, key=lambda p: (idx[p[0]], idx[p[1]]))


def all_pairs(robot: Robot) -> list[Pair]:
    """Every pair of links with collision geometry, ``len(links)·(len(links)−1)/2`` of them."""
    links = robot.links
    return [(links[i], links[j]) for i in range(len(links)) for j in range(i + 1, len(links))]


def adjacent_pairs(robot: Robot) -> list[Pair]:
    """Pairs of links next to each other in the link tree, links without geometry collapsed.

    Two links with geometry are adjacent when the tree path between them passes only through
    links without geometry (MoveIt's rule: the neighbours of a link without geometry are made
    adjacent to each other). So a child is adjacent to ``robot.parent_with_geometry(child)``,
    and two children that meet at a geometry-less link are adjacent to each other too.
    """
    has_geom = set(robot.links)
    neighbours: dict[str, set[str]] = {link: set() for link in robot.link_parent}
    for child, parent in robot.link_parent.items():
        if parent is not None:
            neighbours.setdefault(parent, set()).add(child)
            neighbours[child].add(parent)
    found: set[Pair] = set()
    for start in robot.links:
        stack = list(neighbours.get(start, ()))
        seen = {start}
        while stack:
            link = stack.pop()
            if link in seen:
                continue
            seen.add(link)
            if link in has_geom:
                found.add(ordered_pair(robot, start, link))
            else:
                stack.extend(neighbours.get(link, ()))
    return sort_pairs(robot, found)


def rigid_pairs(robot: Robot) -> list[Pair]:
    """Pairs whose two links move with the same Pinocchio joint (constant relative pose)."""
    joint = {link: robot.model.frames[robot.frame_ids[link]].parentJoint for link in robot.links}
    return [(a, b) for a, b in all_pairs(robot) if joint[a] == joint[b]]


def srdf_disabled_pairs(robot: Robot, srdf_path: str | None = None) -> dict[Pair, str]:
    """The robot's SRDF ``<disable_collisions>`` pairs among ``robot.links`` -> reason.

    Entries naming a link without collision geometry are left out (they disable nothing).
    ``srdf_path`` defaults to ``robot.srdf_path``; no SRDF gives ``{}``. The SRDF's names are
    checked (:func:`check_srdf`) and a known-unsafe file warned about (:func:`warn_if_unsafe`),
    once per robot and file.
    """
    path = srdf_path if srdf_path is not None else robot.srdf_path
    if path is None:
        return {}
    srdf_checks(robot, path, stacklevel=5)
    idx = link_index(robot)
    out: dict[Pair, str] = {}
    for (a, b), reason in read_disabled_pairs(path).items():
        if a in idx and b in idx and a != b:
            out[ordered_pair(robot, a, b)] = reason
    return {p: out[p] for p in sort_pairs(robot, out)}


_CHECKED: weakref.WeakKeyDictionary[Any, set[str]] = weakref.WeakKeyDictionary()


def srdf_checks(robot: Robot, srdf_path: str | Path | None = None, stacklevel: int = 4) -> dict[Pair, float]:
    """:func:`check_srdf` and :func:`warn_if_unsafe` for ``robot`` and an SRDF, once per (robot, file).

    :func:`elcaps.robot.model.load_robot` calls it, so a known-unsafe SRDF warns once at load and not
    again at every :func:`default_pairs`. Returns the known-unsafe pairs ({} if none or unknown).
    """
    path = srdf_path if srdf_path is not None else robot.srdf_path
    if path is None:
        return {}
    key = str(Path(path).resolve())
    done = _CHECKED.setdefault(robot, set())
    if key in done:
        return known_unsafe_pairs(path)
    check_srdf(robot, path, stacklevel=stacklevel + 1)
    done.add(key)
    bad = known_unsafe_pairs(path)
    idx = link_index(robot)
    posture = reference_contacts(robot, [ordered_pair(robot, a, b) for a, b in bad if a in idx and b in idx and a != b])
    return warn_if_unsafe(path, stacklevel=stacklevel + 1, kept_active=not getattr(robot, "accept_srdf", False),
                          in_contact={frozenset(p) for p in posture})


#: A switched-off pair colliding on the meshes in at least this fraction of random samples is in contact
#: by design (it touches around a joint in "nearly every" configuration: anymal's ``base``–``RH_THIGH``
#: in 4,999 of 5,000, 99.98 %); below it, a collision of the pair is one a checker without the pair misses.
BY_DESIGN_FRACTION = 0.999


def in_contact_by_design(collisions: int, samples: int) -> bool:
    """Whether a pair colliding in ``collisions`` of ``samples`` random samples touches by design."""
    return samples > 0 and collisions >= BY_DESIGN_FRACTION * samples


_REFERENCE_CONTACTS: weakref.WeakKeyDictionary[Any, dict[Pair, bool]] = weakref.WeakKeyDictionary()


def reference_contacts(robot: Robot, pairs: Iterable[Pair]) -> set[Pair]:
    """The ``pairs`` whose meshes collide at one of the robot's own reference postures.

    The reference postures are the SRDF's group states (``robot.reference_configurations()``: Talos's
    ``half_sitting``, Panda's ``default``), configurations the real robot is designed to hold. A pair
    whose meshes overlap there is in contact by design (the meshes overlap around a joint, as
    Talos's ``torso_2_link``–``base_link`` at the waist), not a collision a planner must avoid:
    elcaps switches such a pair off (MoveIt's reason ``Default``) and every audit and validation
    reports it as "in contact by design". Coal on the meshes through Pinocchio, cached per robot
    and pair. A robot without reference postures has none.
    """
    pairs = [(a, b) for a, b in pairs]
    refs = robot.reference_configurations()
    if not pairs or not refs:
        return set()
    cache = _REFERENCE_CONTACTS.setdefault(robot, {})
    todo = [p for p in pairs if p not in cache]
    if todo:
        from .mesh_oracle import MeshOracle

        hit = np.asarray(MeshOracle(robot, todo).collisions(np.stack(list(refs.values()))).any(axis=0))
        cache.update({p: bool(h) for p, h in zip(todo, hit, strict=True)})
    return {p for p in pairs if cache[p]}


def srdf_unsafe_pairs(robot: Robot, srdf_path: str | Path | None = None) -> list[Pair]:
    """The pairs an SRDF switches off that the shipped audit table (:data:`KNOWN_UNSAFE_SRDF`) saw collide.

    Only pairs of two links of ``robot.links``, ordered and sorted; [] for an SRDF not in the table.
    """
    path = srdf_path if srdf_path is not None else robot.srdf_path
    if path is None:
        return []
    idx = link_index(robot)
    found = {ordered_pair(robot, a, b) for a, b in known_unsafe_pairs(path) if a in idx and b in idx and a != b}
    return sort_pairs(robot, found)


def default_pairs(robot: Robot, accept_srdf: bool | None = None) -> list[Pair]:
    """The active pairs a model gets when it is fitted (cheap: no sampling).

    - every robot: all pairs minus the ``Adjacent`` and the rigid (same-joint) ones (the paper's
      humanoid too: its Table I likely pairs, ``robots/paper_humanoid/pairs.json``, are what the
      paper's case study checks, ``elcaps.paper``; they leave out pairs whose meshes collide);
    - an SRDF written by elcaps (``elcaps pairs --srdf-out``): exactly its active pairs (all pairs minus
      the direct parent–child ones and those it lists), so ``pairs --srdf-out F`` then ``check --srdf F``
      checks what the generated matrix keeps active;
    - a robot with an SRDF: minus its ``<disable_collisions>`` too, **except** the pairs that the
      shipped audit table (:data:`KNOWN_UNSAFE_SRDF`) saw collide on the meshes: those stay active
      (whichever rule would switch them off; an :class:`UnsafeSRDFWarning` says so once), unless
      ``accept_srdf`` — and unless they are in contact at the robot's own reference posture
      (:func:`reference_contacts`: Talos's ``torso_2_link``–``base_link`` at ``half_sitting``), which
      stay off as the SRDF says. An SRDF that leaves adjacent pairs on (kinova's: ``link_base``–``link_1``,
      whose meshes touch in every configuration) still gets them off.

    Parameters
    ----------
    robot : the robot.
    accept_srdf : follow the SRDF exactly (switch off its known-colliding pairs too, as Pinocchio's
        ``removeCollisionPairs`` does: 887 pairs for Talos). Default ``robot.accept_srdf``
        (``load_robot(..., accept_srdf=True)``, CLI ``--accept-srdf``), else False.

    Returns
    -------
    list[(a, b)] in ``robot.links`` order.
    """
    if accept_srdf is None:
        accept_srdf = bool(getattr(robot, "accept_srdf", False))
    off = set(rigid_pairs(robot)) | set(adjacent_pairs(robot))
    if robot.srdf_path is not None and written_by_elcaps(robot.srdf_path):
        # elcaps' own matrix (`elcaps pairs --srdf-out`): it lists every pair it switched off, and keeps
        # active the through-gap and rigid pairs whose meshes collide, so only its list is off
        off = set(direct_adjacent_pairs(robot))
    if robot.srdf_path is not None:
        off |= set(srdf_disabled_pairs(robot))
        if not accept_srdf:
            unsafe = srdf_unsafe_pairs(robot)
            off -= set(unsafe) - reference_contacts(robot, unsafe)
    return [p for p in all_pairs(robot) if p not in off]


def default_configuration(robot: Robot) -> np.ndarray:
    """(nq,) the neutral configuration moved into the joint limits (MoveIt's default state).

    Each coordinate of ``robot.neutral()`` outside its finite limits becomes the middle of the
    limits (MoveIt's rule for a joint whose zero is out of bounds, e.g. Panda's joint 4);
    quaternion and unbounded coordinates are kept.
    """
    q = robot.neutral().copy()
    lo, hi = robot.lower, robot.upper
    out = np.isfinite(lo) & np.isfinite(hi) & ((q < lo) | (q > hi))
    q[out] = 0.5 * (lo[out] + hi[out])
    return q



def direct_adjacent_pairs(robot: Robot) -> list[Pair]:
    """Parent–child pairs of the link tree where both links have geometry (no link in between)."""
    idx = link_index(robot)
    found = {ordered_pair(robot, c, p) for c, p in robot.link_parent.items()
             if p is not None and c in idx and p in idx}
    return sort_pairs(robot, found)



def check_srdf(robot: Robot, srdf_path: str | Path | None = None, stacklevel: int = 3) -> dict[str, list[str]]:
    """Compare an SRDF's names with the robot's; raise on another robot's SRDF, warn on unknown names.

    - every ``<disable_collisions>`` link unknown to the URDF (and at least one entry): the SRDF
      is another robot's — :class:`MalformedSRDFError`;
    - some unknown links, or a ``<group_state>`` naming a joint the model lacks: a
      :class:`SRDFNameWarning` naming what was ignored.
    Links of the URDF without collision geometry are not unknown (such entries disable nothing).

    Returns
    -------
    dict with ``unknown_links`` and ``unknown_joints`` (``"state: joint"``), sorted.
    """
    path = srdf_path if srdf_path is not None else robot.srdf_path
    if path is None:
        return {"unknown_links": [], "unknown_joints": []}
    entries = read_disabled_pairs(path)
    known_links = set(robot.link_parent) | set(robot.links)
    named = {link for pair in entries for link in pair}
    unknown = sorted(named - known_links)
    if entries and named and not named & known_links:
        raise MalformedSRDFError(str(path), f"none of its {len(named)} link names is a link of {robot.name} "
                                            f"(e.g. {unknown[0]}): an SRDF for another robot?")
    joints = set(robot.model.names)
    unknown_joints = sorted(f"{state}: {j}" for state, names in read_group_state_joints(path).items()
                            for j in names if j not in joints)
    if unknown or unknown_joints:
        parts = []
        if unknown:
            parts.append(f"{len(unknown)} unknown links ({', '.join(unknown[:6])}{' …' if len(unknown) > 6 else ''}); "
                         f"their <disable_collisions> entries were ignored")
        if unknown_joints:
            parts.append(f"group states with unknown joints ({', '.join(unknown_joints[:6])}"
                         f"{' …' if len(unknown_joints) > 6 else ''}); those values were ignored")
        warn_once(path, f"{path} does not match {robot.name}: " + "; ".join(parts), SRDFNameWarning,
                  stacklevel=stacklevel)
    return {"unknown_links": unknown, "unknown_joints": unknown_joints}
