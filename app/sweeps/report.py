"""The safety tables of a sweep folder (Markdown and JSON) and its plots.

:func:`report` reads ``rows.jsonl``, reduces it with :func:`app.sweeps.stats.summarize` (per
family, model, planner setting and scene subset: rates with 95 % Wilson intervals) and writes
``report.json``, ``report.md`` (two tables) and the plots (:mod:`app.sweeps.plots`):

- :func:`format_comparison`, the README's table: one line per (family, model, scenes), the
  planner settings side by side in each column (collision, stuck, blocked, success where a
  route exists, falls, smallest whole-body clearance), in the order the settings first appear
  in the rows (the sweep file's order);
- :func:`format_table`, every entry on its own line with all its rates and intervals;
- issue 14's targets for the horizon planner, met or not (:mod:`app.sweeps.targets`; also
  ``report.json``'s ``targets``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from app.sweeps.runner import read_rows
from app.sweeps.stats import SPLIT, summarize
from app.sweeps.targets import check_targets, format_targets
from controllers.errors import StepsafeError

SCENES = {
    "all": "all",
    "static": "static",
    "slow": f"movers <= {SPLIT}x top speed",
    "fast": f"movers > {SPLIT}x top speed",
    "moving": "movers",
}
"""how a subset (:func:`app.sweeps.stats.subset`) is labelled in the tables"""


def _f(value: float | None, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def rate_cell(t: dict[str, Any], name: str) -> str:
    """``"12.5% [9.1, 16.9]"``: entry ``t``'s ``name`` rate and its 95 % interval [%]."""
    rate = t[f"{name}_rate"]
    if rate is None:
        return "-"
    lo, hi = t[f"{name}_ci"]
    return f"{rate:.1%} [{100 * lo:.1f}, {100 * hi:.1f}]"


def format_table(table: list[dict[str, Any]]) -> str:
    """Every entry of the summary as a Markdown line (rates with 95 % Wilson intervals)."""
    head = (
        "| family | model | scenes | planner | runs | success [95 % CI] | success where a route "
        "exists [95 % CI] | collision [95 % CI] | stuck [95 % CI] | blocked [95 % CI] | fell "
        "| min clearance [m] | route yes / no / ? | errors |"
    )
    lines = [head, "|" + "---|" * 14]
    for t in table:
        route = f"{t['route_yes']} / {t['route_no']} / {t['route_unknown']}"
        lines.append(
            f"| {t['family']} | {t['model']} | {SCENES[t['subset']]} | {t['planner']} "
            f"| {t['runs']} | {rate_cell(t, 'success')} | {rate_cell(t, 'success_route')} "
            f"| {rate_cell(t, 'collision')} | {rate_cell(t, 'stuck')} "
            f"| {rate_cell(t, 'blocked')} | {t['fell']} | {_f(t['min_clearance_m'], '.3f')} "
            f"| {route} | {t['errors']} |"
        )
    return "\n".join(lines) + "\n"


_COMPARED = (
    ("collision [95 % CI]", lambda t: rate_cell(t, "collision")),
    ("stuck [95 % CI]", lambda t: rate_cell(t, "stuck")),
    ("blocked [95 % CI]", lambda t: rate_cell(t, "blocked")),
    ("success where a route exists [95 % CI]", lambda t: rate_cell(t, "success_route")),
    ("fell", lambda t: str(t["fell"])),
    ("min clearance [m]", lambda t: _f(t["min_clearance_m"], ".3f")),
)


def format_comparison(table: list[dict[str, Any]], planners: list[str] | None = None) -> str:
    """The README's table: per (family, model, scenes) one line, each column holding the
    planner settings side by side (``planners`` in that order; default: as they first appear
    in ``table``). A setting without runs in a line shows ``-``."""
    order = planners or list(dict.fromkeys(t["planner"] for t in table))
    lines_by: dict[tuple[str, str, str], dict[str, dict[str, Any]]] = {}
    for t in table:
        lines_by.setdefault((t["family"], t["model"], t["subset"]), {})[t["planner"]] = t
    cols = [f"{name}: {p}" for name, _ in _COMPARED for p in order]
    lines = [
        "| family | model | scenes | runs | " + " | ".join(cols) + " |",
        "|" + "---|" * (4 + len(cols)),
    ]
    for (family, model, sub), by in lines_by.items():
        runs = sorted({t["runs"] for t in by.values()})
        cells = [cell(by[p]) if p in by else "-" for _, cell in _COMPARED for p in order]
        lines.append(
            f"| {family} | {model} | {SCENES[sub]} | {' / '.join(map(str, runs))} | "
            + " | ".join(cells)
            + " |"
        )
    return "\n".join(lines) + "\n"


def planner_order(rows: list[dict[str, Any]]) -> list[str]:
    """Planner settings in the order they first appear in ``rows``."""
    return list(dict.fromkeys(r["planner"] for r in rows))


def markdown(table: list[dict[str, Any]], planners: list[str]) -> str:
    """report.md: the comparison table, issue 14's targets (when both ``horizon`` and
    ``paper`` ran: :mod:`app.sweeps.targets`), then every entry."""
    targets = format_targets(check_targets(table))
    return (
        "## Planner settings side by side\n\n"
        + format_comparison(table, planners)
        + (f"\n## Issue 14's targets (horizon planner)\n\n{targets}" if targets else "")
        + "\n## Every entry\n\n"
        + format_table(table)
    )


def report(out: Path, *, plot: bool = True) -> dict[str, Any]:
    """Read ``out/rows.jsonl``; write report.json, report.md and the plots; return the report."""
    if not out.is_dir():
        raise StepsafeError(f"{out}: no such folder")
    rows = read_rows(out)
    if not rows:
        raise StepsafeError(f"{out}: holds no rows (run `stepsafe sweep run ... --out {out}`)")
    table = summarize(rows)
    planners = planner_order(rows)
    doc = {
        "format": "stepsafe-sweep-report/2",
        "rows": len(rows),
        "planners": planners,
        "split_speed_ratio_top": SPLIT,
        "table": table,
        "targets": check_targets(table),
    }
    doc["errors"] = [
        {"key": r["key"], "error": r["error"]} for r in rows if r.get("error") is not None
    ][:50]
    (out / "report.json").write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n")
    (out / "report.md").write_text(markdown(table, planners))
    if plot:
        from app.sweeps.plots import plots

        doc["plots"] = [p.name for p in plots(rows, out)]
    return doc
