"""The sweep rows issue 14 is measured with: stalls split into stuck and blocked, the
planner-independent route check, the top-speed split of the report, and sweep-file errors."""

import dataclasses
import math

import numpy as np
import pytest

from app.scenes.scene import Scene, dump_scene
from app.scenes.schema import SceneError
from app.sweeps.family import generate, loads_sweep
from app.sweeps.jobs import folder_jobs, run_job
from app.sweeps.outcome import stall_outcome, stalls
from app.sweeps.report import format_comparison
from app.sweeps.route import CELL, half_width, route_exists
from app.sweeps.stats import subset, summarize, wilson
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle
from controllers.navigation.paths import FunctionPath
from controllers.navigation.planner import PlannerConfig
from robot.gait_config import GaitConfig

R = half_width(FootstepMap())  # 0.165 m: the robot's half-width on the kinematic map
BAND = 2 * CELL * math.sqrt(2)  # gaps within this of 2 R may be "unknown"
LINE = np.column_stack((np.linspace(0.0, 5.0, 2001), np.zeros(2001)))


def _wall(x: float = 2.5, half: float = 5.0) -> Obstacle:
    return Obstacle(Ellipse((x, 0.0), (0.1, half), 0.0), name="wall")


def _gap(g: float, x: float = 2.5) -> list[Obstacle]:
    """Two posts whose tips leave a gap of ``g`` [m] about the path, reaching past the
    corridor on either side."""
    return [Obstacle(Ellipse((x, s * (g / 2 + 2.5)), (0.1, 2.5), 0.0)) for s in (1, -1)]


# --- stalls: stuck vs blocked -------------------------------------------------------------------


def test_stalls_are_the_maximal_windows_of_the_definition():
    rng = np.random.default_rng(3)
    for _ in range(200):
        progress = list(np.cumsum(rng.choice([0.0, 0.03, 0.12, -0.05], size=rng.integers(1, 30))))
        eps = 0.1
        best = np.maximum.accumulate(progress)
        # Brute force: for each j the earliest i whose best progress grew by less than eps.
        n = len(best)
        first = [min(i for i in range(j + 1) if best[j] - best[i] < eps) for j in range(n)]
        expected = [(i, max(j for j in range(n) if first[j] == i)) for i in sorted(set(first))]
        assert stalls(progress, eps) == expected


def _outcome(states, progress=None, reached=False):
    progress = [0.0] * len(states) if progress is None else progress
    return stall_outcome(progress, states, reached, eps=0.1, steps=10)


def test_a_stall_reported_as_blocked_is_blocked_not_stuck():
    moving = [0.0, 0.2, 0.4]  # three touchdowns of progress, then 20 in place
    held = moving + [0.4] * 20
    quiet = _outcome(["tracking"] * 23, held)
    assert (quiet["stuck"], quiet["blocked"], quiet["longest_stall_steps"]) == (True, False, 20)
    said = _outcome(["tracking"] * 3 + ["evading"] * 5 + ["blocked"] * 15, held)
    assert (said["stuck"], said["blocked"]) == (False, True)
    assert (said["evading_steps"], said["blocked_steps"], said["tracking_steps"]) == (5, 15, 3)
    # Blocked at fewer than half of the stall's 21 touchdowns: a stall without the report.
    few = _outcome(["tracking"] * 8 + ["blocked"] * 10 + ["evading"] * 5, held)
    assert (few["stuck"], few["blocked"]) == (True, False)
    # ... but a run that ended on a blocked report is blocked too (both then).
    ended = _outcome(["tracking"] * 13 + ["blocked"] * 10, held)
    assert (ended["stuck"], ended["blocked"]) == (True, True)
    # A short stall is neither, unless the run ended on a blocked report.
    short = [0.0, 0.2] + [0.2] * 5
    assert _outcome(["tracking"] * 6 + ["blocked"], short)["blocked"] is True
    assert _outcome(["tracking"] * 6 + ["blocked"], short, reached=True)["blocked"] is False
    assert _outcome(["tracking"] * 7, short)["stuck"] is False
    with pytest.raises(ValueError, match="3 progress values for 2 states"):
        stall_outcome([0.0] * 3, ["", ""], False, eps=0.1, steps=1)


