"""The sweep report's numbers: rows grouped, rates with Wilson intervals, clearance percentiles.

Rows are grouped by (family, model, planner setting), whatever the settings are called (the
shipped sweeps compare ``paper`` and ``horizon``; any ``[[planners]]`` names work the same).
Rates are over the runs that finished without an exception (``runs``); exceptions are counted
apart (``errors``). A run *collided* when any touchdown (MuJoCo: any tick) had a robot point
inside an uninflated obstacle; it *succeeded* when it reached the path's end with no collision
and no fall; *stuck* and *blocked* are :mod:`app.sweeps.outcome`'s. Success *where a route
exists* is over the runs whose ``route_exists`` is True (:mod:`app.sweeps.route`; for scenes
with movers the check is a snapshot at t = 0). Rates carry a 95 % Wilson score interval
(:func:`wilson`), which stays inside [0, 1] and is honest at 0 or n events.

Scenes are split by their obstacles (:func:`subset`): ``static`` (no mover), ``slow`` (the
fastest mover at most :data:`SPLIT` = 0.8 times the robot's top speed, issue 14's "no faster
than 0.8x the robot's top speed": 0 collisions expected there) and ``fast``. Each group has an
``all`` entry, and one per subset when it has movers.
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Any

import numpy as np

Z95 = 1.959963984540054
"""two-sided 95 % standard normal quantile"""
SPLIT = 0.8
"""the fastest obstacle / robot top speed ratio at which moving scenes are split (issue 14)"""
SUBSETS = ("all", "static", "slow", "fast", "moving")
"""subset labels, in table order (``moving``: rows written before ``max_speed_ratio_top``)"""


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


def subset(row: dict[str, Any]) -> str:
    """``static``, ``slow`` (fastest mover <= SPLIT x top speed), ``fast`` or ``moving`` (a
    row without ``max_speed_ratio_top``)."""
    if not row.get("moving"):
        return "static"
    ratio = row.get("max_speed_ratio_top")
    if ratio is None:
        return "moving"
    return "slow" if ratio <= SPLIT else "fast"


def groups(rows: list[dict[str, Any]]) -> dict[tuple[str, str, str], list[dict[str, Any]]]:
    """Rows by ``(family, planner, model)``, sorted."""
    out: dict[tuple[str, str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        out[(r["family"], r["planner"], r["model"])].append(r)
    return dict(sorted(out.items()))


def _pct(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def _rate(count: str, name: str, hits: list[bool]) -> dict[str, Any]:
    """The ``count`` of hits, ``name_rate`` and its Wilson interval ``name_ci`` over ``hits``
    (the rate is None when there are none)."""
    k, n = sum(hits), len(hits)
    return {count: k, f"{name}_rate": k / n if n else None, f"{name}_ci": list(wilson(k, n))}


def _has(rows: list[dict[str, Any]], field: str) -> list[dict[str, Any]]:
    return [r for r in rows if r.get(field) is not None]


def entry(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The numbers of one group of rows (errors included; rates over the others). Rows from
    before a field existed are left out of that field's rate (its ``*_rate`` is then None)."""
    ok = [r for r in rows if r.get("error") is None]
    route = [r.get("route_exists") for r in ok]
    with_route = [r for r in ok if r.get("route_exists") is True]
    clear = [r["min_clearance_m"] for r in _has(ok, "min_clearance_m")]
    p99 = [r["solve_p99_ms"] for r in _has(ok, "solve_p99_ms")]
    out: dict[str, Any] = {"runs": len(ok), "errors": len(rows) - len(ok)}
    out |= _rate("succeeded", "success", [bool(r["success"]) for r in ok])
    out |= _rate("collided", "collision", [bool(r["collisions"]) for r in ok])
    out |= _rate("stuck", "stuck", [bool(r["stuck"]) for r in ok])
    out |= _rate("blocked", "blocked", [bool(r["blocked"]) for r in _has(ok, "blocked")])
    out |= _rate("route_succeeded", "success_route", [bool(r["success"]) for r in with_route])
    out |= {
        "route_yes": route.count(True),
        "route_no": route.count(False),
        "route_unknown": len(_has(ok, "route_check")) - route.count(True) - route.count(False),
        # A success where the check found no route would mean the check is too strict.
        "route_no_succeeded": sum(bool(r["success"]) for r in ok if r.get("route_exists") is False),
        "unavoidable_runs": sum(bool(r.get("unavoidable_steps")) for r in ok),
        "fell": sum(bool(r["falls"]) for r in ok),
        "falls": sum(int(r["falls"]) for r in ok),
        "reached_end_rate": sum(bool(r["reached_end"]) for r in ok) / len(ok) if ok else None,
        "min_clearance_m": min(clear) if clear else None,
        "clearance_p1_m": _pct(clear, 1),
        "clearance_p5_m": _pct(clear, 5),
        "clearance_p50_m": _pct(clear, 50),
        "infeasible_steps_mean": float(np.mean([r["infeasible_steps"] for r in ok]))
        if ok
        else None,
        "solve_p99_ms_median": _pct(p99, 50),
    }
    ratios = [r["max_speed_ratio_top"] for r in _has(ok, "max_speed_ratio_top")]
    out["max_speed_ratio_top_range"] = [min(ratios), max(ratios)] if ratios else None
    return out


def summarize(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One entry per (family, planner, model, subset): ``all``, then, when the group has
    movers, one per subset present (:func:`subset`), in :data:`SUBSETS` order."""
    table = []
    for (family, planner, model), rs in groups(rows).items():
        parts: dict[str, list[dict[str, Any]]] = defaultdict(list)
        for r in rs:
            parts[subset(r)].append(r)
        names = ["all"]
        if any(r.get("moving") for r in rs):
            names += [s for s in SUBSETS if s in parts]
        for name in names:
            part = rs if name == "all" else parts[name]
            head = {"family": family, "planner": planner, "model": model, "subset": name}
            table.append(head | entry(part))
    return table
