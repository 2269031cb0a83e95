"""The big validation table: ``validate`` on many robots, with the default pairs and with generated pairs.

For each robot and each pair source:

- ``default``: the pairs ``elcaps.fit`` uses (``default_pairs``: all minus adjacent and rigid pairs,
  minus the SRDF's disabled pairs except those known to collide);
- ``generated``: ``elcaps pairs ROBOT --srdf-out F`` (``generate_pairs`` on the meshes, written to
  an SRDF), then the robot loaded again with ``--srdf F``;

the auto fit is validated against coal on the meshes on the same seeded configurations and the
table gets: false negatives on active pairs, configurations where a switched-off pair collides
(missed; parent–child and rigid pairs in contact by design apart), free rejection, enclosure,
passed, time. Robots that fail to load are listed with the reason. Every row is written to
``--out`` as soon as it is measured (atomically), so an interrupted run keeps its rows.

    python benchmarks/validation_table.py --samples 5000 --out table.md
    python benchmarks/validation_table.py panda ur5 --samples 500 --sources default
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
import traceback
from pathlib import Path

ROBOTS = ("talos", "g1", "panda", "ur5", "paper-humanoid")
# example-robot-data URDFs loaded by path (SRDF given where the second path is not None)
BY_PATH = (
    ("anymal", "anymal_b_simple_description/robots/anymal.urdf", "anymal_b_simple_description/srdf/anymal.srdf"),
    ("solo12", "solo_description/robots/solo12.urdf", "solo_description/srdf/solo.srdf"),
    ("kinova", "kinova_description/robots/kinova.urdf", "kinova_description/srdf/kinova.srdf"),
    ("a1", "a1_description/urdf/a1.urdf", None),
    ("go1", "go1_description/urdf/go1.urdf", None),
    ("go2", "go2_description/urdf/go2.urdf", None),
    ("b1", "b1_description/urdf/b1.urdf", None),
    ("bolt", "bolt_description/robots/bolt.urdf", None),
    ("hyq", "hyq_description/robots/hyq_no_sensors.urdf", None),
    ("laikago", "laikago_description/urdf/laikago.urdf", None),
    ("anymal_c", "anymal_c_simple_description/urdf/anymal.urdf", None),
    ("icub_reduced", "icub_description/robots/icub_reduced.urdf", None),
    ("romeo_small", "romeo_description/urdf/romeo_small.urdf", None),
    ("simple_humanoid", "simple_humanoid_description/urdf/simple_humanoid.urdf", None),
    ("ur3", "ur_description/urdf/ur3_robot.urdf", None),
    ("ur10", "ur_description/urdf/ur10_robot.urdf", None),
    ("xarm7", "xarm_description/urdf/xarm7.urdf", None),
    ("z1", "z1_description/urdf/z1.urdf", None),
    ("so100", "so_arm_description/urdf/so100.urdf", None),
    ("finger_edu", "finger_edu_description/robots/finger_edu.urdf", None),
    ("double_pendulum", "double_pendulum_description/urdf/double_pendulum_simple.urdf", None),
)
SOURCES = ("default", "generated")


def _load(name: str, srdf: str | None = None):
    """(robot, how it was loaded) for a known name, a BY_PATH key or a URDF path."""
    from elcaps.robot.files import example_robot_data_robots
    from elcaps.robot.model import load_robot

    if name in ROBOTS:
        return load_robot(name, srdf=srdf), name
    for key, urdf, own_srdf in BY_PATH:
        if key == name:
            root = example_robot_data_robots()
            use = srdf if srdf is not None else (root / own_srdf if own_srdf else None)
            return load_robot(root / urdf, srdf=use), f"{urdf}" + (f" + {own_srdf}" if own_srdf else "")
    return load_robot(name, srdf=srdf), name


def _pct(v) -> str:
    return "–" if v is None or v != v else f"{100 * v:.1f} %"


def _write(path: Path | None, text: str) -> None:
    if path is None:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


HEADER = ("| robot | pairs from | links | active | switched off | false negatives | missed via switched-off pairs "
          "| by-design pairs in contact | meshes collide (configs) | free rejection | enclosure | passed | time (s) |")


def _row(name: str, source: str, robot, result, elapsed: float) -> tuple[str, dict]:
    f = result.fits["auto"]
    off = result.switched_off
    fd = f.to_dict()
    missed = off.rows(False) if off is not None else []
    design = off.rows(True) if off is not None else []
    cfg = fd["configurations"]
    text = (f"| {name} | {source} | {len(robot.links)} | {len(result.pairs)} | {len(off.pairs) if off else '–'} | "
            f"{f.false_negatives} | {f.missed_switched_off} | {len(design)} | {_pct(cfg['collision_rate_meshes'])} | "
            f"{_pct(f.free_rejection)} | {100 * f.enclosure:.2f} % | {'yes' if f.passed else '**no**'} | "
            f"{elapsed:.0f} |")
    detail = {"robot": name, "source": source, "passed": f.passed, "false_negatives": f.false_negatives,
              "false_negative_pairs": [p for p in fd["pairs"] if p["false_negatives"]],
              "missed_switched_off": f.missed_switched_off, "missed_pairs": missed,
              "switched_off_called_free": f.switched_off_called_free,
              "free_rejection": f.free_rejection, "free_rejection_pairs": f.free_rejection_pairs[:5],
              "seconds": elapsed}
    return text, detail


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robots", nargs="*", default=[*ROBOTS, *(k for k, _, _ in BY_PATH)],
                        help="known names, keys of BY_PATH, or URDF paths (default: all)")
    parser.add_argument("--samples", type=int, default=5000, help="validation configurations (default 5000)")
    parser.add_argument("--pairs-samples", type=int, default=10_000,
                        help="samples of generate_pairs for the 'generated' source (default 10000, as elcaps pairs)")
    parser.add_argument("--distance-samples", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sources", nargs="+", choices=SOURCES, default=list(SOURCES))
    parser.add_argument("--out", type=Path, default=None, help="write the Markdown table here")
    parser.add_argument("--json-out", type=Path, default=None, help="write every run's details here")
    args = parser.parse_args(argv)

    from elcaps.collision_matrix import generate_pairs
    from elcaps.validation.validate import validate

    lines = [HEADER, "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    skipped: list[str] = []
    details: list[dict] = []
    failed = False
    t_all = time.perf_counter()

    def flush() -> str:
        caption = (f"\n{args.samples} seeded random configurations per row (seed {args.seed}), auto fit, coal on "
                   f"the meshes for every pair (active and switched off); 'generated' = `generate_pairs` on the "
                   f"meshes ({args.pairs_samples} samples) written as SRDF and loaded with `--srdf`. Machine: "
                   f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
                   f"{time.perf_counter() - t_all:.0f} s so far.\n")
        if skipped:
            caption += "\nNot in the table (failed to load or run):\n\n" + "".join(f"- {s}\n" for s in skipped)
        text = "\n".join(lines) + "\n" + caption
        _write(args.out, text)
        if args.json_out is not None:
            from elcaps.cli.common import to_jsonable

            _write(args.json_out, json.dumps(to_jsonable(details), indent=1) + "\n")
        return text

    for name in args.robots:
        try:
            robot, how = _load(name)
        except Exception as exc:  # a robot that does not load is listed, not fatal
            skipped.append(f"{name}: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}")
            print(f"{name}: skipped ({skipped[-1]})", file=sys.stderr, flush=True)
            flush()
            continue
        for source in args.sources:
            try:
                t0 = time.perf_counter()
                subject = robot
                if source == "generated":
                    matrix = generate_pairs(robot, samples=args.pairs_samples, seed=args.seed)
                    with tempfile.TemporaryDirectory() as tmp:
                        srdf = Path(tmp) / f"{name}.srdf"
                        matrix.write_srdf(srdf)
                        subject, _ = _load(name, srdf=str(srdf))
                        result = validate(subject, samples=args.samples, seed=args.seed,
                                          distance_samples=args.distance_samples, capsule=False)
                else:
                    result = validate(subject, samples=args.samples, seed=args.seed,
                                      distance_samples=args.distance_samples, capsule=False)
                elapsed = time.perf_counter() - t0
            except Exception as exc:
                skipped.append(f"{name} ({source}): {type(exc).__name__}: "
                               f"{str(exc).splitlines()[0] if str(exc) else ''}")
                traceback.print_exc()
                flush()
                continue
            text, detail = _row(name, source, subject, result, elapsed)
            detail["loaded"] = how
            lines.append(text)
            details.append(detail)
            failed |= not detail["passed"]
            print(text, file=sys.stderr, flush=True)
            flush()
    sys.stdout.write(flush())
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
