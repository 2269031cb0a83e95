"""Pair-aware refinement: clearance half-spaces from sampled configurations.

A volume-driven fit overshoots each link's convex hull by centimetres, and where two links come
close (a torso and an upper arm, two thighs) the overshoots meet: the shapes collide although
the meshes do not — a false positive. :mod:`.clearance` removes them for the SRDF's reference
postures; this module does the same on **sampled** configurations:

1. draw seeded random configurations (a seed of their own, not the validation's);
2. with the current shapes (:class:`elcaps.check.checker.Checker`) find the active pairs whose shapes
   collide; coal gives the distance of the two links' convex hulls there;
3. for each such pair whose hulls are apart, the hulls' maximum-margin separating plane gives each
   link a half-space (in the link frame) that contains its hull: ``n·x ≤ h_H(n) + m``. The
   plane's position between the hulls shares the gap ``d`` in proportion to how far each link's
   current shapes overshoot its hull towards the other (the boxier link gets the larger share),
   ``m`` = the link's share minus a slack, at least :data:`MIN_MARGIN`;
4. the half-spaces of each link are reduced to a few (:func:`reduce_planes`: the tightest of each
   cone of nearby normals) and the links are fitted again to keep to them (the same penalty and
   split machinery as the reference clearance planes).

Every half-space contains its link's hull, so the shapes still enclose every vertex (and the
certificate is checked as always): refinement trades nothing on enclosure, only volume and
shape count. Repeating the rounds adds the pairs the refitted shapes now make collide.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import coal
import numpy as np

from .clearance import SLACK, _convex
from .prepare import hull_vertices
from .verify import support_many

SEED = 20261212  # configurations of the refinement (the validation uses its own seeds)
SAMPLES = 300  # configurations per round
MIN_MARGIN = 0.007  # metres: the smallest overshoot a refinement half-space asks for ...
GAP_SHARE = 0.45  # ... unless the hulls' gap is small: then this fraction of the gap
MIN_GAP = 0.005  # metres: configurations with the hulls closer than this give no half-space
CONE = np.cos(np.radians(25.0))  # normals closer than this angle are one cluster
MAX_PLANES = 12  # refinement half-spaces kept per link
WEIGHT = 1.0  # penalty weight of a refinement half-space
REFERENCE_WEIGHT = 3.0  # the reference postures' clearance planes weigh this much more while refining
CUTOFF = 0.0  # shape distances at or below this count as a collision to remove


def support(vertices: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Hull support values ``max_k v_k·n`` (P,) of ``vertices`` (K, 3) for ``normals`` (P, 3)."""
    return (normals @ vertices.T).max(axis=1)


def _support_shapes(shapes: Sequence[Any], normal: np.ndarray) -> float:
    """Largest support value ``max_s h_s(normal)`` of the union of ``shapes`` (link frame)."""
    d = normal[None, :]
    return max(float(support_many(s, d)[0] @ normal) for s in shapes)


