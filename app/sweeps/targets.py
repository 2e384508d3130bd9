"""Issue 14's targets for the receding-horizon planner, checked against a sweep's summary.

For each (family, model) that ran both the new planner (setting ``horizon``) and the paper mode
(``paper``), from :func:`app.sweeps.stats.summarize`'s entries:

- static scenes (subset ``static``): 0 collisions and 0 stuck runs;
- movers no faster than 0.8x the robot's top speed (``slow``): 0 collisions;
- faster movers (``fast``): a collision rate lower than the paper mode's (reported either way);
- every scene (``all``): success >= 95 % where a route exists, and 0 falls.

A target whose subset has no runs is left out. Each check is ``{family, model, target, value,
paper, ok}`` (``value``: the horizon planner's figure, ``paper``: the paper mode's, for the
side-by-side reading; a rate is a fraction).
"""

from __future__ import annotations

from typing import Any

NEW, OLD = "horizon", "paper"
SUCCESS_ROUTE = 0.95
"""issue 14: success (reached the end) where a route exists"""


def _rate(entry: dict[str, Any] | None, name: str) -> float | None:
    return None if entry is None else entry.get(f"{name}_rate")


def _subsets(by: dict[tuple[str, str], dict[str, Any]], planner: str) -> dict[str, Any]:
    """``planner``'s entries by subset; a family without movers has only ``all`` (the
    summary splits only groups with movers), which is then its ``static`` entry too."""
    out = {s: by.get((planner, s)) for s in ("all", "static", "slow", "fast")}
    if not any((planner, s) in by for s in ("static", "slow", "fast", "moving")):
        out["static"] = out["all"]
    return out


def _checks(by: dict[tuple[str, str], dict[str, Any]]) -> list[tuple[str, Any, Any, bool]]:
    """``(target, value, paper, ok)`` for one (family, model); ``by`` maps (planner, subset)
    to its entry."""
    out = []
    new, old = _subsets(by, NEW), _subsets(by, OLD)
    if new["static"] and new["static"]["runs"]:
        for name in ("collision", "stuck"):
            v = _rate(new["static"], name)
            out.append((f"static: {name} rate = 0", v, _rate(old["static"], name), v == 0))
    if new["slow"] and new["slow"]["runs"]:
        v = _rate(new["slow"], "collision")
        out.append(
            (
                "movers <= 0.8x top speed: collision rate = 0",
                v,
                _rate(old["slow"], "collision"),
                v == 0,
            )
        )
    if new["fast"] and new["fast"]["runs"]:
        v, p = _rate(new["fast"], "collision"), _rate(old["fast"], "collision")
        ok = v is not None and p is not None and (v < p or v == p == 0)
        out.append(("movers > 0.8x top speed: collision rate < paper mode's", v, p, ok))
    if new["all"] and new["all"]["runs"]:
        v = _rate(new["all"], "success_route")
        p = _rate(old["all"], "success_route")
        ok = v is not None and v >= SUCCESS_ROUTE
        out.append((f"success where a route exists >= {SUCCESS_ROUTE:.0%}", v, p, ok))
        fell = new["all"]["fell"]
        out.append(("falls = 0", fell, old["all"]["fell"] if old["all"] else None, fell == 0))
    return out


def check_targets(table: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The target checks of every (family, model) in ``table`` that has runs of both the
    ``horizon`` and ``paper`` settings (none otherwise)."""
    groups: dict[tuple[str, str], dict[tuple[str, str], dict[str, Any]]] = {}
    for t in table:
        groups.setdefault((t["family"], t["model"]), {})[(t["planner"], t["subset"])] = t
    out = []
    for (family, model), by in groups.items():
        if not any(k[0] == NEW for k in by) or not any(k[0] == OLD for k in by):
            continue
        for target, value, paper, ok in _checks(by):
            out.append(
                {
                    "family": family,
                    "model": model,
                    "target": target,
                    "value": value,
                    "paper": paper,
                    "ok": bool(ok),
                }
            )
    return out


def _cell(v: Any) -> str:
    if v is None:
        return "-"
    return f"{v:.1%}" if isinstance(v, float) else str(v)


def format_targets(checks: list[dict[str, Any]]) -> str:
    """The checks as a Markdown table (empty string when there are none)."""
    if not checks:
        return ""
    lines = [
        f"| family | model | target | {NEW} | {OLD} | met |",
        "|---|---|---|---|---|---|",
    ]
    for c in checks:
        lines.append(
            f"| {c['family']} | {c['model']} | {c['target']} | {_cell(c['value'])} "
            f"| {_cell(c['paper'])} | {'yes' if c['ok'] else 'NO'} |"
        )
    return "\n".join(lines) + "\n"
