"""The client examples run at a tiny size; the pink barrier's rows match finite differences."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(script: str, *args: str) -> str:
    proc = subprocess.run([sys.executable, str(EXAMPLES / script), *args], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    return proc.stdout


@pytest.mark.slow  # ~1 min of the 100 s measured for both: fresh processes load and compile
def test_ompl_plan_tiny():
    pytest.importorskip("ompl", reason="OMPL 2.x is not installed (pip install 'elcaps[clients]')")
    out = _run("ompl_plan.py", "--problems", "1", "--time-limit", "2", "--robots", "panda,talos")
    assert "ratio" in out
    lines = [x for x in out.splitlines() if "re-checked on the meshes" in x]
    assert len(lines) == 2 and all(" 0 colliding of " in x for x in lines)


@pytest.mark.slow  # pink's coal barrier on Talos's meshes: ~0.3 s per IK step
def test_pink_ik_tiny():
    pytest.importorskip("pink", reason="pin-pink is not installed (pip install 'elcaps[clients]')")
    pytest.importorskip("quadprog", reason="no QP solver for pink (pip install quadprog)")
    out = _run("pink_ik.py", "--steps", "3", "--targets", "1")
    assert "time per step coal / elcaps" in out
    assert "elcaps barrier: no mesh collision" in out


def test_pink_barrier_matches_finite_differences():
    pytest.importorskip("pink", reason="pin-pink is not installed (pip install 'elcaps[clients]')")
    import pink

    import elcaps
    from elcaps.integrations.pink import SelfCollisionBarrier
    from elcaps.robot.files import shipped_robots_dir

    robot = elcaps.load_robot("panda")
    body = elcaps.BodyModel.load(shipped_robots_dir() / "models" / "panda.json", robot.links)
    checker = elcaps.Checker(robot, body)
    barrier = SelfCollisionBarrier(checker, n_collision_pairs=5, d_min=0.01)
    model = robot.model
    for q in robot.random_configurations(5, seed=21):
        config = pink.Configuration(model, model.createData(), q)
        h, J = barrier.compute_barrier(config), barrier.compute_jacobian(config)
        d = checker.distances(q)
        assert h.shape == (5,) and J.shape == (5, model.nv)
        np.testing.assert_allclose(np.sort(h), np.sort(d)[:5] - 0.01)
        rows = [int(np.flatnonzero(d - 0.01 == x)[0]) for x in h]
        eps = 1e-6
        fd = np.array([(checker.distances(pin.integrate(model, q, eps * e))[rows]
                        - checker.distances(pin.integrate(model, q, -eps * e))[rows]) / (2 * eps)
                       for e in np.eye(model.nv)]).T
        np.testing.assert_allclose(J, fd, atol=1e-4)
    with pytest.raises(elcaps.InvalidValueError):
        SelfCollisionBarrier(checker, n_collision_pairs=0)
