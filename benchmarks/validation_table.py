"""Run ``validate`` on every robot and print the validation table (Markdown) for the README.

For each robot: the auto fit and the circular-capsule fit on the same seeded configurations,
collisions against coal on the meshes for all of them, distances against the meshes' convex
hulls on a subset. Prints one Markdown table (false negatives, false-positive rate, enclosure,
distance gap median / p95, time) with the ratio of the false-positive rates, and writes it
(plus the full JSON of every run) where ``--out`` / ``--json-out`` say.

    python benchmarks/validation_table.py --samples 5000 --out table.md
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROBOTS = ("talos", "g1", "panda", "ur5", "paper-humanoid")
# Other example-robot-data URDFs, loaded by path (with their SRDF): a quadruped and an arm.
BY_PATH = (
    ("anymal", "anymal_b_simple_description/robots/anymal.urdf", "anymal_b_simple_description/srdf/anymal.srdf"),
    ("solo12", "solo_description/robots/solo12.urdf", "solo_description/srdf/solo.srdf"),
    ("kinova", "kinova_description/robots/kinova.urdf", "kinova_description/srdf/kinova.srdf"),
)


def _load(name: str):
    from elcaps.robot.files import example_robot_data_robots
    from elcaps.robot.model import load_robot

    if name in ROBOTS:
        return load_robot(name)
    for key, urdf, srdf in BY_PATH:
        if key == name:
            root = example_robot_data_robots()
            return load_robot(root / urdf, srdf=root / srdf)
    return load_robot(name)


def _mm(v) -> str:
    return "–" if v is None or v != v else f"{v * 1e3:.2f}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robots", nargs="*", default=[*ROBOTS, *(k for k, _, _ in BY_PATH)])
    parser.add_argument("--samples", type=int, default=5000)
    parser.add_argument("--distance-samples", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="write the Markdown table here")
    parser.add_argument("--json-out", type=Path, default=None, help="write every run's JSON here")
    args = parser.parse_args(argv)

    from elcaps._io import to_jsonable
    from elcaps.validation.validate import validate

    header = ("| robot | pairs | fit | false negatives | enclosure | false positives | FP rate | "
              "FP rate auto / capsule | gap median (mm) | gap p95 (mm) | time (s) |")
    lines = [header, "|---|---|---|---|---|---|---|---|---|---|---|"]
    runs = {}
    failed = False
    for name in args.robots:
        robot = _load(name)
        t0 = time.perf_counter()
        result = validate(robot, samples=args.samples, seed=args.seed, distance_samples=args.distance_samples,
                          progress=sys.stderr.isatty())
        elapsed = time.perf_counter() - t0
        doc = result.to_dict()
        doc["wall_seconds"] = elapsed
        runs[name] = doc
        failed |= not result.passed
        auto, cap = result.fits["auto"], result.fits["capsule"]
        ratio = auto.false_positive_rate / cap.false_positive_rate if cap.false_positive_rate else float("nan")
        for fname, f in result.fits.items():
            lines.append(
                f"| {name} | {len(result.pairs)} | {fname} | {f.false_negatives} | {100 * f.enclosure:.2f}% | "
                f"{f.false_positives} | {100 * f.false_positive_rate:.3f}% | "
                f"{f'{ratio:.2f}' if fname == 'auto' and ratio == ratio else ''} | "
                f"{_mm(f.gap_median)} | {_mm(f.gap_p95)} | {f'{elapsed:.1f}' if fname == 'auto' else ''} |")
        print(f"{name}: {elapsed:.1f} s, passed={result.passed}, FP rate auto {100 * auto.false_positive_rate:.3f}% "
              f"capsule {100 * cap.false_positive_rate:.3f}% (ratio {ratio:.2f})", file=sys.stderr, flush=True)
    table = "\n".join(lines) + "\n"
    caption = (f"\n{args.samples} seeded random configurations per robot (seed {args.seed}); collisions against coal "
               f"on the meshes on all, distances against the meshes' convex hulls on {args.distance_samples}. "
               "FP rate = false positives / (false positives + true negatives) over (configuration, pair) samples; "
               "gap = shape distance − hull distance (≤ 0 when the shapes enclose the meshes). "
               "Time: `validate` wall clock, both fits included.\n")
    sys.stdout.write(table + caption)
    for path, text in ((args.out, table + caption),
                       (args.json_out, json.dumps(to_jsonable(runs), indent=1) + "\n" if args.json_out else None)):
        if path is not None:
            tmp = path.with_name(f".{path.name}.tmp")
            tmp.write_text(text)
            os.replace(tmp, path)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