def _scene(tmp_path, obstacles, steps=70, planner=None) -> dict:
    fmap = FootstepMap()
    start = Footstep(0.0, fmap.step_width / 2, 0.0, "left")
    scene = Scene(
        name="hand",
        description="hand-made",
        start=start,
        path=FunctionPath(kind="line", slope=0.0, x_end=3.0),
        obstacles=tuple(obstacles),
        planner=planner or PlannerConfig(),
        footstep_map=fmap,
        steps=steps,
    )
    (tmp_path / "hand.toml").write_text(dump_scene(scene))
    (job,) = folder_jobs(tmp_path)
    return run_job(dataclasses.replace(job, keep_trace=False))["row"]


def test_a_wall_across_the_path_is_stuck_in_paper_mode_and_blocked_in_horizon_mode(tmp_path):
    paper = _scene(tmp_path, [_wall(1.5)], planner=PlannerConfig(mode="paper"))
    assert paper["error"] is None
    assert (paper["route_exists"], paper["route_check"]) == (False, "static")
    assert (paper["reached_end"], paper["stuck"], paper["blocked"]) == (False, True, False)
    assert paper["blocked_steps"] == 0  # the paper mode reports no state but tracking
    # The horizon planner reports the wall: the same stall counts as blocked, not stuck.
    told = _scene(tmp_path, [_wall(1.5)])
    assert told["blocked_steps"] > told["longest_stall_steps"] / 2
    assert (told["stuck"], told["blocked"], told["success"]) == (False, True, False)


def test_a_gap_wider_than_the_robot_has_a_route(tmp_path):
    row = _scene(tmp_path, _gap(2 * R + BAND + 0.05, x=1.5), steps=20)
    assert row["route_exists"] is True
    moving = _scene(
        tmp_path, [Obstacle(Ellipse((1.5, 3.0), (0.2, 0.2), 0.0), ConstantVelocity((0.0, -0.2)))]
    )
    assert moving["route_check"] == "t0_snapshot"
    top = GaitConfig().limits.max_length / 0.45  # the walker's top speed [m/s]
    assert moving["max_speed_ratio_top"] == pytest.approx(0.2 / top, abs=1e-4)


# --- the route check ------------------------------------------------------------------------


def test_route_through_a_gap_against_the_gap_width():
    start = np.zeros(2)
    assert route_exists(LINE, [], start, R) is True
    assert route_exists(LINE, [_wall()], start, R) is False
    # Reaching 1.6 m either side of the path, the wall leaves a way round within the 2 m
    # corridor (today's planner takes it), none within 1.5 m.
    assert route_exists(LINE, [_wall(half=1.6)], start, R) is True
    assert route_exists(LINE, [_wall(half=1.6)], start, R, corridor=1.5) is False
    for g in np.arange(0.05, 0.8, 0.01):
        found = route_exists(LINE, _gap(g), start, R)
        # The disc passes exactly when g > 2 R: True and False are never wrong, and the grid
        # answers outside the band of about two cell diagonals around 2 R.
        if found is True:
            assert g > 2 * R
        if found is False:
            assert g <= 2 * R
        if abs(g - 2 * R) > BAND:
            assert found is not None, g


def test_route_answers_agree_across_cell_sizes():
    # A True (False) at one cell size is never contradicted by a False (True) at another: each
    # is certain. Random posts around a path.
    rng = np.random.default_rng(7)
    answers = []
    for _ in range(40):
        obs = [
            Obstacle(
                Ellipse(
                    (float(rng.uniform(0.5, 4.5)), float(rng.uniform(-1.0, 1.0))),
                    (float(rng.uniform(0.1, 0.6)), float(rng.uniform(0.1, 0.6))),
                    float(rng.uniform(0, math.pi)),
                )
            )
            for _ in range(int(rng.integers(4, 12)))
        ]
        cells = (0.04, 0.06, 0.08)
        got = {route_exists(LINE, obs, np.zeros(2), R, cell=c, corridor=0.8) for c in cells}
        assert not {True, False} <= got
        answers.append(got - {None})
    assert any(a == {True} for a in answers) and any(a == {False} for a in answers)


# --- the report's split -----------------------------------------------------------------------


def _row(planner, seed, ratio, collided, moving=1):
    return {
        "key": f"f.{seed}.{planner}",
        "family": "f",
        "planner": planner,
        "model": "step",
        "moving": moving,
        "max_speed_ratio_top": ratio,
        "collisions": int(collided),
        "success": not collided,
        "reached_end": True,
        "stuck": False,
        "blocked": False,
        "falls": 0,
        "min_clearance_m": -0.1 if collided else 0.2,
        "route_exists": True,
        "route_check": "t0_snapshot",
        "infeasible_steps": 0,
        "solve_p99_ms": 1.0,
        "error": None,
    }


