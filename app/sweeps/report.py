"""The safety table of a sweep folder: rates with Wilson intervals, clearance percentiles, plots.

Rows are grouped by (family, planner setting, model). Rates are over the runs that finished
without an exception (``runs``); exceptions are counted apart (``errors``). A run *collided*
when any touchdown (MuJoCo: any tick) had a robot point inside an uninflated obstacle; it
*succeeded* when it reached the path's end with no collision and no fall. Collision and success
rates carry a 95 % Wilson score interval (:func:`wilson`), which stays inside [0, 1] and is
honest at 0 or n events, unlike the normal approximation.
"""

from __future__ import annotations

import itertools
import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from app.sweeps.runner import read_rows
from controllers.errors import StepsafeError

Z95 = 1.959963984540054
"""two-sided 95 % standard normal quantile"""


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval ``(low, high)`` for ``k`` events in ``n`` trials (``(0, 1)`` when
    ``n = 0``): ``(p + z^2/2n -/+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)``, ``p = k/n``."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # At k = 0 (k = n) the low (high) end is exactly 0 (1); rounding would leave 1e-17.
    return (0.0 if k == 0 else centre - half, 1.0 if k == n else centre + half)


def _key(row: dict[str, Any]) -> tuple[str, str, str]:
    return (row["family"], row["planner"], row["model"])


def groups(rows: list[dict[str, Any]]) -> dict[tuple[str, str, str], list[dict[str, Any]]]:
    out: dict[tuple[str, str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        out[_key(r)].append(r)
    return dict(sorted(out.items()))


def _pct(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def summarize(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One entry per (family, planner, model): counts, rates, intervals, percentiles."""
    table = []
    for (family, planner, model), rs in groups(rows).items():
        ok = [r for r in rs if r.get("error") is None]
        n = len(ok)
        collided = sum(bool(r["collisions"]) for r in ok)
        success = sum(bool(r["success"]) for r in ok)
        clear = [r["min_clearance_m"] for r in ok if r["min_clearance_m"] is not None]
        p99 = [r["solve_p99_ms"] for r in ok if r["solve_p99_ms"] is not None]
        table.append(
            {
                "family": family,
                "planner": planner,
                "model": model,
                "runs": n,
                "errors": len(rs) - n,
                "success_rate": success / n if n else None,
                "success_ci": list(wilson(success, n)),
                "collision_rate": collided / n if n else None,
                "collision_ci": list(wilson(collided, n)),
                "collided": collided,
                "stuck_rate": sum(bool(r["stuck"]) for r in ok) / n if n else None,
                "fell": sum(bool(r["falls"]) for r in ok),
                "reached_end_rate": sum(bool(r["reached_end"]) for r in ok) / n if n else None,
                "clearance_p1_m": _pct(clear, 1),
                "clearance_p5_m": _pct(clear, 5),
                "clearance_p50_m": _pct(clear, 50),
                "infeasible_steps_mean": float(np.mean([r["infeasible_steps"] for r in ok]))
                if ok
                else None,
                "solve_p99_ms_median": _pct(p99, 50),
            }
        )
    return table


def _f(value: float | None, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def format_table(table: list[dict[str, Any]]) -> str:
    """The safety table as Markdown (printed, written to report.md, pasted into README)."""
    head = (
        "| family | planner | model | runs | success | collision rate [95 % CI] | stuck | fell "
        "| clearance p1 / p5 / p50 [m] | errors |"
    )
    lines = [head, "|" + "---|" * 10]
    for t in table:
        lo, hi = t["collision_ci"]
        clear = " / ".join(_f(t[f"clearance_{q}_m"], ".3f") for q in ("p1", "p5", "p50"))
        lines.append(
            f"| {t['family']} | {t['planner']} | {t['model']} | {t['runs']} "
            f"| {_f(t['success_rate'], '.1%')} "
            f"| {_f(t['collision_rate'], '.1%')} [{lo:.1%}, {hi:.1%}] "
            f"| {_f(t['stuck_rate'], '.1%')} | {t['fell']} | {clear} | {t['errors']} |"
        )
    return "\n".join(lines) + "\n"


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
    """collision_vs_speed.png, success_vs_density.png, clearance_hist.png (one line or
    histogram per family/planner/model; error bars are 95 % Wilson intervals)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.get("error") is None]
    by = groups(ok)
    written = []
    specs = [
        (
            "collision_vs_speed.png",
            "max_speed_ratio",
            "collisions",
            "collision rate",
            "fastest obstacle speed / robot walking speed [-]",
            0.2,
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


def report(out: Path, *, plot: bool = True) -> dict[str, Any]:
    """Read ``out/rows.jsonl``; write report.json, report.md and the plots; return the report."""
    if not out.is_dir():
        raise StepsafeError(f"{out}: no such folder")
    rows = read_rows(out)
    if not rows:
        raise StepsafeError(f"{out}: holds no rows (run `stepsafe sweep run ... --out {out}`)")
    table = summarize(rows)
    doc = {"format": "stepsafe-sweep-report/1", "rows": len(rows), "table": table}
    doc["errors"] = [
        {"key": r["key"], "error": r["error"]} for r in rows if r.get("error") is not None
    ][:50]
    (out / "report.json").write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n")
    (out / "report.md").write_text(format_table(table))
    if plot:
        doc["plots"] = [p.name for p in plots(rows, out)]
    return doc
