"""The viewer: started headless, a joint moved through its API, the closest pair read back."""

from __future__ import annotations

import urllib.request

import numpy as np
import pytest

pytest.importorskip("viser")

from elcaps.body import BodyModel
from elcaps.check.checker import Checker
from elcaps.robot.files import shipped_model_path
from elcaps.tools.view import Viewer


@pytest.fixture(scope="module")
def talos_viewer(load_cached):
    robot = load_cached("talos")
    viewer = Viewer(robot, BodyModel.load(shipped_model_path("talos")), port=0)
    yield viewer
    viewer.stop()


def test_viewer_serves_its_address(talos_viewer):
    assert talos_viewer.address.startswith("http://127.0.0.1:")
    with urllib.request.urlopen(talos_viewer.address, timeout=10) as page:
        assert page.status == 200


def test_moving_a_joint_reports_the_closest_pair(talos_viewer, load_cached):
    robot = load_cached("talos")
    checker = Checker(robot, talos_viewer.body)
    talos_viewer.set_state("half_sitting")
    for joint, value in (("arm_left_4_joint", -1.9), ("torso_2_joint", 0.4), ("arm_right_1_joint", 0.9)):
        talos_viewer.set_joint(joint, value)
        expected = robot.reference_configuration("half_sitting").copy()
        # the configuration shown is half sitting with the moved joints changed (Pinocchio's indexing)
        for name, v in (("arm_left_4_joint", -1.9), ("torso_2_joint", 0.4), ("arm_right_1_joint", 0.9)):
            expected[robot.model.joints[robot.model.getJointId(name)].idx_q] = v
            if name == joint:
                break
        np.testing.assert_array_equal(talos_viewer.q, expected)
        d = checker.distances(expected[None])[0]
        a, b, dist = talos_viewer.closest_pair()
        k = int(np.argmin(d))
        assert (a, b) == checker.pairs[k]
        assert dist == pytest.approx(d[k], abs=1e-9)
        assert talos_viewer.colliding_pairs() == [p for p, x in zip(checker.pairs, d, strict=True) if x < 0]
        wa, wb = talos_viewer.witness_points()
        assert np.linalg.norm(wb - wa) == pytest.approx(abs(d[k]), abs=1e-6)
        assert f"{a} – {b}" in talos_viewer.status_text()


def test_random_free_configuration_is_free(talos_viewer, load_cached):
    checker = Checker(load_cached("talos"), talos_viewer.body)
    assert talos_viewer.random_free(seed=3)
    assert not checker.in_collision(talos_viewer.q)
    assert talos_viewer.colliding_pairs() == []
    assert talos_viewer.closest_pair()[2] > 0


def test_unknown_joint_lists_the_valid_ones(talos_viewer):
    from elcaps.errors import ElcapsError

    with pytest.raises(ElcapsError, match="arm_left_4_joint"):
        talos_viewer.set_joint("arm_left_9_joint", 0.0)


def test_cli_view_prints_its_address():
    import subprocess
    import sys
    import time

    proc = subprocess.Popen([sys.executable, "-m", "elcaps.cli.main", "view", "panda", "--model", "shipped",
                             "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        deadline, line = time.monotonic() + 120, ""
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if line.startswith("elcaps view:") or not line:
                break
        assert line.startswith("elcaps view: panda at http://127.0.0.1:"), line
        address = line.split(" at ")[1].split()[0]
        with urllib.request.urlopen(address, timeout=10) as page:
            assert page.status == 200
    finally:
        proc.terminate()
        proc.wait(timeout=30)
