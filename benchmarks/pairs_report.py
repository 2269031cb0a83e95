"""Collision-pair report: the generated matrix against shipped SRDFs (talos, panda) and on G1 (no SRDF).

For talos and panda: how many pairs both the generated matrix and the shipped SRDF disable, how
many only ours, how many only theirs (the generated matrix's ``Never`` pairs counted as disabled,
as MoveIt's SRDFs do, and also kept active, our default).

For g1: with the generated matrix, whether any active pair's meshes collide at the neutral
configuration (coal on the meshes is the judge), and the fraction of random configurations
(a different seed from the one the matrix was generated with) in collision with the generated
active pairs, with the cheap default pairs (all minus adjacent) and with all pairs.

Usage::

    python benchmarks/pairs_report.py [--samples 2000] [--check 1000] [--oracle meshes|shapes|both]
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time

import numpy as np

from elcaps.cli.common import format_table
from elcaps.collision_matrix import compare_with_srdf, generate_pairs, mesh_collisions
from elcaps.robot.model import load_robot
from elcaps.robot.structure import all_pairs, default_pairs


def _shapes_available() -> bool:
    try:
        from elcaps.check.checker import Checker  # noqa: F401
        from elcaps.fitting import fit  # noqa: F401
    except ImportError:
        return False
    return True


def srdf_rows(name: str, samples: int, seed: int, oracles: list[str], defaults: list[str | None]) -> list[dict]:
    """Agreement rows for one robot: per oracle, per Default configuration, Never disabled / active."""
    robot = load_robot(name)
    body = _fit(robot) if "shapes" in oracles else None
    rows = []
    for oracle, default_q in itertools.product(oracles, defaults):
        t0 = time.perf_counter()
        m = generate_pairs(robot, body=body, samples=samples, seed=seed, oracle=oracle, progress=False,
                           default_q=default_q)
        dt = time.perf_counter() - t0
        for count_never in (True, False):
            a = compare_with_srdf(robot, m, count_never=count_never)
            rows.append({
                "robot": name, "oracle": oracle, "Default at": default_q or "neutral",
                "Never": "disabled" if count_never else "active",
                "pairs": m.n_pairs, "srdf_disabled": a["both"] + a["only_theirs"],
                "ours_disabled": a["both"] + a["only_ours"], "both": a["both"],
                "only_ours": a["only_ours"], "only_theirs": a["only_theirs"],
                "only_ours_by": _fmt(a["only_ours_by_reason"]), "only_theirs_by": _fmt(a["only_theirs_by_reason"]),
                "seconds": dt,
            })
    return rows


def _fit(robot):
    """The fitted shapes, once per robot (the fit's time is printed, not counted in the rows)."""
    from elcaps.fitting import fit

    t0 = time.perf_counter()
    body = fit(robot)
    print(f"(fitted {robot.name}: {len(body.shapes)} shapes in {time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return body


def _fmt(d: dict[str, int]) -> str:
    return ",".join(f"{k}:{v}" for k, v in sorted(d.items())) or "-"


def g1_rows(samples: int, seed: int, check: int, oracles: list[str]) -> list[dict]:
    robot = load_robot("g1")
    every = all_pairs(robot)
    q0 = robot.neutral()[None, :]
    Q = robot.random_configurations(check, seed=seed + 1)
    hits_all = mesh_collisions(robot, every, Q)  # (check, P) on the meshes, once for every pair set
    hits0 = mesh_collisions(robot, every, q0)[0]
    col = {p: k for k, p in enumerate(every)}

    def row(label: str, pairs: list) -> dict:
        idx = np.array([col[p] for p in pairs], dtype=np.int64)
        in_collision = hits_all[:, idx].any(axis=1) if len(idx) else np.zeros(len(Q), bool)
        return {"robot": "g1", "pair set": label, "active": len(pairs),
                "neutral_colliding_pairs": int(hits0[idx].sum()) if len(idx) else 0,
                "configs_in_collision": float(in_collision.mean())}

    rows = [row("all pairs", every), row("default_pairs (all - Adjacent - Rigid)", default_pairs(robot))]
    body = _fit(robot) if "shapes" in oracles else None
    for oracle in oracles:
        m = generate_pairs(robot, body=body, samples=samples, seed=seed, oracle=oracle, progress=False)
        rows.append(row(f"generated ({oracle})", m.active))
        never = set(m.never)  # drop_never=True gives exactly this active list
        rows.append(row(f"generated ({oracle}), Never dropped", [p for p in m.active if p not in never]))
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=2000, help="samples for the generated matrix (default 2000)")
    ap.add_argument("--check", type=int, default=1000, help="random configurations judged on G1 (default 1000)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--oracle", choices=("meshes", "shapes", "both"), default="both",
                    help="oracle of the generated matrix (default: both when the checker is available)")
    args = ap.parse_args(argv)
    oracles = ["meshes", "shapes"] if args.oracle == "both" else [args.oracle]
    if "shapes" in oracles and not _shapes_available():
        print("(shapes oracle unavailable: elcaps.check.checker / elcaps.fitting not importable)", file=sys.stderr)
        oracles = [o for o in oracles if o != "shapes"]
    print(f"# generated matrix vs shipped SRDF ({args.samples} samples, seed {args.seed})")
    rows = (srdf_rows("talos", args.samples, args.seed, oracles, [None, "half_sitting"])
            + srdf_rows("panda", args.samples, args.seed, oracles, [None]))
    print(format_table(rows))
    print()
    print(f"# g1 (no SRDF): coal on the meshes judges {args.check} random configurations (seed {args.seed + 1})")
    print(format_table(g1_rows(args.samples, args.seed, args.check, oracles)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
