"""Clearance half-spaces from reference postures: keep pairs apart that are apart on the hulls.

For each given configuration (by default the SRDF's named reference configurations, e.g. Talos's
``half_sitting``) and each active pair whose link hulls are disjoint but closer than ``reach``,
the maximum-margin separating plane of the two hulls (normal along their closest points, through
the middle) gives each link a half-space it should stay in, ``slack`` metres short of the plane.
If every shape stays in its link's half-spaces, the pair is collision-free in that posture
(the two shapes lie on opposite sides of one plane). Distances between hulls come from coal.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import coal
import numpy as np

from .prepare import hull_vertices

REACH = 0.10  # metres: pairs farther apart on the hulls get no half-space
SLACK = 5e-4  # metres kept between each shape and the separating plane


def _convex(points: np.ndarray) -> coal.ConvexBase:
    vec = coal.StdVec_Vec3s()
    vec.extend(list(np.asarray(points, dtype=np.float64)))
    return coal.Convex.convexHull(vec, False, None)


def reference_configurations(robot: Any) -> dict[str, np.ndarray]:
    """The robot's named reference configurations (from its SRDF) -> (nq,) each."""
    out = {}
    for item in robot.model.referenceConfigurations:
        name, q = (item.key(), item.data()) if hasattr(item, "key") else item
        out[str(name)] = np.array(q, dtype=np.float64)
    return out


def clearance_planes(robot: Any, pairs: Sequence[tuple[str, str]],
                     configurations: Mapping[str, np.ndarray] | Sequence[np.ndarray],
                     reach: float = REACH, slack: float = SLACK) -> dict[str, np.ndarray]:
    """Half-spaces ``n·x ≤ o`` (P, 4), in each link's own frame, keyed by link.

    Parameters
    ----------
    robot : the robot (its ``vertices``, ``link_placements``).
    pairs : active link pairs.
    configurations : (nq,) configurations, or a dict name -> configuration.
    reach, slack : see the module docstring.
    """
    qs = list(configurations.values()) if isinstance(configurations, Mapping) else list(configurations)
    if not qs or not pairs:
        return {}
    links = sorted({l for p in pairs for l in p})
    hulls = {l: _convex(hull_vertices(np.asarray(robot.vertices(l)))) for l in links}
    out: dict[str, list[np.ndarray]] = {}
    req = coal.DistanceRequest()
    for q in qs:
        poses = robot.link_placements(np.asarray(q, dtype=np.float64))
        tf = {l: coal.Transform3s(poses[l].rotation, poses[l].translation) for l in links}
        for a, b in pairs:
            res = coal.DistanceResult()
            d = coal.distance(hulls[a], tf[a], hulls[b], tf[b], req, res)
            if not (2 * slack < d < reach):
                continue
            pa, pb = np.array(res.getNearestPoint1()), np.array(res.getNearestPoint2())
            n = (pb - pa) / np.linalg.norm(pb - pa)
            mid = 0.5 * (pa + pb)
            for link, sign in ((a, 1.0), (b, -1.0)):
                rot, t = poses[link].rotation, poses[link].translation
                nw = sign * n
                o = nw @ mid - slack
                out.setdefault(link, []).append(np.concatenate([rot.T @ nw, [o - nw @ t]]))
    return {l: np.array(v) for l, v in out.items()}
