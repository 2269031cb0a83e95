"""Point-set preparation shared by every fitter: normalisation, degeneracy padding, convex hull.

The fitters work on the convex hull's vertices of a normalised copy of the input (centred on its
bounding box, largest extent 1), so that their fixed tolerances are relative ones. Degenerate
input (one point, two points, collinear or coplanar points) is padded by a tiny thickness
``PAD`` (relative) along the missing directions so that every shape comes out finite with
positive semi-axes.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ..errors import InvalidValueError
from ._kernels import fibonacci_directions

PAD = 1e-6  # relative thickness given to degenerate directions
ABS_TINY = 1e-9  # metres: the scale of a single point
CORE_MIN = 120  # hulls with more vertices are searched on a core subset first
CORE_DIRECTIONS = 200


@dataclass(frozen=True, eq=False)
class PointSet:
    """A prepared point set.

    Attributes
    ----------
    points : (K, 3) the input points (world units).
    hull : (H, 3) normalised hull vertices (padded where degenerate).
    offset : (3,) and scale : float, with ``world = offset + scale * normalised``.
    tiny : float, a positive length negligible at this scale (world units).
    """

    points: np.ndarray
    hull: np.ndarray
    offset: np.ndarray
    scale: float

    @property
    def tiny(self) -> float:
        return PAD * self.scale

    def to_world(self, x: np.ndarray) -> np.ndarray:
        """Normalised point(s) (..., 3) -> world."""
        return self.offset + self.scale * np.asarray(x)

    def planes(self, planes: np.ndarray | None) -> np.ndarray:
        """World half-spaces ``n·x ≤ o`` (P, 4) (unit ``n``) -> the same in normalised coordinates."""
        if planes is None or len(planes) == 0:
            return np.zeros((0, 4))
        pl = np.array(planes, dtype=np.float64).reshape(-1, 4)
        pl[:, 3] = (pl[:, 3] - pl[:, :3] @ self.offset) / self.scale
        return np.ascontiguousarray(pl)

    @functools.cached_property
    def core(self) -> np.ndarray:
        """(C, 3) a subset of ``hull``: the extreme points in ``CORE_DIRECTIONS`` directions
        (the search runs on it, the final polish on the whole hull)."""
        if len(self.hull) <= CORE_MIN:
            return self.hull
        dirs = fibonacci_directions(CORE_DIRECTIONS, False)
        idx = np.unique(np.argmax(self.hull @ dirs.T, axis=0))
        return np.ascontiguousarray(self.hull[idx])


def as_points(points: object) -> np.ndarray:
    """Validate ``points`` as a non-empty finite (K, 3) float64 array (a (3,) is one point)."""
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim == 1 and arr.shape == (3,):
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] == 0:
        raise InvalidValueError("points shape", tuple(arr.shape), "(K, 3) with K >= 1")
    if not np.all(np.isfinite(arr)):
        raise InvalidValueError("points", "non-finite values", "finite coordinates")
    return np.ascontiguousarray(arr)


def hull_vertices(points: np.ndarray) -> np.ndarray:
    """(H, 3) vertices of the convex hull of full-dimensional ``points`` (all unique points if Qhull fails)."""
    try:
        hull = ConvexHull(points)
        return np.ascontiguousarray(points[hull.vertices])
    except (QhullError, ValueError):
        return np.ascontiguousarray(np.unique(points, axis=0))


def pad_degenerate(q: np.ndarray, pad: float = PAD) -> np.ndarray:
    """``q`` (K, 3) plus copies shifted by ±``pad`` along every direction it does not span."""
    centred = q - q.mean(axis=0)
    w, v = np.linalg.eigh(centred.T @ centred)  # ascending
    s = np.sqrt(np.maximum(w, 0.0))
    flat = s <= 1e-7 * s[-1] if s[-1] > 0 else np.ones(3, dtype=bool)
    if not flat.any():
        return q
    dirs = v[:, flat].T
    extra = [q + sign * pad * d for d in dirs for sign in (-1.0, 1.0)]
    return np.vstack([q, *extra])


def prepare_points(points: object) -> PointSet:
    """Normalise, pad and take the convex hull of ``points`` (K, 3) -> :class:`PointSet`."""
    pts = as_points(points)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    offset = 0.5 * (lo + hi)
    extent = float(np.max(hi - lo))
    scale = extent if extent > ABS_TINY else ABS_TINY / PAD
    q = (pts - offset) / scale
    q = pad_degenerate(q)
    hull = hull_vertices(q)
    # a fixed random order: Welzl's algorithms run in expected linear time on shuffled input
    hull = np.ascontiguousarray(hull[np.random.default_rng(0).permutation(len(hull))])
    return PointSet(points=pts, hull=hull, offset=offset, scale=scale)
