"""The hull support's start (the support directory) changes its steps, never its answer.

Reference: the brute-force maximum of ``v · d`` over a hull's vertices, on seeded random and
degenerate directions, for every hull of Talos and panda (hill-climbed and scanned ones).
"""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest

from elcaps.check.exact.hulls import build_hulls, directory_directions
from elcaps.check.exact.kernels import HullData, directory_start
from elcaps.geometry.narrowphase.support import support_of

IDENTITY = np.array([1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0, 0, 0, 0])


@nb.njit(cache=True)
def _supports(V, NB, NO, off, g, D, hints, out_index, out_value):
    data = HullData(V, NB, NO, off[g], off[g + 1], IDENTITY, g)
    for k in range(D.shape[0]):
        x, y, z, i = support_of(data, D[k, 0], D[k, 1], D[k, 2], hints[k])
        out_index[k] = i
        out_value[k] = x * D[k, 0] + y * D[k, 1] + z * D[k, 2]


@pytest.mark.parametrize("name", ["talos", "panda"])
def test_support_equals_brute_force(name, load_cached):
    hulls = build_hulls(load_cached(name))
    rng = np.random.default_rng(11)
    D = rng.normal(size=(400, 3))
    D = np.vstack([D / np.linalg.norm(D, axis=1, keepdims=True), directory_directions(),
                   np.eye(3), -np.eye(3), [[1, 1, 0], [0, -1, 1], [1, 1, 1], [1e-300, 0, 0], [3e5, -2e5, 1e5]]])
    for g in range(hulls.n_geometries):
        s, e = int(hulls.offsets[g]), int(hulls.offsets[g + 1])
        hints = np.where(rng.random(len(D)) < 0.5, -1, rng.integers(s, e, len(D)))
        index, value = np.empty(len(D), dtype=np.int64), np.empty(len(D))
        _supports(hulls.vertices, hulls.neighbors, hulls.neighbor_offsets, hulls.offsets, g, D, hints, index, value)
        want = (hulls.hull_vertices(g) @ D.T).max(axis=0)
        assert np.all((s <= index) & (index < e))
        np.testing.assert_allclose(value, want, rtol=1e-14, atol=1e-12)  # (the rounding of the products)


def test_directory_start_is_a_vertex_of_its_hull(load_cached):
    hulls = build_hulls(load_cached("panda"))
    NB, NO = hulls.neighbors, hulls.neighbor_offsets
    for g in range(hulls.n_geometries):
        s, e = int(hulls.offsets[g]), int(hulls.offsets[g + 1])
        for d in [*directory_directions(), (0.0, 0.0, 0.0), (np.nan, 1.0, 0.0), (np.inf, 0.0, 0.0), (0.0, np.nan, 1.0)]:
            assert s <= directory_start(NB, NO, g, s, *d) < e
        # each entry is the vertex of greatest support in its cell's centre direction
        best = np.argmax(hulls.hull_vertices(g) @ directory_directions().T, axis=0) + s
        start = np.array([directory_start(NB, NO, g, s, *d) for d in directory_directions()])
        np.testing.assert_array_equal(start, best)
