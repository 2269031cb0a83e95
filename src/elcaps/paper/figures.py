"""The paper's workspace figures (Figs. 6-8): matplotlib cross-sections of the free wrist workspace."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..body import BodyModel
from ..robot.model import Robot
from .results import WorkspaceResult
from .workspace import SLAB, _joint_deps, base_configuration


def _static_shapes(robot: Robot, body: BodyModel, pairs: Sequence[tuple[str, str]], joints: Sequence[str],
                   q0: np.ndarray) -> list:
    """World-frame shapes at ``q0`` of the links in ``pairs`` that the arm's joints do not move."""
    links = {l for p in pairs for l in p if not _joint_deps(robot, joints, l)}
    placements = robot.link_placements(q0)
    return [s.shape.transformed(placements[s.link].rotation, placements[s.link].translation)
            for s in body.shapes if s.link in links]


def plot_cross_sections(path, cells: np.ndarray, grid: float, title: str, shapes: Sequence = (),
                        highlight: np.ndarray | None = None, slab: float = SLAB, outline: Sequence = ()) -> None:
    """Horizontal cross-sections ``slab`` thick of workspace grid cells, top view, as a PNG.

    Parameters
    ----------
    path : output PNG.
    cells : (K, 3) int grid indices (position = index · grid).
    shapes : world-frame shapes drawn in grey where they cut the slab's middle plane.
    highlight : optional (H, 3) cells drawn in red on top (e.g. points lost with another model).
    outline : world-frame shapes drawn as a dashed outline (e.g. the other torso).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    layers = max(1, round(slab / grid))  # grid layers per slab; slabs are whole layers of cells
    cz = np.asarray(cells, dtype=np.int64).reshape(-1, 3)[:, 2]
    hz = None if highlight is None or len(highlight) == 0 else np.asarray(highlight, dtype=np.int64)[:, 2]
    pts = np.asarray(cells, dtype=np.float64).reshape(-1, 3) * grid
    hl = None if hz is None else np.asarray(highlight, dtype=np.float64) * grid
    allz = cz if hz is None else np.concatenate([cz, hz])
    if len(allz) == 0:
        allz = np.zeros(1, dtype=np.int64)
    k0 = int(allz.min() // layers)
    n_slabs = int(allz.max() // layers) - k0 + 1
    ncol = math.ceil(math.sqrt(n_slabs))
    nrow = math.ceil(n_slabs / ncol)
    both = pts if hl is None else np.vstack([pts, hl])
    lo = both[:, :2].min(axis=0) - 0.05 if len(both) else np.array([-1.0, -1.0])
    hi = both[:, :2].max(axis=0) + 0.05 if len(both) else np.array([1.0, 1.0])
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.2 * ncol, 3.2 * nrow), squeeze=False)
    gx, gy = np.meshgrid(np.arange(lo[1], hi[1], 0.005), np.arange(lo[0], hi[0], 0.005))
    for k in range(nrow * ncol):
        ax = axes[k // ncol][k % ncol]
        if k >= n_slabs:
            ax.axis("off")
            continue
        ka = (k0 + k) * layers  # first grid layer of the slab
        za, zb = (ka - 0.5) * grid, (ka + layers - 0.5) * grid
        if shapes:
            plane = np.column_stack([gy.ravel(), gx.ravel(), np.full(gx.size, (za + zb) / 2)])
            inside = np.zeros(gx.size, dtype=bool)
            for s in shapes:
                inside |= s.contains(plane)
            ax.contourf(gx, gy, inside.reshape(gx.shape).astype(float), levels=[0.5, 1.5], colors=["0.75"])
        if outline:
            plane = np.column_stack([gy.ravel(), gx.ravel(), np.full(gx.size, (za + zb) / 2)])
            inside = np.zeros(gx.size, dtype=bool)
            for s in outline:
                inside |= s.contains(plane)
            if inside.any():
                ax.contour(gx, gy, inside.reshape(gx.shape).astype(float), levels=[0.5], colors=["k"],
                           linestyles="dashed", linewidths=0.8)
        sel = (cz >= ka) & (cz < ka + layers)
        if sel.any():
            _cell_image(ax, pts[sel, :2], grid, lo, hi, cmap="viridis", vmax=layers)
        if hl is not None and hz is not None:
            sel = (hz >= ka) & (hz < ka + layers)
            if sel.any():
                _cell_image(ax, hl[sel, :2], grid, lo, hi, cmap="autumn", vmax=None)
        ax.set_title(f"z {ka * grid:+.2f} … {(ka + layers - 1) * grid:+.2f} m ({layers} layers)", fontsize=9)
        ax.set_xlim(lo[1], hi[1])
        ax.set_ylim(lo[0], hi[0])
        ax.set_aspect("equal")
        ax.invert_xaxis()  # top view: the robot's left (+y) on the left, forward (+x) up
        ax.tick_params(labelsize=7)
    fig.suptitle(title + "\n(top view, x forward up, y to the robot's left; colour: points among the slab's "
                 f"{layers} layers" + ("; red: lost" if hl is not None else "") + ")", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _cell_image(ax, xy: np.ndarray, grid: float, lo: np.ndarray, hi: np.ndarray, cmap: str,
                vmax: float | None) -> None:
    """Draw grid cells (M, 2) positions (x, y) as squares of side ``grid``; colour = multiplicity."""
    i0 = np.floor(lo / grid).astype(np.int64) - 1
    i1 = np.ceil(hi / grid).astype(np.int64) + 1
    img = np.zeros((i1[0] - i0[0], i1[1] - i0[1]))
    idx = np.rint(xy / grid).astype(np.int64) - i0
    np.add.at(img, (idx[:, 0], idx[:, 1]), 1.0)
    img = np.ma.masked_equal(img, 0.0)
    extent = ((i0[1] - 0.5) * grid, (i1[1] - 0.5) * grid, (i0[0] - 0.5) * grid, (i1[0] - 0.5) * grid)
    ax.imshow(img, origin="lower", extent=extent, cmap=cmap, vmin=1, vmax=vmax or img.max(),
              interpolation="nearest", aspect="equal")


def save_figures(result: WorkspaceResult, robot: Robot, bodies: Mapping[str, BodyModel], out_dir,
                 q0: np.ndarray | None = None) -> list[str]:
    """Write the cross-section PNGs: one per body model (Figs. 7, 8) and, with both torsos, the
    difference (Fig. 6). Returns the paths written."""
    from pathlib import Path

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    q0 = base_configuration(robot) if q0 is None else q0
    written = []
    for name, ws in result.bodies.items():
        shapes = _static_shapes(robot, bodies[name], ws.pairs, result.joints, q0)
        path = out / f"workspace_{name}.png"
        plot_cross_sections(path, ws.points, result.grid, f"{result.robot}: self-collision-free wrist workspace, "
                            f"{name} ({ws.n_points} points, step {result.step_deg:g}°)", shapes)
        written.append(str(path))
    if "elliptical" in result.bodies and "circular" in result.bodies:
        only_e, _ = result.difference()
        ell = _static_shapes(robot, bodies["elliptical"], result.bodies["elliptical"].pairs, result.joints, q0)
        circ = _static_shapes(robot, bodies["circular"], result.bodies["circular"].pairs, result.joints, q0)
        changed = [s for s in circ if not any(s.to_dict() == e.to_dict() for e in ell)]
        path = out / "workspace_difference.png"
        plot_cross_sections(path, result.bodies["circular"].points, result.grid,
                            f"{result.robot}: red = feasible with the elliptical torso only ({len(only_e)} points); "
                            "dashed: the circular torso", ell, highlight=only_e, outline=changed)
        written.append(str(path))
    return written



__all__ = ["plot_cross_sections", "save_figures"]
