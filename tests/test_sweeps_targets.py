"""Issue 14's targets checked on a sweep summary: the right subsets, both modes side by side."""

import json

from app.sweeps.report import markdown, report
from app.sweeps.stats import summarize
from app.sweeps.targets import check_targets


def _row(family, planner, seed, *, moving=0, ratio=0.0, collided=False, stuck=False, ok=True):
    return {
        "key": f"{family}.{seed}.{planner}.step",
        "family": family,
        "planner": planner,
        "model": "step",
        "moving": moving,
        "max_speed_ratio_top": ratio,
        "collisions": int(collided),
        "success": ok and not collided,
        "reached_end": ok,
        "stuck": stuck,
        "blocked": False,
        "falls": 0,
        "min_clearance_m": 0.1,
        "route_exists": True,
        "route_check": "static",
        "infeasible_steps": 0,
        "solve_p99_ms": 1.0,
        "error": None,
    }


def _by_target(checks):
    return {(c["family"], c["target"]): (c["value"], c["paper"], c["ok"]) for c in checks}


def test_static_and_moving_families_are_checked_on_their_subsets():
    rows = [_row("s", "horizon", i) for i in range(20)]
    rows += [_row("s", "paper", i, stuck=i < 2, ok=i >= 2) for i in range(20)]
    rows.append(_row("s", "horizon", 99, stuck=True, ok=False))  # one stuck run: not met
    # movers: 4 slow (none collide), 4 fast (1 of 4 collide; paper: 2 of 4)
    for p, hits in (("horizon", {5}), ("paper", {5, 6})):
        rows += [_row("m", p, i, moving=1, ratio=0.5) for i in range(4)]
        rows += [_row("m", p, i, moving=1, ratio=1.0, collided=i in hits) for i in range(4, 8)]
    got = _by_target(check_targets(summarize(rows)))
    assert got[("s", "static: collision rate = 0")] == (0.0, 0.0, True)
    assert got[("s", "static: stuck rate = 0")] == (1 / 21, 0.1, False)
    assert got[("s", "success where a route exists >= 95%")] == (20 / 21, 0.9, True)
    assert got[("m", "movers <= 0.8x top speed: collision rate = 0")] == (0.0, 0.0, True)
    assert got[("m", "movers > 0.8x top speed: collision rate < paper mode's")] == (
        0.25,
        0.5,
        True,
    )
    assert got[("m", "falls = 0")] == (0, 0, True)
    assert ("m", "static: collision rate = 0") not in got  # no static scene in m


def test_targets_need_both_modes_and_go_into_the_report(tmp_path):
    only = [_row("s", "horizon", i) for i in range(3)]
    assert check_targets(summarize(only)) == []
    rows = only + [_row("s", "paper", i) for i in range(3)]

    (tmp_path / "rows.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    doc = report(tmp_path, plot=False)
    assert [c["ok"] for c in doc["targets"]] == [True] * 4
    assert "## Issue 14's targets (horizon planner)" in markdown(doc["table"], doc["planners"])