def test_the_report_splits_moving_scenes_at_0_8_of_the_top_speed():
    assert subset(_row("p", 0, 0.8, False)) == "slow"
    assert subset(_row("p", 0, 0.8001, False)) == "fast"
    assert subset(_row("p", 0, 0.0, False, moving=0)) == "static"
    ratios = [0.3, 0.5, 0.8, 0.81, 1.0]
    rows = [_row("paper", i, r, r > 0.6) for i, r in enumerate(ratios)]
    rows += [_row("horizon", i, r, r > 0.9) for i, r in enumerate(ratios)]
    table = summarize(rows)
    by = {(t["planner"], t["subset"]): t for t in table}
    assert set(by) == {(p, s) for p in ("paper", "horizon") for s in ("all", "slow", "fast")}
    assert (by["paper", "slow"]["runs"], by["paper", "slow"]["collided"]) == (3, 1)
    assert (by["paper", "fast"]["runs"], by["paper", "fast"]["collided"]) == (2, 2)
    assert by["horizon", "fast"]["collided"] == 1
    assert by["paper", "all"]["collision_ci"] == pytest.approx(list(wilson(3, 5)))
    text = format_comparison(table, ["paper", "horizon"])
    lines = text.splitlines()
    assert lines[0].startswith(
        "| family | model | scenes | runs | collision [95 % CI]: paper | collision [95 % CI]: "
        "horizon | stuck [95 % CI]: paper | stuck [95 % CI]: horizon |"
    )
    lo, hi = wilson(1, 3)
    assert lines[3] == (
        f"| f | step | movers <= 0.8x top speed | 3 | 33.3% [{100 * lo:.1f}, {100 * hi:.1f}] "
        "| 0.0% [0.0, 56.1] | 0.0% [0.0, 56.1] | 0.0% [0.0, 56.1] | 0.0% [0.0, 56.1] "
        "| 0.0% [0.0, 56.1] | 66.7% [20.8, 93.9] "
        "| 100.0% [43.9, 100.0] | 0 | 0 | -0.100 | 0.200 |"
    )


# --- sweep files ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            '[[planners]]\nname = "h"\nmode = "fast"\n',
            'x.toml: planners[0].mode = "fast": must be one of "horizon", "paper"',
        ),
        ("[run]\nroute_corridor = 0.0\n", "x.toml: run.route_corridor = 0.0: must be > 0"),
        ("[obstacles]\nmotion = { pincer = -1 }\n", "x.toml: obstacles.motion.pincer = -1: must"),
        (
            'planners = [{ name = "p", mode = "paper" }, { name = "h", colour = 1 }]\n',
            "x.toml: planners[1].colour: unknown key (allowed: name, gamma,",
        ),
    ],
)
def test_bad_sweep_files_name_file_field_and_value(extra, message):
    with pytest.raises(SceneError) as exc:
        loads_sweep('name = "x"\n' + extra, source="x.toml")
    assert str(exc.value).startswith(message)


def test_mode_paper_is_todays_planner_and_pincers_come_in_pairs():
    sweep = loads_sweep(
        'name = "x"\nplanners = [{ name = "p", mode = "paper" }]\n[obstacles]\ncount = [3, 3]\n'
        "motion = { pincer = 1 }\nspeed = [1.0, 1.0]\nmeet_offset = [0.0, 0.0]\n",
        source="x.toml",
    )
    (setting,) = sweep.planners
    assert setting.config == PlannerConfig(mode="paper") and setting.overrides == {"mode": "paper"}
    for seed in range(10):
        obs = generate(sweep, seed).obstacles
        assert [o.name for o in obs] == ["pincer 0a", "pincer 0b", "pincer 1a"]
        a, b = (np.array(o.motion.velocity) for o in obs[:2])
        assert np.allclose(a, -b) and math.hypot(*a) == pytest.approx(0.24, abs=1e-4)
        # Both head for their midpoint and reach it at the same time.
        ca, cb = (np.array(o.ellipse.center) for o in obs[:2])
        mid = (ca + cb) / 2
        t = np.linalg.norm(mid - ca) / np.linalg.norm(a)  # [s]
        assert np.allclose(ca + a * t, mid, atol=2e-3) and np.allclose(cb + b * t, mid, atol=2e-3)


def test_shipped_sweeps_compare_both_modes():
    from app.sweeps.family import load_sweep, shipped_sweeps

    for name in shipped_sweeps():
        modes = [p.overrides.get("mode") for p in load_sweep(name).planners]
        assert modes == ["paper", "horizon"], name
