"""Scale-out: validation and pair-sampling throughput on the meshes (configurations per second)
in-process, on 1 and on 2 Dask worker processes, as ratios to in-process, and the overhead per shard.

Usage::

    python benchmarks/scale_out.py [--robot panda] [--samples 2000] [--shard-size 100] [--no-distances]

Two jobs: the validation of the robot's shipped model (``elcaps.scale.validation_job``: coal's
collisions on the meshes of the active and the switched-off pairs, the checker, and hull distances
on every configuration unless ``--no-distances``; what ``elcaps validate --workers N`` runs) and
``PairSamplingJob`` (coal's collisions of every link pair, what ``elcaps pairs --workers N`` runs).
For each setting the same run (``elcaps.scale.run(job, samples, seed=0)``) is timed after a warm-up
run, so every process has built its robot, checker and mesh oracle (once per process) and loaded the
numba cache: the rate is the steady one. The cluster's start-up time is printed apart. The overhead
per shard is measured with a job that does nothing (a pair-sampling job with no pairs): the wall
time per shard of 2000 such shards on the 2-worker cluster, i.e. scheduling, pickling, the result's
trip back and the driver's bookkeeping. Every run's report must equal the in-process one, wall times
aside (checked, printed).
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from dataclasses import replace

import elcaps
from elcaps.robot.files import shipped_model_path
from elcaps.scale import PairSamplingJob, run, validation_job
from elcaps.scale.runner import WORKER_ENV


def timed(job, samples, shard_size, **where):
    warm = min(samples, 2 * shard_size)
    if hasattr(job, "samples"):  # a job that knows its run: the same job (same context) on the warm-up run
        warm_job = replace(job, samples=warm, seed=1, distance_samples=min(job.distance_samples, warm))
    else:
        warm_job = job
    run(warm_job, warm, 1, shard_size=shard_size, **where)  # warm-up: every process builds its context
    t = time.perf_counter()
    result = run(job, samples, 0, shard_size=shard_size, **where)
    return result, time.perf_counter() - t


def without_times(report):
    """A report without its wall times (a validation report's ``time`` and each fit's ``seconds``)."""
    out = {k: v for k, v in report.items() if k != "time"}
    if "fits" in out:
        out["fits"] = {n: {k: v for k, v in f.items() if k != "seconds"} for n, f in out["fits"].items()}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--samples", type=int, default=2000)
    parser.add_argument("--shard-size", type=int, default=100)
    parser.add_argument("--no-distances", action="store_true", help="collisions only (no hull-distance gaps)")
    parser.add_argument("--overhead-shards", type=int, default=2000)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    from distributed import LocalCluster

    robot = elcaps.load_robot(args.robot)
    body = elcaps.BodyModel.load(shipped_model_path(args.robot), robot_links=robot.links)
    jobs = {"validation": validation_job(robot, {"model": body}, args.samples, 0,
                                         distance_samples=0 if args.no_distances else args.samples),
            "pairs": PairSamplingJob(args.robot)}
    rows = []
    base = {}
    for name, job in jobs.items():
        base[name], seconds = timed(job, args.samples, args.shard_size)
        rows.append({"job": name, "where": "in-process", "startup_s": 0.0, "seconds": seconds,
                     "cfg_per_s": args.samples / seconds, "identical": True})
    overhead = None
    for n in (1, 2):
        t = time.perf_counter()
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                          env=dict(WORKER_ENV)) as cluster:
            startup = time.perf_counter() - t
            for name, job in jobs.items():
                result, seconds = timed(job, args.samples, args.shard_size, scheduler=cluster.scheduler_address)
                rows.append({"job": name, "where": f"{n} worker(s)", "startup_s": startup, "seconds": seconds,
                             "cfg_per_s": args.samples / seconds,
                             "identical": without_times(result.report) == without_times(base[name].report)})
            if n == 2:
                null = PairSamplingJob(args.robot, pairs=())
                _, null_s = timed(null, args.overhead_shards, 1, scheduler=cluster.scheduler_address)
                overhead = null_s / args.overhead_shards
    rate = {r["job"]: r["cfg_per_s"] for r in rows if r["where"] == "in-process"}
    for r in rows:
        r["vs_in_process"] = r["cfg_per_s"] / rate[r["job"]]
    print(f"{args.robot}: {args.samples} configurations, shards of {args.shard_size}; validation: "
          f"{'collisions only' if args.no_distances else 'collisions + hull distances'}; pairs: every link pair")
    print(f"{'job':<12}{'where':<14}{'start-up s':>12}{'run s':>10}{'cfg/s':>10}{'x in-process':>14}  identical")
    for r in rows:
        print(f"{r['job']:<12}{r['where']:<14}{r['startup_s']:>12.2f}{r['seconds']:>10.2f}{r['cfg_per_s']:>10.1f}"
              f"{r['vs_in_process']:>14.2f}  {r['identical']}")
    print(f"overhead per shard (empty job, {args.overhead_shards} shards, 2 workers): {1e3 * overhead:.2f} ms "
          f"= {overhead * rate['validation']:.2f} validation configurations in-process")
    print(json.dumps({"robot": args.robot, "samples": args.samples, "shard_size": args.shard_size,
                      "distances": not args.no_distances, "rows": rows, "overhead_per_shard_s": overhead}))

if __name__ == "__main__":
    main()
