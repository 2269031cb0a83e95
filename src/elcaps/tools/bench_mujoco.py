"""MuJoCo, a reference side of the benchmarks: the model exported by :mod:`elcaps.export.mjcf`
(native geoms, exactly the active pairs, the links' inertias), timed as ``mj_kinematics`` +
``mj_collision`` per configuration."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ..body import BodyModel
from ..export.mjcf import mjcf_text, qpos_converter

if TYPE_CHECKING:
    from ..robot.model import Robot


def mujoco_loop(robot: Robot, body: BodyModel, q: np.ndarray) -> tuple[Callable[[], None], np.ndarray]:
    """``(run, hits)``: ``run()`` poses and collides every configuration of ``q (N, nq)`` in MuJoCo
    and writes into ``hits (N,)`` whether it found a contact. Raises ImportError without MuJoCo."""
    import mujoco

    m = mujoco.MjModel.from_xml_string(mjcf_text(robot, body))
    qpos = qpos_converter(robot, m)(q)
    d = mujoco.MjData(m)
    hits = np.zeros(len(qpos), dtype=bool)

    def run() -> None:
        for k in range(len(qpos)):
            d.qpos[:] = qpos[k]
            mujoco.mj_kinematics(m, d)
            mujoco.mj_collision(m, d)
            hits[k] = d.ncon > 0

    return run, hits
