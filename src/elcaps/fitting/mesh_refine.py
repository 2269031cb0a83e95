"""Refinement half-spaces from the MESHES, for ``fit(robot, cover="mesh", refine=N)``.

:mod:`.refine` separates two links by a plane between their convex hulls, so it gives nothing
where the hulls overlap while the meshes are apart (a gripper finger in its motor's recess, a
shoulder above a concave base). With ``cover="mesh"`` a link's shapes only need to contain its
triangles, so a plane between the two **meshes** can serve: on sampled configurations where the
shapes of an active pair collide and coal finds the meshes at least :data:`.refine.MIN_GAP`
apart, the plane normal to the meshes' closest points, through their middle, gives each link a
half-space ``n·x ≤ o`` (link frame, :data:`.clearance.SLACK` short of the plane) and a contact
point (the link's closest point). Such a half-space need not contain the link's mesh: it binds
only the groups of pieces that lie in it (:func:`elcaps.fitting.cover.fit_mesh_cover`), and the
contact point tells which groups are near it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from .clearance import SLACK, _convex
from .prepare import hull_vertices
from .refine import CUTOFF, MIN_GAP

CONTACT_RADIUS = 0.03  # metres: pieces this close to a half-space's contact point are "near" it
MESH_MAX_PLANES = 16  # mesh half-spaces kept per link
CONE = np.cos(np.radians(20.0))  # two half-spaces with normals this close ...
SAME_PLACE = 0.02  # ... and contact points this close (metres) are one


def mesh_sampled_planes(robot: Any, body: Any, pairs: Sequence[tuple[str, str]], configurations: np.ndarray,
                        slack: float = SLACK, hull_apart: bool = True) -> dict[str, np.ndarray]:
    """Raw mesh half-spaces per link from ``configurations`` (N, nq): ``{link: (R, 8)}`` rows
    ``(n (3), o, contact (3), gap)`` in the link frame. With ``hull_apart`` the configurations
    whose link hulls are :data:`.refine.MIN_GAP` apart are skipped (the hulls' plane serves)."""
    from ..check.checker import Checker  # local: the checker imports the compiled batch kernels

    if not pairs or len(configurations) == 0:
        return {}
    checker = Checker(robot, body.with_pairs(list(pairs)))
    Q = np.asarray(configurations, dtype=np.float64)
    hits = np.argwhere(checker.distances(Q, cutoff=0.01) <= CUTOFF)
    if len(hits) == 0:
        return {}
    gm = robot.collision_model
    gdata = pin.GeometryData(gm)
    data = robot.model.createData()
    req = coal.DistanceRequest()
    out: dict[str, list[np.ndarray]] = {}
    links = sorted({l for p in pairs for l in p})
    hulls = {l: _convex(hull_vertices(np.asarray(robot.vertices(l), dtype=np.float64))) for l in links}
    for i in np.unique(hits[:, 0]):
        pin.forwardKinematics(robot.model, data, Q[i])
        pin.updateGeometryPlacements(robot.model, data, gm, gdata)
        poses = robot.link_placements(Q[i])
        for p in hits[hits[:, 0] == i, 1]:
            a, b = checker.pairs[p]
            if hull_apart:
                tfa = coal.Transform3s(poses[a].rotation, poses[a].translation)
                tfb = coal.Transform3s(poses[b].rotation, poses[b].translation)
                if coal.distance(hulls[a], tfa, hulls[b], tfb, req, coal.DistanceResult()) >= MIN_GAP:
                    continue  # the hulls' plane (:mod:`.refine`) serves here
            best = None
            for ga in robot.geometry_ids(a):
                ta = coal.Transform3s(gdata.oMg[ga].rotation, gdata.oMg[ga].translation)
                for gb in robot.geometry_ids(b):
                    tb = coal.Transform3s(gdata.oMg[gb].rotation, gdata.oMg[gb].translation)
                    res = coal.DistanceResult()
                    d = coal.distance(gm.geometryObjects[ga].geometry, ta, gm.geometryObjects[gb].geometry, tb,
                                      req, res)
                    if best is None or d < best[0]:
                        best = (d, np.array(res.getNearestPoint1()), np.array(res.getNearestPoint2()))
            if best is None or best[0] < MIN_GAP:
                continue  # touching meshes (or a real collision): no plane
            dist, pa, pb = best
            n = (pb - pa) / np.linalg.norm(pb - pa)
            cut = float(n @ (0.5 * (pa + pb)))
            for link, sign, point in ((a, 1.0, pa), (b, -1.0, pb)):
                rot, t = poses[link].rotation, poses[link].translation
                nw = sign * n
                o = sign * cut - slack - nw @ t
                out.setdefault(link, []).append(np.array([*(rot.T @ nw), o, *(rot.T @ (point - t)), dist]))
    return {l: np.array(v) for l, v in out.items()}


def reduce_mesh_planes(raw: np.ndarray, max_planes: int = MESH_MAX_PLANES) -> np.ndarray:
    """At most ``max_planes`` rows ``(n, o, contact, gap)`` (P, 8) of the raw rows (R, 8): the
    smallest gaps first; a row whose normal and contact point are both close to a kept row's
    (:data:`CONE`, :data:`SAME_PLACE`) is dropped."""
    if raw is None or len(raw) == 0:
        return np.zeros((0, 8))
    kept: list[int] = []
    for i in np.argsort(raw[:, 7], kind="stable"):
        if all(raw[i, :3] @ raw[j, :3] <= CONE or np.linalg.norm(raw[i, 4:7] - raw[j, 4:7]) > SAME_PLACE
               for j in kept):
            kept.append(int(i))
            if len(kept) == max_planes:
                break
    return raw[kept]
