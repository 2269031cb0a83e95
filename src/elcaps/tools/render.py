"""Pictures of fitted shapes over a robot's collision meshes (matplotlib, Agg backend)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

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


VIEWS: tuple[tuple[str, float, float], ...] = (("front", 0.0, 0.0), ("side", 0.0, -90.0), ("top", 90.0, -90.0))
"""(title, elevation, azimuth) of the three orthographic views, in degrees (front looks along -x)."""

SHAPE_COLORS = {"sphere": "#2ca02c", "capsule": "#1f77b4", "ellipsoid": "#9467bd", "elliptical_capsule": "#ff7f0e"}
MESH_COLOR = (0.12, 0.12, 0.15, 0.8)
COLLIDING_COLOR = "#d62728"


def geometry_triangles(geometry: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """A coal mesh's (V, 3) vertices and (T, 3) int64 triangle indices; None for a primitive."""
    if not hasattr(geometry, "tri_indices"):
        return None
    verts = np.asarray(geometry.vertices())
    tris = np.asarray([[t[0], t[1], t[2]] for t in (geometry.tri_indices(i) for i in range(geometry.num_tris))],
                      dtype=np.int64)
    return verts, tris


def _mesh_triangles(robot: Robot, q: np.ndarray) -> np.ndarray:
    """(T, 3, 3) world triangles of the robot's collision meshes at ``q`` (primitives are skipped)."""
    import pinocchio as pin

    data, gdata = robot.model.createData(), pin.GeometryData(robot.collision_model)
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gdata)
    triangles = []
    for gid, obj in enumerate(robot.collision_model.geometryObjects):
        mesh = geometry_triangles(obj.geometry)
        if mesh is None:
            continue
        verts, tris = mesh
        oMg = gdata.oMg[gid]
        triangles.append((verts @ oMg.rotation.T + oMg.translation)[tris])
    return np.concatenate(triangles) if triangles else np.zeros((0, 3, 3))


def render(robot: Robot, body: BodyModel, q: np.ndarray, path: str | os.PathLike,
           title: str | None = None, highlight: bool = False,
           views: tuple[tuple[str, float, float], ...] = VIEWS) -> Path:
    """Draw the collision meshes (dark) and the fitted shapes (translucent, a colour per kind) at
    ``q`` (nq,) into a PNG: front, side and top orthographic views side by side, no axes, the
    legend to the right of the views.

    With ``highlight``, the shapes of the colliding link pairs are drawn red and the closest pair's
    witness segment (from the point on one link to the point on the other) is drawn in black, its
    distance in the legend.

    Written atomically: a temporary file renamed into place.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    q = np.asarray(q, dtype=np.float64)
    placements = robot.link_placements(q)
    tri = _mesh_triangles(robot, q)
    red: set[str] = set()
    closest = None
    if highlight and body.pairs:
        from ..check.checker import Checker

        checker = Checker(robot, body)
        dist, wa, wb, _ = checker.witnesses(q)
        for k, (a, b) in enumerate(checker.pairs):
            if dist[k] < 0:
                red.update((a, b))
        k = int(np.argmin(dist))
        closest = (checker.pairs[k], float(dist[k]), wa[k], wb[k])
    worlds = []
    for ls in body.shapes:
        m = placements[ls.link]
        worlds.append((ls.link, ls.shape.transformed(m.rotation, m.translation)))
    grids = [(link, w.kind, surface_grid(w, 14)) for link, w in worlds]
    pts = [np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1) for _, _, (X, Y, Z) in grids]
    everything = np.vstack(pts + [tri.reshape(-1, 3)]) if pts or len(tri) else np.zeros((1, 3))
    lo, hi = everything.min(axis=0), everything.max(axis=0)
    mid, span = (lo + hi) / 2, (hi - lo).max() / 2 * 1.02

    n = len(views)
    legend_width = 0.21
    fig = plt.figure(figsize=(3.6 * n + 2.6, 5.6), facecolor="white")
    panel = (1.0 - legend_width) / n
    for k, (name, elev, azim) in enumerate(views):
        ax: Any = fig.add_axes((k * panel, 0.0, panel, 0.88), projection="3d")
        ax.set_proj_type("ortho")
        ax.computed_zorder = False  # draw in the order added: shapes, meshes, then the witness segment
        for link, kind, (X, Y, Z) in grids:
            color = COLLIDING_COLOR if link in red else SHAPE_COLORS[kind]
            ax.plot_surface(X, Y, Z, color=color, alpha=0.22 if link not in red else 0.5, linewidth=0,
                            antialiased=False, shade=False)
        if len(tri):  # over the shapes: dark meshes inside a translucent halo of their shapes
            ax.add_collection3d(Poly3DCollection(tri, facecolor=MESH_COLOR, edgecolor="none"))
        if closest is not None:
            (_, _), d, a, b = closest
            seg = np.vstack([a, b])
            ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color="black", lw=2.2, marker="o", ms=4, zorder=10)
        ax.set_xlim(mid[0] - span, mid[0] + span)
        ax.set_ylim(mid[1] - span, mid[1] + span)
        ax.set_zlim(mid[2] - span, mid[2] + span)
        ax.set_box_aspect((1, 1, 1), zoom=1.55)
        ax.view_init(elev=elev, azim=azim)
        ax.set_axis_off()
        fig.text((k + 0.5) * panel, 0.9, name, ha="center", va="bottom", fontsize=12)
    kinds = [k for k in SHAPE_COLORS if any(ls.shape.kind == k for ls in body.shapes)]
    handles = [plt.Line2D([], [], color=MESH_COLOR[:3], lw=8, alpha=0.8, label="collision meshes")]
    handles += [plt.Line2D([], [], color=SHAPE_COLORS[k], lw=8, alpha=0.5, label=k.replace("_", " "))
                for k in kinds]
    if highlight:
        handles.append(plt.Line2D([], [], color=COLLIDING_COLOR, lw=8, alpha=0.7,
                                  label=f"colliding links ({len(red)})"))
    if closest is not None:
        (a_link, b_link), d, _, _ = closest
        handles.append(plt.Line2D([], [], color="black", lw=2.2, marker="o", ms=4,
                                  label=f"closest pair, {d * 1e3:+.1f} mm\n{a_link}\n– {b_link}"))
    fig.legend(handles=handles, loc="center left", bbox_to_anchor=(1.0 - legend_width + 0.01, 0.5),
               frameon=False, fontsize=10)
    fig.suptitle(title or f"{robot.name}: {len(body.shapes)} fitted shapes over the collision meshes",
                 y=0.985, fontsize=13)
    try:
        return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=100, format="png", facecolor="white"))
    finally:
        plt.close(fig)
