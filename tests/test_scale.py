"""Sharded runs (elcaps.scale, issue 19): in-process, 1 and 2 worker processes, a killed worker and a
resumed run give the identical result, and that result is coal's own count on panda's meshes."""

from __future__ import annotations

import os
import sys
import warnings
from dataclasses import dataclass

import numpy as np
import pytest

import elcaps
from elcaps.errors import ElcapsError, InvalidValueError
from elcaps.robot.files import shipped_model_path
from elcaps.robot.structure import all_pairs
from elcaps.scale import PairSamplingJob, ValidationJob, make_shards, run, shard_seed
from elcaps.scale.jobs import histogram_percentile
from scale_helpers import coal_counts

distributed = pytest.importorskip("distributed")


cloudpickle = pytest.importorskip("cloudpickle")
# The fault-injecting job below is defined here: ship it to the workers by value.
cloudpickle.register_pickle_by_value(sys.modules[__name__])

SAMPLES, SHARD, SEED = 160, 20, 7


@pytest.fixture(scope="module")
def panda():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = elcaps.load_robot("panda")
    return robot, elcaps.Checker(robot, elcaps.BodyModel.load(shipped_model_path("panda")))


@pytest.fixture(scope="module")
def reference(panda):
    robot, checker = panda
    Q = np.concatenate([robot.random_configurations(s.size, seed=s.seed) for s in make_shards(SAMPLES, SHARD, SEED)])
    mesh = coal_counts(robot, checker.pairs, Q)
    shape = checker.distances(Q) <= 0
    counts = np.stack([(mesh & ~shape).sum(0), (~mesh & shape).sum(0), (mesh & shape).sum(0),
                       (~mesh & ~shape).sum(0)], axis=1)
    free = ~mesh.any(1)
    return {"counts": counts, "free": int(free.sum()), "rejected": int(shape.any(1)[free].sum())}


@pytest.fixture(scope="module")
def in_process():
    return run(ValidationJob("panda"), SAMPLES, SEED, shard_size=SHARD)


def same(a, b):
    assert a.report == b.report
    assert a.merged.keys() == b.merged.keys()
    for name in a.merged:
        np.testing.assert_array_equal(a.merged[name], b.merged[name])


def test_shards_cover_the_run_and_seeds_depend_on_seed_and_index():
    shards = make_shards(105, 20, 3)
    assert [s.size for s in shards] == [20] * 5 + [5]
    assert [s.start for s in shards] == list(range(0, 105, 20))
    assert len({s.seed for s in shards}) == 6
    assert shards[2].seed == shard_seed(3, 2) != shard_seed(4, 2)
    assert make_shards(105, 20, 3) == shards
    for bad in ({"samples": 0}, {"shard_size": 0}, {"seed": -1}, {"samples": 2.5}):
        with pytest.raises(InvalidValueError):
            make_shards(**{"samples": 10, "shard_size": 5, "seed": 0, **bad})


def test_histogram_percentile_matches_numpy_to_a_bin():
    rng = np.random.default_rng(0)
    values = -rng.gamma(2.0, 0.01, 5000)
    low, width, n_bins = -0.25, 1e-4, 2500
    index = np.clip(np.floor((values - low) / width).astype(int) + 1, 0, n_bins + 1)
    counts = np.bincount(index, minlength=n_bins + 2)
    for q in (5, 50, 95):
        exact = np.percentile(values, q, method="inverted_cdf")
        assert abs(histogram_percentile(counts, low, width, q) - exact) <= width


def test_in_process_counts_are_coals(in_process, reference):
    merged, fit = in_process.merged, in_process.report["fits"]["model"]
    np.testing.assert_array_equal(merged["counts"], reference["counts"])
    assert fit["false_negatives"] == reference["counts"][:, 0].sum()
    assert (fit["free_configurations"], fit["free_rejected"]) == (reference["free"], reference["rejected"])
    assert in_process.report["samples"] == SAMPLES and merged["gap_hist"].sum() > 0
    assert fit["distance_violations"] == 0


def test_one_and_two_workers_give_the_in_process_result(in_process, cluster):
    same(run(ValidationJob("panda"), SAMPLES, SEED, shard_size=SHARD, workers=1), in_process)
    same(run(ValidationJob("panda"), SAMPLES, SEED, shard_size=SHARD, scheduler=cluster.scheduler_address),
         in_process)


