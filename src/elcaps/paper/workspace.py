"""The paper's case study (Section IV): the self-collision-free workspace of an arm.

The arm's joints are cycled over their ranges on a regular grid (5° by default), the wrist
(``tip``) and elbow positions come from batched forward kinematics, configurations in
self-collision with the pairs that involve the moving links are removed, and the remaining wrist
positions are mapped to a 2 cm grid. The number of distinct grid points is compared between body
models, e.g. the paper's elliptical torso and a circular one (:func:`circular_variant`).

The grid and its evaluation are :class:`elcaps.paper.workspace_grid.ArmGrid` (how pairs are
grouped so that most are evaluated on a sub-grid); :func:`arm_workspace` evaluates it in this process
in one range, :mod:`elcaps.paper.workspace_job` in shards on Dask workers, with the same result.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..body import BodyModel
from ..errors import InvalidValueError
from ..geometry.shapes import Capsule, EllipticalCapsule
from ..robot.model import Robot
from .results import BodyWorkspace, WorkspaceResult, _unpack
from .workspace_grid import ArmGrid, _joint_deps, base_configuration, joint_values, moving_pairs

GRID = 0.02  # metres: the paper maps workspace points to the nearest 2 cm
SLAB = 0.10  # metres: thickness of the paper's cross-sections


def static_links(robot: Robot, body: BodyModel, joints: Sequence[str]) -> list[str]:
    """The links of ``body`` that ``joints`` do not move (the "torso" side of the experiment)."""
    return [l for l in body.links if not _joint_deps(robot, joints, l)]


def circular_variant(body: BodyModel, links: Sequence[str] | None = None) -> BodyModel:
    """``body`` with its elliptical capsules replaced by circular capsules of radius max(a, b).

    Only the shapes of ``links`` change (default: every link).
    The capsule keeps the centre, the axis and the total height ``l + 2c`` (its cylinder is
    ``l + 2c − 2r``, at least 0): the paper's comparison torso, "a circular capsule which is similar
    to the single line swept sphere".
    """
    shapes = []
    chosen = None if links is None else set(links)
    for ls in body.shapes:
        s = ls.shape
        if isinstance(s, EllipticalCapsule) and (chosen is None or ls.link in chosen):
            r = max(s.a, s.b)
            half = max((s.length + 2 * s.c) / 2 - r, 0.0)
            z = np.asarray(s.rotation)[:, 2]
            s = Capsule(s.center - half * z, s.center + half * z, r)
        shapes.append(type(ls)(ls.link, s))
    return BodyModel(body.robot, body.urdf, shapes, list(body.pairs), dict(body.fit), dict(body.extra))


# -- the computation -------------------------------------------------------------------------
def arm_workspace(
    robot: Robot,
    bodies: Mapping[str, BodyModel],
    joints: Sequence[str],
    tip: str,
    elbow: str | None = None,
    step_deg: float = 5.0,
    grid: float = GRID,
    q0: np.ndarray | None = None,
    pairs: Sequence[tuple[str, str]] | None = None,
) -> WorkspaceResult:
    """The self-collision-free workspace of an arm for each body model.

    Parameters
    ----------
    robot : the robot.
    bodies : name -> BodyModel (e.g. ``{"elliptical": …, "circular": …}``).
    joints : the arm's revolute joints; each is cycled over its range (the first varies slowest).
    tip : frame whose position is the workspace point (the wrist).
    elbow : optional frame whose feasible positions are also collected.
    step_deg : grid step of every joint, degrees.
    grid : cell size of the point grid, metres.
    q0 : (nq,) values of the other joints (default :func:`base_configuration`).
    pairs : pairs to check (default: each body's pairs); only those involving a link moved by
        ``joints`` are kept.

    Returns
    -------
    WorkspaceResult
    """
    import time

    t0 = time.perf_counter()
    arm = ArmGrid.build(robot, bodies, joints, tip, elbow, step_deg, grid, q0, pairs)
    part = arm.evaluate(0, arm.n_configurations)
    timings = {**part["seconds"], "total": time.perf_counter() - t0}
    return workspace_result(arm, part["tip"], part["elbow"], part["free"], timings)


def workspace_result(arm: ArmGrid, tip: np.ndarray, elbow: np.ndarray | None, free: Mapping[str, np.ndarray],
                     timings: Mapping[str, float]) -> WorkspaceResult:
    """The :class:`WorkspaceResult` of ``arm`` from its whole grid's packed wrist (N,) and elbow (N,) cells
    (or their distinct values where only the sets matter: ``tip`` for ``all_points``) and free masks (N,)."""
    results = {}
    for name in arm.bodies:
        mask = np.asarray(free[name], dtype=np.bool_)
        pts = _unpack(np.unique(tip[mask]))
        epts = _unpack(np.unique(elbow[mask])) if elbow is not None else np.zeros((0, 3), dtype=np.int64)
        results[name] = BodyWorkspace(arm.pairs[name], mask, pts, epts)
    return WorkspaceResult(arm.robot.name, list(arm.joints), arm.tip, arm.elbow, arm.step_deg, arm.values,
                           arm.grid, _unpack(np.unique(tip)), results, dict(timings))


def paper_workspace(step_deg: float = 5.0, torso: str = "both", side: str = "right",
                    overrides: Mapping[str, float] | None = None, likely_only: bool = True,
                    robot: Robot | None = None) -> WorkspaceResult:
    """The paper's case study on its humanoid: the ``side`` arm, elliptical and/or circular torso.

    Parameters
    ----------
    step_deg : joint grid step in degrees (5° → 45·49·37·31 ≈ 2.5 M configurations).
    torso : ``"elliptical"``, ``"circular"`` or ``"both"``.
    side : which arm moves (the other one hangs at q = 0).
    overrides : dimension name -> metres (see :data:`elcaps.paper.humanoid.DIMENSIONS`). Dimensions
        that move joints (lengths, shoulder offsets) need a matching ``robot`` (see
        :func:`elcaps.paper.humanoid_files.write_robot_files`).
    likely_only : Table I pairs: likely only (default) or also the unlikely ones.
    robot : the loaded humanoid (default ``load_robot("paper-humanoid")``).
    """
    from ..robot.model import load_robot
    from .humanoid import TORSOS, arm_joint_names, arm_pairs, paper_humanoid_body

    if torso not in (*TORSOS, "both"):
        raise InvalidValueError("torso", torso, "'elliptical', 'circular' or 'both'")
    robot = robot if robot is not None else load_robot("paper-humanoid")
    names = TORSOS if torso == "both" else (torso,)
    bodies = {t: paper_humanoid_body(t, overrides, likely_only) for t in names}
    return arm_workspace(robot, bodies, arm_joint_names(side), f"{side}_wrist", f"{side}_lower_arm",
                         step_deg, GRID, robot.neutral(), arm_pairs(side, likely_only))


__all__ = [
    "GRID", "SLAB", "ArmGrid", "BodyWorkspace", "WorkspaceResult", "arm_workspace", "base_configuration",
    "circular_variant", "joint_values", "moving_pairs", "paper_workspace", "static_links", "workspace_result",
]
