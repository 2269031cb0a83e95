"""An interactive viewer of a robot's collision meshes and fitted shapes, served by viser.

``Viewer(robot, body)`` starts a headless web server (open :attr:`Viewer.address` in a browser):

- the collision meshes (dark grey) and over them the fitted shapes, translucent, a colour per kind;
- a slider per one-coordinate joint (revolute, prismatic, continuous), buttons for the SRDF's named
  states and for a random collision-free configuration;
- live: the closest active pair and its signed distance, the colliding pairs' shapes in red, the
  closest pair's witness points joined by a segment.

The same state is reachable from Python (:meth:`Viewer.set_joint`, :meth:`Viewer.set_configuration`,
:meth:`Viewer.closest_pair`, :meth:`Viewer.colliding_pairs`), which is what the tests use.
Needs the ``view`` extra (``pip install 'elcaps[view]'``).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from ..body import BodyModel
from ..check.checker import Checker
from ..errors import ElcapsError, InvalidValueError
from ..robot.model import Robot
from .render import SHAPE_COLORS, geometry_triangles, surface_grid

MESH_RGB = (70, 70, 78)
COLLIDING_RGB = (214, 39, 40)
WITNESS_RGB = (0, 0, 0)


class MissingExtraError(ElcapsError, ImportError):
    """An optional dependency is not installed."""

    def __init__(self, module: str, extra: str) -> None:
        super().__init__(f"{module} is not installed; expected the '{extra}' extra: pip install 'elcaps[{extra}]'")


def require_viser():
    """Import viser, or raise :class:`MissingExtraError` naming the ``view`` extra."""
    try:
        import viser
    except ImportError:
        raise MissingExtraError("viser", "view") from None
    return viser


def _rgb(hex_color: str) -> tuple[int, int, int]:
    h = hex_color.lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)


def _wxyz(rot: np.ndarray) -> np.ndarray:
    x, y, z, w = pin.Quaternion(np.asarray(rot)).coeffs()
    return np.array([w, x, y, z])


def grid_mesh(shape, n: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (V, 3), faces (F, 3))``: a triangle mesh of ``shape``'s surface (from its grid)."""
    X, Y, Z = surface_grid(shape, n)
    rows, cols = X.shape
    verts = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    i, j = np.meshgrid(np.arange(rows - 1), np.arange(cols - 1), indexing="ij")
    a, b, c, d = i * cols + j, i * cols + j + 1, (i + 1) * cols + j, (i + 1) * cols + j + 1
    faces = np.concatenate([np.stack([a, c, b], -1).reshape(-1, 3), np.stack([b, c, d], -1).reshape(-1, 3)])
    return verts, faces.astype(np.int64)