@dataclass(frozen=True)
class KillOnce:
    """A validation job whose worker process dies (os._exit) on the first shard that finds the flag file."""

    inner: ValidationJob
    flag: str

    @property
    def key(self):
        return self.inner.key

    def describe(self):
        return self.inner.describe()

    def build(self):
        return self.inner.build()

    def run_shard(self, shard):
        try:
            os.remove(self.flag)  # atomic: exactly one shard claims the flag
        except FileNotFoundError:
            return self.inner.run_shard(shard)
        os._exit(1)

    def report(self, merged):
        return self.inner.report(merged)


def test_a_killed_worker_gives_the_identical_result(in_process, cluster, tmp_path):
    flag = tmp_path / "kill-me"
    flag.write_text("")
    result = run(KillOnce(ValidationJob("panda"), str(flag)), SAMPLES, SEED, shard_size=SHARD,
                 scheduler=cluster.scheduler_address, checkpoint=tmp_path / "ck")
    assert not flag.exists()  # a worker did die
    same(result, in_process)
    assert result.computed == SAMPLES // SHARD


class Interrupted(Exception):
    pass


def test_an_interrupted_run_resumes_to_the_identical_result(in_process, cluster, tmp_path):
    folder = tmp_path / "ck"

    def stop_after_three(finished):
        if finished == 3:
            raise Interrupted

    with pytest.raises(Interrupted):
        run(ValidationJob("panda"), SAMPLES, SEED, shard_size=SHARD, checkpoint=folder, on_shard=stop_after_three)
    assert len(list(folder.glob("shard-*.npz"))) == 3 and not list(folder.glob(".*tmp"))
    with pytest.raises(InvalidValueError, match="resume"):  # a folder holding a run is not overwritten
        run(ValidationJob("panda"), SAMPLES, SEED, shard_size=SHARD, checkpoint=folder)
    with pytest.raises(InvalidValueError, match="checkpoint"):  # nor resumed as another run
        run(ValidationJob("panda"), SAMPLES, SEED + 1, shard_size=SHARD, checkpoint=folder, resume=True)
    resumed = run(ValidationJob("panda"), SAMPLES, SEED, shard_size=SHARD, checkpoint=folder, resume=True,
                  scheduler=cluster.scheduler_address)
    same(resumed, in_process)
    assert (resumed.resumed, resumed.computed) == (3, SAMPLES // SHARD - 3)
    again = run(ValidationJob("panda"), SAMPLES, SEED, shard_size=SHARD, checkpoint=folder, resume=True)
    same(again, in_process)
    assert again.computed == 0


def test_pair_sampling_counts_are_coals(panda, cluster):
    robot, _ = panda
    pairs = all_pairs(robot)
    result = run(PairSamplingJob("panda"), 60, 1, shard_size=15, scheduler=cluster.scheduler_address)
    Q = np.concatenate([robot.random_configurations(s.size, seed=s.seed) for s in make_shards(60, 15, 1)])
    expected = coal_counts(robot, pairs, Q).sum(0)
    assert [row["pair"] for row in result.report["pairs"]] == [list(p) for p in pairs]
    np.testing.assert_array_equal(result.merged["collisions"], expected)
    assert expected.sum() > 0


def test_bad_options_raise():
    for kwargs in ({"workers": 0}, {"scheduler": ""}, {"resume": True}, {"workers": 2, "scheduler": "tcp://x:1"}):
        with pytest.raises(ElcapsError):
            run(ValidationJob("panda"), 10, 0, **kwargs)


def test_cli_validate_sharded_matches_the_runner(capsys):
    """``elcaps validate panda --shard-size N --json`` reports what :func:`elcaps.scale.run` computes."""
    import json

    from elcaps.cli.main import main
    from elcaps.scale import ValidationJob
    from elcaps.scale import run as run_shards

    assert main(["validate", "panda", "--samples", "40", "--shard-size", "20", "--distance-samples", "0",
                 "--json", "--no-progress"]) == 0
    doc = json.loads(capsys.readouterr().out)
    direct = run_shards(ValidationJob("panda", distances=False), 40, 0, shard_size=20, progress=False)
    assert doc["fits"] == json.loads(json.dumps(direct.report["fits"])) and doc["shards"] == 2
