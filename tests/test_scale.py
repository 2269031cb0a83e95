"""Sharded runs (elcaps.scale, issue 19): the single-process validation, the runner in-process, 1 and 2
worker processes, a killed worker and a resumed run give the identical result (enclosure and the
switched-off audit included), and that result is coal's own count on panda's meshes."""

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
from elcaps.scale import PairSamplingJob, ValidationJob, make_shards, run, shard_seed, validation_job
from elcaps.validation.validate import validate_models
from scale_helpers import Interrupted, coal_counts, stop_after

distributed = pytest.importorskip("distributed")


cloudpickle = pytest.importorskip("cloudpickle")
# The fault-injecting job below is defined here: ship it to the workers by value.
cloudpickle.register_pickle_by_value(sys.modules[__name__])

SAMPLES, SHARD, SEED, DISTANCES = 160, 20, 7, 50


@pytest.fixture(scope="module")
def panda():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = elcaps.load_robot("panda")
    return robot, elcaps.Checker(robot, elcaps.BodyModel.load(shipped_model_path("panda")))


@pytest.fixture(scope="module")
def job(panda):
    robot, checker = panda
    return validation_job(robot, {"model": checker.body}, SAMPLES, SEED, distance_samples=DISTANCES)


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
def in_process(job):
    return run(job, SAMPLES, SEED, shard_size=SHARD)


def without_times(doc):
    """A validation document without its wall times (the only part that may differ between runs)."""
    doc = {k: v for k, v in doc.items() if k != "time"}
    doc["fits"] = {name: {k: v for k, v in f.items() if k != "seconds"} for name, f in doc["fits"].items()}
    return doc


def same(a, b):
    assert without_times(a.report) == without_times(b.report)
    assert a.merged.keys() == b.merged.keys()
    for name in a.merged:
        if not name.startswith("time.") and ".time." not in name:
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


def test_in_process_counts_are_coals(in_process, reference, job):
    result = job.result(in_process.merged, shard_size=SHARD)
    fit = result.fits["model"]
    np.testing.assert_array_equal(fit.counts, reference["counts"])
    assert (fit.free_configs, fit.free_rejected) == (reference["free"], reference["rejected"])
    assert result.samples == SAMPLES and len(fit.hull_gaps) > 0 and fit.distance_violations == 0
    assert fit.vertices_total > 0 and fit.vertices_outside == 0  # enclosure, as the single-process run
    assert result.switched_off is not None and result.switched_off.samples == SAMPLES  # the switched-off audit


def test_the_single_process_validation_is_the_sharded_one(in_process, panda, job):
    robot, checker = panda
    single = validate_models(robot, {"model": checker.body}, samples=SAMPLES, seed=SEED, distance_samples=DISTANCES,
                             shard_size=SHARD)
    assert without_times(single.to_dict()) == without_times(job.result(in_process.merged, shard_size=SHARD).to_dict())
    assert single.shard_size == SHARD


def test_one_and_two_workers_give_the_in_process_result(in_process, cluster, job):
    same(run(job, SAMPLES, SEED, shard_size=SHARD, workers=1), in_process)
    same(run(job, SAMPLES, SEED, shard_size=SHARD, scheduler=cluster.scheduler_address), in_process)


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

    @property
    def samples(self):
        return self.inner.samples

    @property
    def seed(self):
        return self.inner.seed

    def run_shard(self, shard):
        try:
            os.remove(self.flag)  # atomic: exactly one shard claims the flag
        except FileNotFoundError:
            return self.inner.run_shard(shard)
        os._exit(1)

    def merge(self, results):
        return self.inner.merge(results)

    def report(self, merged):
        return self.inner.report(merged)


def test_a_killed_worker_gives_the_identical_result(in_process, cluster, tmp_path, job):
    flag = tmp_path / "kill-me"
    flag.write_text("")
    result = run(KillOnce(job, str(flag)), SAMPLES, SEED, shard_size=SHARD,
                 scheduler=cluster.scheduler_address, checkpoint=tmp_path / "ck")
    assert not flag.exists()  # a worker did die
    same(result, in_process)
    assert result.computed == SAMPLES // SHARD


def test_an_interrupted_run_resumes_to_the_identical_result(in_process, cluster, tmp_path, job):
    folder = tmp_path / "ck"
    with pytest.raises(Interrupted):
        run(job, SAMPLES, SEED, shard_size=SHARD, checkpoint=folder, on_shard=stop_after(3))
    assert len(list(folder.glob("shard-*.npz"))) == 3 and not list(folder.glob(".*tmp"))
    with pytest.raises(InvalidValueError, match="resume"):  # a folder holding a run is not overwritten
        run(job, SAMPLES, SEED, shard_size=SHARD, checkpoint=folder)
    with pytest.raises(InvalidValueError, match="checkpoint"):  # nor resumed as another run
        run(job, SAMPLES, SEED, shard_size=SHARD + 1, checkpoint=folder, resume=True)
    with pytest.raises(InvalidValueError, match="seed"):  # nor run with another seed than the job's
        run(job, SAMPLES, SEED + 1, shard_size=SHARD, checkpoint=folder, resume=True)
    resumed = run(job, SAMPLES, SEED, shard_size=SHARD, checkpoint=folder, resume=True,
                  scheduler=cluster.scheduler_address)
    same(resumed, in_process)
    assert (resumed.resumed, resumed.computed) == (3, SAMPLES // SHARD - 3)
    again = run(job, SAMPLES, SEED, shard_size=SHARD, checkpoint=folder, resume=True)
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


def test_bad_options_raise(job):
    for kwargs in ({"workers": 0}, {"scheduler": ""}, {"resume": True}, {"workers": 2, "scheduler": "tcp://x:1"}):
        with pytest.raises(ElcapsError):
            run(job, SAMPLES, SEED, **kwargs)
    with pytest.raises(InvalidValueError, match="samples"):
        run(job, SAMPLES + 1, SEED)
    with pytest.raises(InvalidValueError, match="models"):
        ValidationJob("panda", (), SAMPLES)


def test_cli_validate_sharded_matches_the_plain_command(capsys, tmp_path):
    """``elcaps validate panda`` and the same command on one worker process with a checkpoint folder
    print the same JSON document (times aside) and write the same report."""
    import json

    from elcaps.cli.main import main

    common = ["validate", "panda", "--model", str(shipped_model_path("panda")), "--samples", "60",
              "--distance-samples", "20", "--no-capsule", "--json", "--no-progress"]
    assert main(common + ["--report", str(tmp_path / "plain")]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert main(common + ["--workers", "1", "--checkpoint", str(tmp_path / "ck"),
                          "--report", str(tmp_path / "sharded")]) == 0
    sharded = json.loads(capsys.readouterr().out)
    assert sharded.pop("sharding") == {"shards": 1, "computed": 1, "resumed": 0}
    for doc in (plain, sharded):
        doc.pop("report")
    assert without_times(plain) == without_times(sharded) and plain["fits"]["model"]["enclosure"] == 1.0
    assert (tmp_path / "sharded" / "validation.md").exists()
