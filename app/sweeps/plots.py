"""The sweep report's plots: collision rate against the fastest obstacle's speed, success rate
against clutter density, and the histogram of each run's minimum clearance.

One line (or histogram) per (family, planner setting, model); error bars are 95 % Wilson
intervals (:func:`app.sweeps.report.wilson`).
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import numpy as np

from app.sweeps.stats import SPLIT, groups, wilson


def _binned(
    rows: list[dict[str, Any]], field: str, edges: np.ndarray, outcome: str
) -> tuple[list[float], list[float], list[list[float]], list[int]]:
    """Per bin ``[edges[i], edges[i+1])``: centre, rate of ``outcome``, Wilson errors, n."""
    xs, ys, err, ns = [], [], [[], []], []
    values = np.array([r[field] for r in rows], dtype=float)
    hits = np.array([bool(r[outcome]) for r in rows])
    for lo, hi in itertools.pairwise(edges):
        inside = (values >= lo) & (values < hi)
        n = int(inside.sum())
        if n == 0:
            continue
        k = int(hits[inside].sum())
        lo_ci, hi_ci = wilson(k, n)
        xs.append(float(values[inside].mean()))
        ys.append(k / n)
        err[0].append(k / n - lo_ci)
        err[1].append(hi_ci - k / n)
        ns.append(n)
    return xs, ys, err, ns


def plots(rows: list[dict[str, Any]], out: Path) -> list[Path]:
    """collision_vs_speed.png (against the fastest obstacle / the robot's top speed, a dashed
    line at the split; rows from before ``max_speed_ratio_top``: / its walking speed),
    success_vs_density.png, clearance_hist.png; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.get("error") is None]
    by = groups(ok)
    written = []
    top = all(r.get("max_speed_ratio_top") is not None for r in ok)
    specs = [
        (
            "collision_vs_speed.png",
            "max_speed_ratio_top" if top else "max_speed_ratio",
            "collisions",
            "collision rate",
            "fastest obstacle speed / robot top speed [-]"
            if top
            else "fastest obstacle speed / robot walking speed [-]",
            0.1 if top else 0.2,
        ),
        (
            "success_vs_density.png",
            "density_per_m",
            "success",
            "success rate",
            "clutter density [obstacles per m of path]",
            0.25,
        ),
    ]
    for name, field, outcome, ylabel, xlabel, width in specs:
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        top = max((r[field] or 0.0 for r in ok), default=0.0)
        # A bin of its own for exactly 0 (static scenes, or no obstacle), then even bins.
        edges = np.concatenate(([0.0, 1e-9], np.arange(width, top + width + 1e-9, width)))
        for (family, planner, model), rs in by.items():
            xs, ys, err, _ = _binned(rs, field, edges, outcome)
            label = f"{family} / {planner} / {model}"
            ax.errorbar(xs, ys, yerr=err, marker="o", capsize=3, label=label)
        if field == "max_speed_ratio_top":
            ax.axvline(SPLIT, color="k", lw=0.8, ls="--")  # issue 14's split
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        written.append(out / name)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for (family, planner, model), rs in by.items():
        clear = [r["min_clearance_m"] for r in rs if r["min_clearance_m"] is not None]
        if clear:
            ax.hist(clear, bins=40, histtype="step", label=f"{family} / {planner} / {model}")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("whole-run minimum clearance to an uninflated obstacle [m] (< 0: collision)")
    ax.set_ylabel("runs")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "clearance_hist.png", dpi=110)
    plt.close(fig)
    written.append(out / "clearance_hist.png")
    return written