class Viewer:
    """A viser server showing ``robot`` with ``body``'s shapes (see the module docstring).

    Parameters
    ----------
    robot, body : the robot and its fitted model (the active pairs are ``body.pairs``).
    host, port : where to listen (``port=0``: a free port).
    method : ``"exact"`` or ``"paper"``, as :class:`~elcaps.check.checker.Checker`.
    """

    def __init__(self, robot: Robot, body: BodyModel, host: str = "127.0.0.1", port: int = 8080,
                 method: str = "exact") -> None:
        viser = require_viser()
        body.check_links(robot.links)
        self.robot, self.body = robot, body
        self.checker = Checker(robot, body, method=method)
        if port == 0:
            import socket

            with socket.socket() as s:
                s.bind((host, 0))
                port = s.getsockname()[1]
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self._lock = threading.RLock()
        self._q = robot.neutral()
        self._closest: tuple[str, str, float] | None = None
        self._colliding: list[tuple[str, str]] = []
        self._witness = (np.zeros(3), np.zeros(3))
        self._build_scene()
        self._build_gui()
        self.update()

    # -- address -----------------------------------------------------------------------------------
    @property
    def address(self) -> str:
        """``http://host:port`` of the running server."""
        return f"http://{self.server.get_host()}:{self.server.get_port()}"

    def stop(self) -> None:
        """Stop the server."""
        self.server.stop()

    # -- scene -------------------------------------------------------------------------------------
    def _build_scene(self) -> None:
        scene = self.server.scene
        self._meshes = []
        for gid, obj in enumerate(self.robot.collision_model.geometryObjects):
            mesh = geometry_triangles(obj.geometry)
            if mesh is None:
                continue
            verts, tris = mesh
            handle = scene.add_mesh_simple(f"/meshes/{gid}", verts, tris, color=MESH_RGB, side="double")
            self._meshes.append((gid, handle))
        self._shapes = []
        for k, ls in enumerate(self.body.shapes):
            verts, faces = grid_mesh(ls.shape)
            color = _rgb(SHAPE_COLORS[ls.shape.kind])
            normal = scene.add_mesh_simple(f"/shapes/{ls.link}/{k}", verts, faces, color=color, opacity=0.35,
                                           side="double")
            red = scene.add_mesh_simple(f"/colliding/{ls.link}/{k}", verts, faces, color=COLLIDING_RGB, opacity=0.6,
                                        side="double", visible=False)
            self._shapes.append((ls.link, normal, red))
        self._points = [scene.add_icosphere(f"/witness/{s}", radius=0.008, color=WITNESS_RGB) for s in "ab"]
        self._segment = scene.add_line_segments("/witness/segment", np.zeros((1, 2, 3)), WITNESS_RGB, thickness=0.004)

    def _build_gui(self) -> None:
        gui = self.server.gui
        self._status = gui.add_markdown("")
        model = self.robot.model
        self._sliders: dict[str, Any] = {}
        self._columns: dict[str, tuple[int, bool]] = {}
        folder = gui.add_folder("joints")
        with folder:
            for j in range(1, model.njoints):
                joint, name = model.joints[j], model.names[j]
                kind, i = joint.shortname(), joint.idx_q
                continuous = joint.nq == 2 and (kind.startswith("JointModelRUB")
                                                or kind == "JointModelRevoluteUnboundedUnaligned")
                if joint.nq != 1 and not continuous:
                    continue
                lo, hi = (-math.pi, math.pi) if continuous else (self.robot.lower[i], self.robot.upper[i])
                lo, hi = (lo if np.isfinite(lo) else -math.pi), (hi if np.isfinite(hi) else math.pi)
                value = math.atan2(self._q[i + 1], self._q[i]) if continuous else float(np.clip(self._q[i], lo, hi))
                slider = gui.add_slider(name, min=float(lo), max=float(hi), step=1e-3, initial_value=value)
                slider.on_update(lambda _event, n=name: self._from_slider(n))
                self._sliders[name] = slider
                self._columns[name] = (i, continuous)
        for state in self.robot.reference_configurations():
            gui.add_button(f"state: {state}").on_click(lambda _event, s=state: self.set_state(s))
        gui.add_button("random free configuration").on_click(lambda _event: self.random_free())

    # -- state -------------------------------------------------------------------------------------
    @property
    def q(self) -> np.ndarray:
        """(nq,) the configuration shown."""
        return self._q.copy()

    @property
    def joint_names(self) -> list[str]:
        """The joints that have a slider."""
        return list(self._sliders)

    def _from_slider(self, name: str) -> None:
        with self._lock:
            value = float(self._sliders[name].value)
            i, continuous = self._columns[name]
            if continuous:
                if math.isclose(math.atan2(self._q[i + 1], self._q[i]), value, abs_tol=1e-12):
                    return
                self._q[i], self._q[i + 1] = math.cos(value), math.sin(value)
            else:
                if self._q[i] == value:
                    return
                self._q[i] = value
            self.update()

    def set_joint(self, name: str, value: float) -> None:
        """Move joint ``name`` to ``value`` (radians or metres) and refresh the view."""
        if name not in self._sliders:
            raise InvalidValueError("joint", name, "a joint with a slider: " + ", ".join(self._sliders))
        with self._lock:
            i, continuous = self._columns[name]
            if continuous:
                self._q[i], self._q[i + 1] = math.cos(value), math.sin(value)
            else:
                self._q[i] = float(value)
            self._sync_sliders()
            self.update()

    def set_configuration(self, q: Sequence[float] | np.ndarray) -> None:
        """Show configuration ``q`` (nq,) and refresh."""
        arr = self.checker._single(np.asarray(q, dtype=np.float64))
        with self._lock:
            self._q = arr.copy()
            self._sync_sliders()
            self.update()

    def set_state(self, name: str) -> None:
        """Show the SRDF's named configuration ``name``."""
        self.set_configuration(self.robot.reference_configuration(name))

    def random_free(self, seed: int | None = None, tries: int = 2000) -> bool:
        """Show a random configuration in which no active pair collides; False if none was found.

        Uniform samples first; a humanoid is rarely free there, so then samples part-way from the
        SRDF's reference postures (e.g. ``half_sitting``) towards uniform ones, ever closer to them.
        """
        rng_seed = int(np.random.default_rng(seed).integers(2**31))
        uniform = self.robot.random_configurations(tries, seed=rng_seed)
        candidates = [uniform]
        lo, hi = self.robot.lower, self.robot.upper
        bounded = np.isfinite(lo) & np.isfinite(hi)
        for home in self.robot.reference_configurations().values():
            for share in (0.5, 0.25, 0.1):
                q = np.tile(home, (tries, 1))
                q[:, bounded] += share * (uniform[:, bounded] - home[bounded])
                candidates.append(q)
        for q in candidates:
            free = np.flatnonzero(~np.asarray(self.checker.in_collision(q)))
            if len(free):
                self.set_configuration(q[free[0]])
                return True
        return False

    def _sync_sliders(self) -> None:
        for name, slider in self._sliders.items():
            i, continuous = self._columns[name]
            value = math.atan2(self._q[i + 1], self._q[i]) if continuous else float(self._q[i])
            if slider.value != value:
                slider.value = float(np.clip(value, slider.min, slider.max))

    def closest_pair(self) -> tuple[str, str, float] | None:
        """``(link_a, link_b, signed distance m)`` of the closest active pair (None without pairs)."""
        return self._closest

    def colliding_pairs(self) -> list[tuple[str, str]]:
        """The active pairs that overlap at the shown configuration (drawn red)."""
        return list(self._colliding)

    def witness_points(self) -> tuple[np.ndarray, np.ndarray]:
        """The closest pair's witness points on A and on B (3,) each, world frame."""
        return self._witness

    # -- refresh -----------------------------------------------------------------------------------
    def update(self) -> None:
        """Recompute distances at the shown configuration and move everything in the scene."""
        with self._lock:
            q = self._q
            model, data = self.robot.model, self.robot.model.createData()
            gdata = pin.GeometryData(self.robot.collision_model)
            pin.forwardKinematics(model, data, q)
            pin.updateGeometryPlacements(model, data, self.robot.collision_model, gdata)
            placements = self.robot.link_placements(q)
            red: set[str] = set()
            if self.checker.n_pairs:
                dist, wa, wb, _ = self.checker.witnesses(q)
                self._colliding = [p for p, d in zip(self.checker.pairs, dist, strict=True) if d < 0]
                red = {link for p in self._colliding for link in p}
                k = int(np.argmin(dist))
                a, b = self.checker.pairs[k]
                self._closest = (a, b, float(dist[k]))
                self._witness = (wa[k].copy(), wb[k].copy())
            with self.server.atomic():
                for gid, handle in self._meshes:
                    m = gdata.oMg[gid]
                    handle.position, handle.wxyz = np.asarray(m.translation), _wxyz(m.rotation)
                for link, normal, hot in self._shapes:
                    m = placements[link]
                    pos, quat = np.asarray(m.translation), _wxyz(m.rotation)
                    for h in (normal, hot):
                        h.position, h.wxyz = pos, quat
                    normal.visible, hot.visible = link not in red, link in red
                if self._closest is not None:
                    wa_k, wb_k = self._witness
                    self._points[0].position, self._points[1].position = wa_k, wb_k
                    self._segment.remove()
                    self._segment = self.server.scene.add_line_segments(
                        "/witness/segment", np.stack([wa_k, wb_k])[None], WITNESS_RGB, thickness=0.004)
                self._status.content = self.status_text()

    def status_text(self) -> str:
        """The status line shown in the panel (closest pair, its distance, colliding pairs)."""
        if self._closest is None:
            return "no active pairs"
        a, b, d = self._closest
        text = f"**closest pair** {a} – {b}: **{d * 1e3:+.2f} mm**"
        if self._colliding:
            shown = ", ".join(f"{x} – {y}" for x, y in self._colliding[:6])
            more = f" (+{len(self._colliding) - 6} more)" if len(self._colliding) > 6 else ""
            text += f"  \n**colliding ({len(self._colliding)})**: {shown}{more}"
        else:
            text += "  \nno active pair collides"
        return text
