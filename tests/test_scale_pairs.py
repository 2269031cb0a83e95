"""A collision matrix sampled in shards (issue 19): the counts are coal's on the shards' configurations,
and in-process, 1 and 2 worker processes, a killed worker and an interrupted run resumed write the
byte-identical SRDF."""

from __future__ import annotations

import json
import sys
import warnings

import numpy as np
import pytest

import elcaps
from elcaps.collision_matrix import generate_pairs, shape_collisions
from elcaps.collision_matrix.sharded import pair_job
from elcaps.errors import InvalidValueError
from elcaps.robot.files import shipped_model_path
from elcaps.robot.structure import all_pairs
from elcaps.scale import make_shards, run
from scale_helpers import Interrupted, KillFirstShard, coal_counts, stop_after

distributed = pytest.importorskip("distributed")


cloudpickle = pytest.importorskip("cloudpickle")
cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the fault plugin below goes to the workers

SAMPLES, SHARD, SEED = 60, 15, 5


@pytest.fixture(scope="module")
def panda():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return elcaps.load_robot("panda")


def shard_configurations(robot, samples=SAMPLES, shard=SHARD, seed=SEED):
    return np.concatenate([robot.random_configurations(s.size, seed=s.seed)
                           for s in make_shards(samples, shard, seed)])


@pytest.fixture(scope="module")
def in_process(panda, tmp_path_factory):
    matrix = generate_pairs(panda, samples=SAMPLES, seed=SEED, shard_size=SHARD, progress=False)
    return matrix, srdf_bytes(matrix, tmp_path_factory.mktemp("srdf"))


def srdf_bytes(matrix, folder, name="m.srdf"):
    with open(matrix.write_srdf(str(folder / name)), "rb") as fh:
        return fh.read()


def test_sharded_counts_are_coals_on_the_shards_configurations(panda, in_process):
    matrix, _ = in_process
    pairs = all_pairs(panda)
    expected = coal_counts(panda, pairs, shard_configurations(panda)).sum(0)
    assert [matrix.collisions(p) for p in pairs] == [int(k) for k in expected]
    assert expected.sum() > 0 and matrix.sharding == {"shard_size": SHARD, "shards": 4, "computed": 4, "resumed": 0}
    assert matrix.to_dict()["sharding"]["shards"] == 4


def test_one_and_two_workers_write_the_identical_srdf(panda, in_process, cluster, tmp_path):
    matrix, srdf = in_process
    for where in ({"workers": 1}, {"scheduler": cluster.scheduler_address}):
        other = generate_pairs(panda, samples=SAMPLES, seed=SEED, shard_size=SHARD, progress=False, **where)
        assert srdf_bytes(other, tmp_path) == srdf
        assert other.to_dict() == matrix.to_dict()


def test_the_shapes_oracle_on_workers_is_the_checkers(panda, cluster):
    body = elcaps.BodyModel.load(shipped_model_path("panda"))
    pairs = all_pairs(panda)
    kwargs = {"samples": SAMPLES, "seed": SEED, "shard_size": SHARD, "oracle": "shapes", "body": body,
              "progress": False}
    here = generate_pairs(panda, **kwargs)
    there = generate_pairs(panda, scheduler=cluster.scheduler_address, **kwargs)
    expected = shape_collisions(panda, body, pairs, shard_configurations(panda)).sum(0)
    assert [there.collisions(p) for p in pairs] == [int(k) for k in expected]
    assert there.to_dict() == here.to_dict()


def test_a_killed_worker_writes_the_identical_srdf(panda, in_process, cluster, tmp_path):
    flag = tmp_path / "kill-me"
    flag.write_text("")
    with distributed.Client(cluster) as client:
        client.register_plugin(KillFirstShard(str(flag)), name=f"kill-{tmp_path.name}")
    matrix = generate_pairs(panda, samples=SAMPLES, seed=SEED, shard_size=SHARD, progress=False,
                            scheduler=cluster.scheduler_address, checkpoint=str(tmp_path / "ck"))
    assert not flag.exists()  # a worker did die
    assert srdf_bytes(matrix, tmp_path) == in_process[1]
    assert matrix.sharding["computed"] == SAMPLES // SHARD


def test_an_interrupted_run_resumed_writes_the_identical_srdf(panda, in_process, cluster, tmp_path):
    folder = tmp_path / "ck"
    # the run generate_pairs makes (same job, seed, shard size), stopped by its driver after 2 shards
    with pytest.raises(Interrupted):
        run(pair_job(panda, all_pairs(panda)), SAMPLES, SEED, shard_size=SHARD, checkpoint=folder,
            on_shard=stop_after(2))
    with pytest.raises(InvalidValueError, match="resume"):
        generate_pairs(panda, samples=SAMPLES, seed=SEED, shard_size=SHARD, progress=False, checkpoint=str(folder))
    matrix = generate_pairs(panda, samples=SAMPLES, seed=SEED, shard_size=SHARD, progress=False,
                            scheduler=cluster.scheduler_address, checkpoint=str(folder), resume=True)
    assert (matrix.sharding["resumed"], matrix.sharding["computed"]) == (2, SAMPLES // SHARD - 2)
    assert srdf_bytes(matrix, tmp_path) == in_process[1]


def test_cli_pairs_on_workers_writes_the_in_process_srdf(in_process, cluster, tmp_path, capsys):
    from elcaps.cli.main import main

    base = ["pairs", "panda", "--samples", str(SAMPLES), "--seed", str(SEED), "--shard-size", str(SHARD),
            "--no-progress", "--json"]
    outputs = []
    for k, where in enumerate(([], ["--scheduler", cluster.scheduler_address])):
        out = tmp_path / f"{k}.srdf"
        assert main(base + ["--srdf-out", str(out)] + where) == 0
        doc = json.loads(capsys.readouterr().out)
        assert doc["sharding"]["shards"] == SAMPLES // SHARD
        outputs.append(out.read_bytes())
    assert outputs[0] == outputs[1] == in_process[1]
    assert main(["pairs", "panda", "--samples", "10", "--resume", "--no-progress"]) == 2
    assert "checkpoint" in capsys.readouterr().err
