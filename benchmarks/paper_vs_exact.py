"""The paper's critical-point test against the exact signed distance, on random near-contact pairs.

For each kind of pair the paper handles (capsule P against capsule, elliptical capsule, sphere,
ellipsoid) it draws random pairs of body-segment sizes (5–20 cm) placed near contact
(|exact distance| < 0.25 × the smaller size), and reports, side by side in one run:

* how often the paper's collision decision disagrees with the sign of the exact distance
  (false negatives: the paper misses a collision; false positives: it reports one that is not);
* the deepest penetration the paper misses, and the largest |paper distance - exact distance|;
* the time per pair of the compiled kernels (single thread): exact distance
  (``signed_distance_value``), exact decision (``overlap``) and the paper's test, with ratios.

With ``--coal`` it also prints how coal 3's own results compare with exact references on the same
kind of random pairs: capsule–capsule against exact rational arithmetic at 1 mm – 1 m, and
penetrating ellipsoid pairs (coal's EPA) against elcaps.

Run: ``python benchmarks/paper_vs_exact.py [--pairs 20000] [--seed 0] [--coal]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit
from scipy.spatial.transform import Rotation

from elcaps.geometry.narrowphase.epa import epa
from elcaps.geometry.narrowphase.gjk import gjk
from elcaps.geometry.narrowphase.kernels import overlap, paper_collide, signed_distance_value
from elcaps.geometry.narrowphase.reference import exact_segment_distance
from elcaps.geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Sphere


@njit(cache=True)
def _exact_all(ka, pa, kb, pb, out):
    for i in range(pa.shape[0]):
        out[i] = signed_distance_value(ka, pa[i], kb, pb[i])


@njit(cache=True)
def _overlap_all(ka, pa, kb, pb, col):
    for i in range(pa.shape[0]):
        col[i] = overlap(ka, pa[i], kb, pb[i])


@njit(cache=True)
def _paper_all(ka, pa, kb, pb, col, out):
    for i in range(pa.shape[0]):
        c, d = paper_collide(ka, pa[i], kb, pb[i])
        col[i] = c
        out[i] = d


def _shape(kind: str, rng: np.random.Generator, center: np.ndarray):
    size = rng.uniform(0.05, 0.2)
    rot = Rotation.random(random_state=rng.integers(2**31)).as_matrix()
    if kind == "capsule":
        axis = rot[:, 2] * size * rng.uniform(1.0, 3.0)
        return Capsule(center - axis / 2, center + axis / 2, size * rng.uniform(0.2, 0.5)), size
    if kind == "sphere":
        return Sphere(center, size * rng.uniform(0.4, 0.8)), size
    if kind == "ellipsoid":
        return Ellipsoid(center, rot, size * rng.uniform(0.3, 1.0, 3)), size
    ab = size * rng.uniform(0.4, 1.0, 2)
    return EllipticalCapsule(center, rot, ab.max(), ab.min(), size * rng.uniform(0.2, 0.6),
                             size * rng.uniform(1.0, 3.0)), size


def _pairs(kind_q: str, n: int, rng: np.random.Generator):
    """(kind codes, (n, 16) packed P, (n, 16) packed Q), all near contact."""
    kept_a, kept_b, total = [], [], 0
    while total < n:
        pa, pb, sizes = [], [], []
        for _ in range(2 * n):
            p, sp = _shape("capsule", rng, np.zeros(3))
            q, sq = _shape(kind_q, rng, rng.normal(size=3) * 0.15)
            pa.append(p.packed()[1])
            pb.append(q.packed()[1])
            sizes.append(min(sp, sq))
        ka, kb = p.code, q.code
        pa, pb, sizes = np.array(pa), np.array(pb), np.array(sizes)
        d = np.empty(len(pa))
        _exact_all(ka, pa, kb, pb, d)
        keep = np.abs(d) < 0.25 * sizes
        kept_a.append(pa[keep])
        kept_b.append(pb[keep])
        total += int(keep.sum())
    return ka, kb, np.vstack(kept_a)[:n], np.vstack(kept_b)[:n]


@njit(cache=True)
def _gjk_epa_stats(core_a, pa, core_b, pb, its, nverts):
    """GJK iterations per pair and, for intersecting cores, EPA polytope vertices (else 0)."""
    wa = np.empty(3)
    wb = np.empty(3)
    n = np.empty(3)
    for i in range(pa.shape[0]):
        inter, _, it = gjk(pa[i], core_a, pb[i], core_b, wa, wb)
        its[i] = it
        nverts[i] = 0
        if inter:
            _, _, nv = epa(pa[i], core_a, pb[i], core_b, wa, wb, n)
            nverts[i] = nv


@njit(cache=True)
def _exact_subset(ka, pa, kb, pb, idx, out):
    for j in range(idx.shape[0]):
        out[j] = signed_distance_value(ka, pa[idx[j]], kb, pb[idx[j]])


def _time(fn, *args, repeat=5) -> float:
    fn(*args)
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn(*args)
        best = min(best, time.perf_counter() - t)
    return best


def _coal_report(rng: np.random.Generator, n: int) -> None:
    import coal

    from elcaps.geometry.narrowphase import distance

    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    req.gjk_tolerance = 1e-12
    req.epa_tolerance = 1e-10
    req.epa_max_iterations = 255

    def coal_sd(shape):
        k, p = shape.packed()
        rot, c = p[3:12].reshape(3, 3), p[0:3]
        if k == 1:
            return coal.Capsule(p[12], 2 * p[15]), coal.Transform3s(rot, c)
        return coal.Ellipsoid(*p[12:15]), coal.Transform3s(rot, c)

    print("\n| capsule–capsule scale | pairs | max abs(elcaps - exact) m | max abs(coal - exact) m "
          "| coal off > 1e-9 m |")
    print("|---|---|---|---|---|")
    for scale in (1e-3, 1e-2, 1e-1, 1.0):
        e_el, e_coal, bad = 0.0, 0.0, 0
        for _ in range(n):
            caps = []
            for c in (np.zeros(3), rng.normal(size=3) * scale):
                axis = rng.normal(size=3)
                axis *= scale * rng.uniform(0.2, 1.5) / np.linalg.norm(axis)
                caps.append(Capsule(c - axis / 2, c + axis / 2, scale * rng.uniform(0.1, 0.6)))
            a, b = caps
            ends = []
            for cap in caps:
                _, p = cap.packed()
                z = p[3:12].reshape(3, 3)[:, 2]
                ends += [p[0:3] - p[15] * z, p[0:3] + p[15] * z]
            ex = exact_segment_distance(*ends) - a.radius - b.radius
            res = coal.DistanceResult()
            dc = coal.distance(*coal_sd(a), *coal_sd(b), req, res)
            e_el = max(e_el, abs(distance(a, b).distance - ex))
            e_coal = max(e_coal, abs(dc - ex))
            bad += abs(dc - ex) > 1e-9
        print(f"| {scale:g} m | {n} | {e_el:.1e} | {e_coal:.1e} | {bad} |")
    fails, off, pen, worst = 0, 0, 0, 0.0
    while pen < n:
        ells = [Ellipsoid(rng.normal(size=3) * 0.05 * k, Rotation.random(random_state=rng.integers(2**31)).as_matrix(),
                          rng.uniform(0.02, 0.1, 3)) for k in (0, 1)]
        d = distance(*ells).distance
        if d >= 0:
            continue
        pen += 1
        res = coal.DistanceResult()
        dc = coal.distance(*coal_sd(ells[0]), *coal_sd(ells[1]), req, res)
        if dc < -1e300:
            fails += 1
            continue
        off += abs(dc - d) > 1e-6
        worst = max(worst, abs(dc - d))
    print(f"\npenetrating ellipsoid pairs: {pen}; coal EPA (epa_max_iterations=255, epa_tolerance=1e-10) "
          f"failed (returned -DBL_MAX) on {fails}, differed from elcaps by > 1e-6 m on {off} "
          f"(largest difference {worst:.1e} m)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pairs", type=int, default=20000, help="near-contact pairs per kind")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--coal", action="store_true", help="also compare coal with exact references")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    rows = []
    stats = []
    for kind in ("capsule", "elliptical_capsule", "sphere", "ellipsoid"):
        ka, kb, pa, pb = _pairs(kind, args.pairs, rng)
        n = len(pa)
        if kb >= 2:
            its = np.empty(n, dtype=np.int64)
            nv = np.empty(n, dtype=np.int64)
            _gjk_epa_stats(True, pa, False, pb, its, nv)
            sep = np.flatnonzero(nv == 0)
            pen = np.flatnonzero(nv > 0)
            tmp = np.empty(n)
            t_sep = _time(_exact_subset, ka, pa, kb, pb, sep, tmp) / max(len(sep), 1)
            t_pen = _time(_exact_subset, ka, pa, kb, pb, pen, tmp) / max(len(pen), 1)
            stats.append((f"capsule-{kind}", its.mean(), its.max(), nv[pen].mean(), nv[pen].max(),
                          1e9 * t_sep, 1e9 * t_pen))
        exact = np.empty(n)
        paper = np.empty(n)
        col = np.empty(n, dtype=np.bool_)
        t_exact = _time(_exact_all, ka, pa, kb, pb, exact) / n
        t_paper = _time(_paper_all, ka, pa, kb, pb, col, paper) / n
        ov = np.empty(n, dtype=np.bool_)
        t_overlap = _time(_overlap_all, ka, pa, kb, pb, ov) / n
        assert not np.any((ov != (exact < 0)) & (np.abs(exact) > 1e-9))
        truth = exact < 0
        fn = col.__invert__() & truth
        fp = col & ~truth
        rows.append({
            "pair": f"capsule-{kind}", "pairs": n, "colliding": int(truth.sum()),
            "disagree_pct": 100.0 * float((fn | fp).mean()), "false_neg": int(fn.sum()), "false_pos": int(fp.sum()),
            "deepest_missed_mm": 1e3 * float(-exact[fn].min()) if fn.any() else 0.0,
            "max_dist_err_mm": 1e3 * float(np.abs(paper - exact).max()),
            "ns_exact": 1e9 * t_exact, "ns_paper": 1e9 * t_paper, "ns_overlap": 1e9 * t_overlap,
        })
    head = ("pair", "pairs", "colliding", "disagree %", "false neg", "false pos", "deepest missed mm",
            "max abs(d_paper - d) mm", "exact distance ns/pair", "exact decision ns/pair", "paper ns/pair",
            "paper / exact distance time", "paper / exact decision time")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        print(f"| {r['pair']} | {r['pairs']} | {r['colliding']} | {r['disagree_pct']:.2f} | {r['false_neg']} | "
              f"{r['false_pos']} | {r['deepest_missed_mm']:.2f} | {r['max_dist_err_mm']:.2f} | "
              f"{r['ns_exact']:.0f} | {r['ns_overlap']:.0f} | {r['ns_paper']:.0f} | "
              f"{r['ns_paper'] / r['ns_exact']:.2f} | {r['ns_paper'] / r['ns_overlap']:.2f} |")
    print("\n| pair (exact method) | GJK iterations mean | max | EPA vertices mean | max "
          "| ns/pair, cores separated (GJK) | ns/pair, cores intersecting (GJK+EPA) |")
    print("|---|---|---|---|---|---|---|")
    for name, im, ix, vm, vx, ts, tp in stats:
        print(f"| {name} | {im:.1f} | {ix} | {vm:.0f} | {vx} | {ts:.0f} | {tp:.0f} |")
    if args.coal:
        _coal_report(rng, 300)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
