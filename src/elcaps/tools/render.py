"""Pictures of fitted shapes over a robot's collision meshes (matplotlib, Agg backend)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .._io import atomic_write
from ..body import BodyModel
from ..geometry.shapes import Shape
from ..robot.model import Robot


def surface_grid(shape: Shape, n: int = 24) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Surface of ``shape`` as three (2·(n//2 + 1), 2n + 1) grids X, Y, Z for ``plot_surface``.

    Latitude rows run from the top cap to the bottom cap; the equator is repeated so the
    cylindrical part of a (elliptical) capsule is drawn between the two copies.
    """
    _, p = shape.packed()
    center, rot, radii, half = p[0:3], p[3:12].reshape(3, 3), p[12:15], p[15]
    top = np.linspace(0.0, np.pi / 2, n // 2 + 1)
    theta = np.concatenate([top, np.pi - top[::-1]])
    shift = np.concatenate([np.full(top.size, half), np.full(top.size, -half)])
    phi = np.linspace(0.0, 2 * np.pi, 2 * n + 1)
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    local = np.stack([radii[0] * st * np.cos(phi), radii[1] * st * np.sin(phi),
                      radii[2] * ct + shift[:, None] + 0 * phi], axis=-1)
    world = local @ rot.T + center
    return world[..., 0], world[..., 1], world[..., 2]


def render(robot: Robot, body: BodyModel, q: np.ndarray, path: str | os.PathLike,
           title: str | None = None, views: tuple[tuple[float, float], ...] = ((15, -60), (15, 30))) -> Path:
    """Draw the collision meshes (grey) and the fitted shapes (coloured) at ``q`` (nq,) into a PNG.

    Written atomically: a temporary file renamed into place.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    placements = robot.link_placements(q)
    colors = {"sphere": "tab:green", "capsule": "tab:blue", "ellipsoid": "tab:purple",
              "elliptical_capsule": "tab:orange"}
    fig = plt.figure(figsize=(6 * len(views), 6.5))
    triangles = []
    import pinocchio as pin

    data, gdata = robot.model.createData(), pin.GeometryData(robot.collision_model)
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gdata)
    for gid, obj in enumerate(robot.collision_model.geometryObjects):
        g = obj.geometry
        if not hasattr(g, "tri_indices"):
            continue
        verts = np.asarray(g.vertices())
        tris = np.asarray([[t[0], t[1], t[2]] for t in (g.tri_indices(i) for i in range(g.num_tris))], dtype=int)
        oMg = gdata.oMg[gid]
        triangles.append((verts @ oMg.rotation.T + oMg.translation)[tris])
    tri = np.concatenate(triangles) if triangles else np.zeros((0, 3, 3))
    allpts = []
    for k, (elev, azim) in enumerate(views):
        ax = fig.add_subplot(1, len(views), k + 1, projection="3d")
        if len(tri):
            ax.add_collection3d(Poly3DCollection(tri, facecolor=(0.6, 0.6, 0.6, 0.35), edgecolor="none"))
        for ls in body.shapes:
            m = placements[ls.link]
            world = ls.shape.transformed(m.rotation, m.translation)
            X, Y, Z = surface_grid(world, 16)
            allpts.append(np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1))
            ax.plot_surface(X, Y, Z, color=colors[world.kind], alpha=0.25, linewidth=0.2, edgecolor="k")
        pts = np.vstack(allpts + [tri.reshape(-1, 3)]) if allpts or len(tri) else np.zeros((1, 3))
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        mid, span = (lo + hi) / 2, (hi - lo).max() / 2
        ax.set_xlim(mid[0] - span, mid[0] + span)
        ax.set_ylim(mid[1] - span, mid[1] + span)
        ax.set_zlim(mid[2] - span, mid[2] + span)
        ax.set_box_aspect((1, 1, 1), zoom=1.3)
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
    handles = [plt.Line2D([], [], color=c, lw=6, alpha=0.5, label=k) for k, c in colors.items()
               if any(s.shape.kind == k for s in body.shapes)]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles))
    fig.suptitle(title or f"{robot.name}: fitted shapes over collision meshes")
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.06, top=0.94, wspace=0.0)
    try:
        return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    finally:
        plt.close(fig)
