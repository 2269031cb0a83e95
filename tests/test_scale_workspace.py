"""The arm workspace in shards of grid indices (issue 19): in-process, 1 and 2 worker processes, a
killed worker and an interrupted run resumed give arm_workspace's result (which tests/test_workspace.py
checks against a brute force: Pinocchio FK in a loop and coal on the shapes)."""

from __future__ import annotations

import json
import sys
import warnings

import numpy as np
import pytest

from elcaps.errors import InvalidValueError
from elcaps.paper.humanoid import arm_joint_names, paper_humanoid_body
from elcaps.paper.workspace import arm_workspace
from elcaps.paper.workspace_job import sharded_workspace, workspace_job
from elcaps.robot.model import load_robot
from elcaps.scale import run
from scale_helpers import Interrupted, KillFirstShard, stop_after

distributed = pytest.importorskip("distributed")


cloudpickle = pytest.importorskip("cloudpickle")
cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the fault plugin below goes to the workers

STEP = 20.0
SHARD = 999  # neither a multiple of 8 (the packed masks) nor of a sub-grid's repeat


@pytest.fixture(scope="module")
def humanoid():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = load_robot("paper-humanoid")
    bodies = {n: paper_humanoid_body(n) for n in ("elliptical", "circular")}
    return robot, bodies, arm_joint_names("right"), "right_wrist", "right_lower_arm"


def call(humanoid, **kwargs):
    robot, bodies, joints, tip, elbow = humanoid
    return sharded_workspace(robot, bodies, joints, tip, elbow, STEP, q0=robot.neutral(), **kwargs)


@pytest.fixture(scope="module")
def reference(humanoid):
    robot, bodies, joints, tip, elbow = humanoid
    return arm_workspace(robot, bodies, joints, tip, elbow, STEP, q0=robot.neutral())


def same(a, b):
    sa, sb = a.summary(), b.summary()
    sa.pop("seconds")
    sb.pop("seconds")
    assert sa == sb
    np.testing.assert_array_equal(a.all_points, b.all_points)
    for name in a.bodies:
        for field in ("free", "points", "elbow_points"):
            np.testing.assert_array_equal(getattr(a.bodies[name], field), getattr(b.bodies[name], field))


def test_in_process_shards_give_arm_workspace(humanoid, reference):
    result, done = call(humanoid, shard_size=SHARD)
    same(result, reference)
    assert done.shards == -(-reference.n_configurations // SHARD) > 3
    assert 0 < result.bodies["circular"].n_free < result.bodies["elliptical"].n_free < reference.n_configurations


def test_one_and_two_workers_give_arm_workspace(humanoid, reference, cluster):
    for where in ({"workers": 1}, {"scheduler": cluster.scheduler_address}):
        result, _ = call(humanoid, shard_size=SHARD, **where)
        same(result, reference)


def test_a_killed_worker_gives_arm_workspace(humanoid, reference, cluster, tmp_path):
    flag = tmp_path / "kill-me"
    flag.write_text("")
    with distributed.Client(cluster) as client:
        client.register_plugin(KillFirstShard(str(flag)), name=f"kill-{tmp_path.name}")
    result, done = call(humanoid, shard_size=SHARD, scheduler=cluster.scheduler_address,
                        checkpoint=str(tmp_path / "ck"))
    assert not flag.exists()  # a worker did die
    same(result, reference)
    assert done.computed == done.shards


def test_an_interrupted_run_resumed_gives_arm_workspace(humanoid, reference, cluster, tmp_path):
    robot, bodies, joints, tip, elbow = humanoid
    folder = tmp_path / "ck"
    job = workspace_job(robot, bodies, joints, tip, elbow, STEP, q0=robot.neutral())

    with pytest.raises(Interrupted):  # the run sharded_workspace makes, stopped by its driver
        run(job, reference.n_configurations, 0, shard_size=SHARD, checkpoint=folder, on_shard=stop_after(3))
    with pytest.raises(InvalidValueError, match="resume"):
        call(humanoid, shard_size=SHARD, checkpoint=str(folder))
    with pytest.raises(InvalidValueError, match="checkpoint"):  # another shard size is another run
        call(humanoid, shard_size=SHARD + 1, checkpoint=str(folder), resume=True)
    result, done = call(humanoid, shard_size=SHARD, checkpoint=str(folder), resume=True,
                        scheduler=cluster.scheduler_address)
    assert (done.resumed, done.computed) == (3, done.shards - 3)
    same(result, reference)


def test_cli_workspace_on_workers_matches_in_process(cluster, capsys):
    """The CLI's sharded run equals its in-process one, also with --set (the workers rebuild the URDF)."""
    from elcaps.cli.main import main

    base = ["workspace", "--step", "30", "--set", "torso_cap_height=0.10", "--json"]
    assert main(base) == 0
    plain = json.loads(capsys.readouterr().out)
    assert main(base + ["--scheduler", cluster.scheduler_address, "--shard-size", "500", "--no-progress"]) == 0
    sharded = json.loads(capsys.readouterr().out)
    assert sharded.pop("sharding")["shards"] > 1
    plain.pop("seconds")
    sharded.pop("seconds")
    assert sharded == plain and plain["dimensions"] == {"torso_cap_height": 0.10}