def sampled_planes(robot: Any, body: Any, pairs: Sequence[tuple[str, str]], configurations: np.ndarray,
                   slack: float = SLACK) -> dict[str, np.ndarray]:
    """Raw refinement half-spaces per link from ``configurations`` (N, nq).

    Returns ``{link: (P, 6)}`` rows ``(n, o, margin, gap)``: the half-space ``n·x ≤ o`` in the
    link frame, its margin over the link hull's support ``o - h_H(n)`` (metres, before the
    floor of :func:`reduce_planes`) and the two hulls' distance in that configuration.
    """
    from ..check.checker import Checker  # local: the checker imports the compiled batch kernels

    if not pairs or len(configurations) == 0:
        return {}
    checker = Checker(robot, body.with_pairs(list(pairs)))
    d = checker.distances(np.asarray(configurations, dtype=np.float64), cutoff=0.01)
    hits = np.argwhere(d <= CUTOFF)
    if len(hits) == 0:
        return {}
    links = sorted({l for p in pairs for l in p})
    verts = {l: hull_vertices(np.asarray(robot.vertices(l), dtype=np.float64)) for l in links}
    hulls = {l: _convex(verts[l]) for l in links}
    req = coal.DistanceRequest()
    out: dict[str, list[np.ndarray]] = {}
    for i in np.unique(hits[:, 0]):
        poses = robot.link_placements(configurations[i])
        for p in hits[hits[:, 0] == i, 1]:
            a, b = checker.pairs[p]
            ta = coal.Transform3s(poses[a].rotation, poses[a].translation)
            tb = coal.Transform3s(poses[b].rotation, poses[b].translation)
            res = coal.DistanceResult()
            dist = coal.distance(hulls[a], ta, hulls[b], tb, req, res)
            if dist <= 2 * slack:
                continue  # the hulls touch: no convex shape pair can be apart here
            pa, pb = np.array(res.getNearestPoint1()), np.array(res.getNearestPoint2())
            n = (pb - pa) / np.linalg.norm(pb - pa)
            # the plane between the hulls, placed so that each link gets a share of the gap in
            # proportion to how far its current shapes overshoot its hull towards the other
            over = []
            for link, sign in ((a, 1.0), (b, -1.0)):
                nl = sign * (poses[link].rotation.T @ n)
                over.append(max(_support_shapes(body.shapes_of(link), nl) - float((verts[link] @ nl).max()), 1e-4))
            frac = over[0] / (over[0] + over[1])
            cut = float(pa @ n) + frac * dist
            for link, sign, share in ((a, 1.0, frac), (b, -1.0, 1.0 - frac)):
                rot, t = poses[link].rotation, poses[link].translation
                nw = sign * n
                nl = rot.T @ nw
                o = sign * cut - slack - nw @ t
                out.setdefault(link, []).append(np.array([*nl, o, share * dist - slack, dist]))
    return {l: np.array(v) for l, v in out.items()}


def reduce_planes(vertices: np.ndarray, raw: np.ndarray, min_margin: float | None = None,
                  cone: float | None = None, max_planes: int | None = None) -> np.ndarray:
    """A few half-spaces ``n·x ≤ o`` (P, 4) for one link from raw rows ``(n, o, margin, gap)`` (R, 6).

    Rows whose hulls were closer than :data:`MIN_GAP` are dropped (no pair of smooth shapes
    hugs both hulls that closely: such half-spaces only cost volume and splits). Margins are
    floored at ``min(min_margin, GAP_SHARE * gap)`` (``min_margin`` default :data:`MIN_MARGIN`;
    ``cone`` and ``max_planes`` default to :data:`CONE` and :data:`MAX_PLANES`); the tightest
    half-space is kept, every other whose normal lies within the cone (``cos angle > cone``) of
    a kept one is dropped, at most ``max_planes`` are kept. Each kept row is ``WEIGHT * (n, h_H(n) + margin)`` (the same
    half-space, its violation counted :data:`WEIGHT` times; the reference clearance planes of
    :mod:`.clearance` are scaled by :data:`REFERENCE_WEIGHT` and take precedence), so it
    contains the hull of ``vertices`` (K, 3).
    """
    min_margin = MIN_MARGIN if min_margin is None else min_margin
    cone = CONE if cone is None else cone
    max_planes = MAX_PLANES if max_planes is None else max_planes
    if raw is None or len(raw) == 0:
        return np.zeros((0, 4))
    raw = raw[raw[:, 5] >= MIN_GAP]
    if len(raw) == 0:
        return np.zeros((0, 4))
    normals = raw[:, :3] / np.linalg.norm(raw[:, :3], axis=1, keepdims=True)
    margins = np.maximum(raw[:, 4], np.minimum(min_margin, GAP_SHARE * raw[:, 5]))
    kept: list[int] = []
    for i in np.argsort(margins, kind="stable"):
        if all(normals[i] @ normals[j] <= cone for j in kept):
            kept.append(int(i))
            if len(kept) == max_planes:
                break
    n = normals[kept]
    return WEIGHT * np.column_stack([n, support(vertices, n) + margins[kept]])


def merge_raw(a: Mapping[str, np.ndarray], b: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Union of two raw plane dicts (link -> (R, 5))."""
    out = {k: np.asarray(v) for k, v in a.items()}
    for k, v in b.items():
        out[k] = np.vstack([out[k], v]) if k in out else np.asarray(v)
    return out
