"""The validation report on disk: JSON, Markdown, a histogram of distance gaps and a chart of
false positives per pair (PNG, matplotlib's Agg backend). Every file is written atomically
(a temporary file in the same folder renamed into place), so no half-written file is left.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_write, atomic_write_text, to_jsonable
from .validate import ValidationResult

#: Pairs shown in the false-positive chart and table (the ones with the most false positives).
TOP_PAIRS = 25


def _fmt(v: Any, unit: float = 1.0, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "–"
    return f"{v * unit:.{digits}f}"


def _figure():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def gap_histogram(result: ValidationResult, path: Path) -> Path:
    """Histogram of ``shape − hull`` distance gaps (mm) of every fit, written to ``path`` (PNG)."""
    plt = _figure()
    fig, ax = plt.subplots(figsize=(7, 4))
    gaps = {name: f.hull_gaps * 1e3 for name, f in result.fits.items() if len(f.hull_gaps)}
    if gaps:
        lo = min(g.min() for g in gaps.values())
        bins = np.linspace(min(lo, -1e-3), 0.0, 60)
        for name, g in gaps.items():
            ax.hist(g, bins=bins, alpha=0.55, label=f"{name} (median {np.median(g):.1f} mm)")
        ax.legend()
    else:
        ax.text(0.5, 0.5, "no distance samples", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("shape distance − hull distance (mm), ≤ 0 when the shapes enclose the meshes")
    ax.set_ylabel("(configuration, pair) samples")
    ax.set_title(f"{result.robot}: distance gap over {result.distance_samples} configurations")
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    plt.close(fig)
    return path


def _top_pairs(result: ValidationResult, k: int = TOP_PAIRS) -> list[int]:
    fp = np.sum([f.counts[:, 1] for f in result.fits.values()], axis=0) if result.fits else np.zeros(0)
    order = [int(i) for i in np.argsort(-fp, kind="stable") if fp[i] > 0]
    return order[:k]


def false_positive_chart(result: ValidationResult, path: Path, k: int = TOP_PAIRS) -> Path:
    """Bar chart of false positives per pair (the ``k`` pairs with the most), each fit side by side."""
    plt = _figure()
    top = _top_pairs(result, k)
    fig, ax = plt.subplots(figsize=(8, 0.3 * max(len(top), 4) + 1.5))
    names = list(result.fits)
    if top:
        y = np.arange(len(top))
        h = 0.8 / len(names)
        for j, name in enumerate(names):
            ax.barh(y + j * h, result.fits[name].counts[top, 1] / result.samples * 100, height=h, label=name)
        ax.set_yticks(y + 0.4 - h / 2)
        ax.set_yticklabels([" – ".join(result.pairs[i]) for i in top], fontsize=7)
        ax.invert_yaxis()
        ax.legend()
    else:
        ax.text(0.5, 0.5, "no false positive", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel(f"false positives (% of {result.samples} configurations)")
    ax.set_title(f"{result.robot}: pairs with the most false positives")
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    plt.close(fig)
    return path


def free_rejection_section(result: ValidationResult) -> list[str]:
    """Markdown lines: free rejection of every fit and the pairs responsible (the report leads with it)."""
    lines = ["## Free rejection", "",
             "Among the configurations free on the meshes (active pairs), the fraction the shapes call colliding"
             " (alone, and with the exact tier when it was measured).", "",
             "| fit | checker | free on the meshes | called colliding | free rejection | "
             "pairs responsible (jointly / alone) |",
             "|---|---|---|---|---|---|"]

    def responsible(rows) -> str:
        return ", ".join(f"{r['pair'][0]} – {r['pair'][1]} ({r['jointly']} / {r['alone']})" for r in rows[:5]) or "–"

    for name, f in result.fits.items():
        lines.append(f"| {name} | shapes alone | {f.free_configs} | {f.free_rejected} | "
                     f"{_fmt(f.free_rejection, 100, 1)}% | {responsible(f.free_rejection_pairs)} |")
        if f.exact is not None:
            lines.append(f"| {name} | shapes + exact tier ({f.exact}) | {f.free_configs} | {f.exact_free_rejected} | "
                         f"{_fmt(f.exact_free_rejection, 100, 1)}% | {responsible(f.exact_free_rejection_pairs)} |")
    lines += ["", "Jointly: free configurations the pair's shapes reject (other pairs may too); alone: the pair is "
              "the only one rejecting.", ""]
    return lines


def switched_off_section(result: ValidationResult) -> list[str]:
    """Markdown lines: collisions on the meshes of the pairs not in the active list (missed collisions)."""
    off = result.switched_off
    if off is None:
        return []
    missed, design = off.rows(False), off.rows(True)
    verdict = "accepted (`accept_disabled`)" if result.accept_disabled and off.rest_configs else (
        "**a failure**" if off.rest_configs else "none")
    lines = ["## Collisions missed through switched-off pairs", "",
             f"{len(off.pairs)} pairs are switched off (never checked). Coal on their meshes: a pair not in contact "
             f"by design collides in **{off.rest_configs}** of {off.samples} configurations ({verdict}).", ""]
    if missed:
        lines += ["| switched-off pair | configurations | rate |", "|---|---|---|"]
        lines += [f"| {r['pair'][0]} – {r['pair'][1]} | {r['collisions']} | {100 * r['rate']:.2f}% |" for r in missed]
        lines.append("")
        for name, f in result.fits.items():
            lines.append(f"{name}: the shapes call {f.switched_off_called_free} of these configurations free.")
        lines.append("")
    every = sum(r["every_sample"] for r in design)
    lines += [f"In contact by design (direct parent–child, rigid, at the robot's reference posture, or colliding "
              f"in ≥ 99.9 % of configurations; not a "
              f"failure): {len(design)} pairs collide, {every} of them in every configuration.", ""]
    return lines


def markdown(result: ValidationResult, gap_png: str, fp_png: str) -> str:
    """The Markdown report text (images referenced by relative file name)."""
    lines = [
        f"# Validation of {result.robot} against coal on the meshes",
        "",
        f"{result.samples} random configurations (seed {result.seed}), {len(result.pairs)} active pairs; "
        f"collisions compared on all configurations, distances against the meshes' convex hulls on "
        f"{result.distance_samples}" + (f" and against the meshes on {result.mesh_distance_samples}"
                                        if result.mesh_distance_samples else "") + ".",
        f"The meshes collide in {result.mesh_collision_rate * 100:.3f}% of (configuration, pair) samples.",
        "",
        *free_rejection_section(result),
        *switched_off_section(result),
        "## Per pair",
        "",
        "| fit | passed | false negatives | false positives | FP rate | true positives | enclosure | "
        "gap median (mm) | gap p95 (mm) | configs FP rate |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, f in result.fits.items():
        fd = f.to_dict()
        lines.append(
            f"| {name} | {'yes' if f.passed else '**no**'} | {f.false_negatives} | {f.false_positives} | "
            f"{f.false_positive_rate * 100:.3f}% | {f.true_positives} | {f.enclosure * 100:.4f}% | "
            f"{_fmt(f.gap_median, 1e3, 2)} | {_fmt(f.gap_p95, 1e3, 2)} | "
            f"{fd['configurations']['false_positive_rate'] * 100:.2f}% |")
    lines += ["", "FP rate: false positives / (false positives + true negatives) over (configuration, pair) "
              "samples. Gap: shape distance − hull distance where the hulls are apart (≤ 0 by enclosure).", ""]
    for name, f in result.fits.items():
        if len(f.mesh_gaps):
            lines.append(f"Against the meshes themselves ({result.mesh_distance_samples} configurations, "
                         f"{len(f.mesh_gaps)} samples), {name}: gap median {np.median(f.mesh_gaps) * 1e3:.2f} mm, "
                         f"p95 {np.percentile(f.mesh_gaps, 95) * 1e3:.2f} mm.")
    lines.append("")
    for name, f in result.fits.items():
        if not f.passed:
            lines.append(f"**{name} failed**: {f.false_negatives} false negatives, {f.missed_switched_off} "
                         f"configurations with a collision through a switched-off pair, {f.vertices_outside} vertices "
                         f"outside their shapes ({', '.join(f.links_outside) or 'none'}), "
                         f"{f.distance_violations} distances above the hull distance.")
    lines += ["", "## Distance gaps", "", f"![distance gaps]({gap_png})", "",
              "## False positives per pair", "", f"![false positives per pair]({fp_png})", ""]
    top = _top_pairs(result)
    if top:
        names = list(result.fits)
        lines.append("| pair | " + " | ".join(f"{n} FP" for n in names) + " | meshes collide |")
        lines.append("|---|" + "---|" * (len(names) + 1))
        first = result.fits[names[0]]
        for i in top:
            mesh = int(first.counts[i, 0] + first.counts[i, 2])
            lines.append(f"| {' – '.join(result.pairs[i])} | "
                         + " | ".join(str(int(result.fits[n].counts[i, 1])) for n in names) + f" | {mesh} |")
        lines.append("")
    t = result.seconds
    lines += ["## Time", "", ", ".join(f"{k} {v:.2f} s" for k, v in t.items()), ""]
    return "\n".join(lines)


def write_report(result: ValidationResult, directory: str | os.PathLike) -> dict[str, Path]:
    """Write ``validation.json``, ``validation.md``, ``gaps.png`` and ``false_positives.png`` into ``directory``.

    Returns the paths written, by kind (``json``, ``markdown``, ``gaps``, ``false_positives``).
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        "gaps": gap_histogram(result, out / "gaps.png"),
        "false_positives": false_positive_chart(result, out / "false_positives.png"),
    }
    document = json.dumps(to_jsonable(result.to_dict()), indent=1) + "\n"
    paths["json"] = atomic_write_text(out / "validation.json", document)
    paths["markdown"] = atomic_write_text(out / "validation.md", markdown(result, "gaps.png", "false_positives.png"))
    return paths


__all__ = ["false_positive_chart", "free_rejection_section", "gap_histogram", "markdown", "switched_off_section",
           "write_report"]
