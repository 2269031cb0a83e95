"""Pictures: the drawn surfaces lie on the shapes, and a render writes a PNG atomically."""

from __future__ import annotations

import numpy as np
import pytest

from elcaps.body import BodyModel, LinkShape
from elcaps.geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Sphere
from elcaps.tools.render import render, surface_grid

ROT = np.array([[0.36, 0.48, -0.8], [-0.8, 0.6, 0.0], [0.48, 0.64, 0.6]])
SHAPES = [Sphere([0.1, 0, 0], 0.05), Capsule([0, 0, 0], [0.1, 0.2, 0.0], 0.03),
          Ellipsoid([0, 0.1, 0], ROT, [0.1, 0.05, 0.02]), EllipticalCapsule([0, 0, 0.1], ROT, 0.1, 0.04, 0.03, 0.2)]


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.kind)
def test_surface_grid_lies_on_the_surface(shape):
    X, Y, Z = surface_grid(shape, 20)
    pts = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    assert np.abs(shape.signed_distance_bound(pts)).max() < 1e-12
    # the grid spans the shape: its extent along each axis matches the support function
    for d in np.eye(3):
        assert np.max(pts @ d) == pytest.approx(shape.support(d) @ d, abs=0.02 * shape.support(d) @ d + 1e-3)


def test_render_writes_png(tmp_path, load_cached):
    robot = load_cached("panda")
    shapes = [LinkShape(link, Sphere(robot.vertices(link).mean(axis=0), 0.05)) for link in robot.links]
    body = BodyModel("panda", "", shapes, [])
    out = render(robot, body, robot.neutral(), tmp_path / "panda.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["panda.png"]  # no temporary file left behind
