"""Tightness of the fitted shapes against two baselines, per robot, measured in one run.

For each robot (talos, g1, panda, ur5, and paper-humanoid when it loads) and each method:

* ``auto``: ``elcaps.fitting.fit(robot)`` (least-volume kind per link, several shapes where needed);
* ``auto+rN``: ``fit(robot, refine=N)`` (pair-aware refinement, ``--refine N``, default 1; the
  shipped models in ``robots/models/``);
* ``capsule``: ``fit(robot, shapes="capsule")``;
* ``pca``: the PCA capsule (principal axis through the centroid, radius = largest distance to
  the axis, caps placed as tight as possible for that radius);
* ``pyroki``: PyRoki's construction (trimesh's ``minimum_cylinder``, its height used as the
  capsule's segment length, so the caps stand out of the cylinder; trimesh's cylinder is
  approximate, so a few vertices can be left outside and are reported as such);

it prints the fraction of vertices inside (must be 1), and the median and max over links of
shape volume / convex hull volume. For links with several shapes the volume is that of the
union, estimated by Monte Carlo (``--samples`` points in the union's bounding box; standard
error below 1 % here); ``sum`` columns give the summed volumes (an upper bound). It also times
the fit and, for Talos, reports the smallest shape distance over the SRDF's active pairs in the
``half_sitting`` posture (coal on the fitted shapes).

Run: ``python benchmarks/fit_tightness.py [--robots talos g1 ...] [--samples N] [--refine N]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import trimesh
from scipy.spatial import ConvexHull

from elcaps.errors import ElcapsError
from elcaps.fitting import enclose, fit
from elcaps.geometry.shapes import Capsule, Shape
from elcaps.robot.model import load_robot
from elcaps.tools.bench import coal_pair_distances

ROBOTS = ("talos", "g1", "panda", "ur5", "paper-humanoid")


def tight_caps(points: np.ndarray, axis: np.ndarray, origin: np.ndarray, radius: float) -> Capsule:
    """The capsule of ``radius`` about the line (``origin``, ``axis``) with the tightest caps."""
    rel = points - origin
    z = rel @ axis
    rho2 = np.maximum((rel * rel).sum(axis=1) - z * z, 0.0)
    s = np.sqrt(np.maximum(radius * radius - rho2, 0.0))
    e0, e1 = (z + s).min(), (z - s).max()
    if e0 > e1:
        e0 = e1 = 0.5 * (e0 + e1)
    return Capsule(origin + e0 * axis, origin + e1 * axis, radius)


def pca_capsule(points: np.ndarray) -> Capsule:
    centroid = points.mean(axis=0)
    _, v = np.linalg.eigh(np.cov((points - centroid).T))
    axis = v[:, -1]
    rel = points - centroid
    z = rel @ axis
    radius = float(np.sqrt(np.maximum((rel * rel).sum(axis=1) - z * z, 0.0).max()))
    # the smallest growth that absorbs rounding on the tight caps
    return enclose(tight_caps(points, axis, centroid, radius), points)


def pyroki_capsule(points: np.ndarray) -> Capsule:
    cyl = trimesh.bounds.minimum_cylinder(points)
    tf = np.asarray(cyl["transform"])
    axis, centre, half = tf[:3, 2], tf[:3, 3], cyl["height"] / 2
    return Capsule(centre - half * axis, centre + half * axis, float(cyl["radius"]))


def union_volume(shapes: list[Shape], samples: int, rng: np.random.Generator) -> float:
    """Volume of the union of ``shapes`` (exact for one shape, Monte Carlo for several)."""
    if len(shapes) == 1:
        return shapes[0].volume
    dirs = np.vstack([np.eye(3), -np.eye(3)])
    ext = np.array([[s.support(d) @ d for d in dirs] for s in shapes])  # (S, 6)
    lo, hi = -ext[:, 3:].max(axis=0), ext[:, :3].max(axis=0)
    pts = rng.uniform(lo, hi, size=(samples, 3))
    inside = np.zeros(samples, dtype=bool)
    for s in shapes:
        inside |= s.contains(pts)
    return float(np.prod(hi - lo) * inside.mean())


def evaluate(robot, shapes_of: dict[str, list[Shape]], samples: int) -> dict[str, float]:
    rng = np.random.default_rng(0)
    inside = total = 0
    ratios, sums = [], []
    for link in robot.links:
        v = np.asarray(robot.vertices(link))
        shapes = shapes_of[link]
        ok = np.zeros(len(v), dtype=bool)
        for s in shapes:
            ok |= s.contains(v)
        inside += int(ok.sum())
        total += len(v)
        hull = ConvexHull(v).volume
        ratios.append(union_volume(shapes, samples, rng) / hull)
        sums.append(sum(s.volume for s in shapes) / hull)
    return {"inside": inside / total, "median": float(np.median(ratios)), "max": float(np.max(ratios)),
            "median_sum": float(np.median(sums)), "shapes": sum(len(s) for s in shapes_of.values())}


def half_sitting_min_distance(robot, body) -> float:
    q = robot.reference_configuration("half_sitting")
    return min(coal_pair_distances(robot, body, q, support_directions=3000).values())


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="*", default=list(ROBOTS))
    parser.add_argument("--samples", type=int, default=200_000, help="Monte Carlo points per multi-shape link")
    parser.add_argument("--refine", type=int, default=1, metavar="N",
                        help="also fit auto with refine=N (row auto+rN; 0: skip)")
    args = parser.parse_args(argv)
    fit(load_robot("ur5"))  # load the compiled kernels once, outside the timings
    print(f"{'robot':<15}{'method':<9}{'shapes':>7}{'inside':>8}{'median':>8}{'max':>8}{'med sum':>9}{'fit s':>7}")
    for name in args.robots:
        try:
            robot = load_robot(name)
        except ElcapsError as exc:
            print(f"{name:<15}skipped: {exc}")
            continue
        rows = {}
        refined = f"auto+r{args.refine}"
        runs = [("auto", "auto", 0), ("capsule", "capsule", 0)]
        if args.refine > 0:
            runs.insert(1, (refined, "auto", args.refine))
        for label, mode, refine in runs:
            t = time.perf_counter()
            body = fit(robot, shapes=mode, refine=refine)
            elapsed = time.perf_counter() - t
            rows[label] = (evaluate(robot, {l: body.shapes_of(l) for l in robot.links}, args.samples), elapsed)
            if mode == "auto" and name == "talos":
                rows["half_sitting" + ("" if label == "auto" else " " + label)] = half_sitting_min_distance(robot, body)
        for label, fn in (("pca", pca_capsule), ("pyroki", pyroki_capsule)):
            t = time.perf_counter()
            shapes = {l: [fn(np.asarray(robot.vertices(l)))] for l in robot.links}
            rows[label] = (evaluate(robot, shapes, args.samples), time.perf_counter() - t)
        for label in [r[0] for r in runs] + ["pca", "pyroki"]:
            m, elapsed = rows[label]
            print(f"{name:<15}{label:<9}{m['shapes']:>7d}{100 * m['inside']:>7.2f}%{m['median']:>8.3f}{m['max']:>8.3f}"
                  f"{m['median_sum']:>9.3f}{elapsed:>7.2f}")
        for key in [k for k in rows if k.startswith("half_sitting")]:
            which = key.split(" ")[1] if " " in key else "auto"
            print(f"{name:<15}half_sitting: smallest shape distance over active pairs ({which}) "
                  f"{1000 * rows[key]:.1f} mm")
        ratio_pca = rows["pca"][0]["median"]
        print(f"{name:<15}median ratio auto / pca {rows['auto'][0]['median'] / ratio_pca:.3f}, "
              f"capsule / pca {rows['capsule'][0]['median'] / ratio_pca:.3f}, "
              f"auto / pyroki {rows['auto'][0]['median'] / rows['pyroki'][0]['median']:.3f}")


if __name__ == "__main__":
    main()
