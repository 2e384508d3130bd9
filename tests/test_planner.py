"""NavigationPlanner decisions: path following, end, inflation, fallbacks, solvers, preview."""

import math
from dataclasses import replace

import numpy as np
import pytest

from controllers.errors import ParameterError
from controllers.navigation.clf import walking_line_slope
from controllers.navigation.distance import ellipse_distance
from controllers.navigation.exact import solve
from controllers.navigation.foot import BIPED_FOOT
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.planner import Inflation, NavigationPlanner, PlannerConfig
from controllers.results import Fallback, Status

FMAP = FootstepMap()
START = Footstep(0.0, 0.1, 0.0, "left")


def walk(planner, step=START, n=200):
    t, decisions = 0.0, []
    for _ in range(n):
        dec = planner.decide(step, t)
        decisions.append(dec)
        if dec.reached_end:
            break
        step, t = dec.next_step, t + planner.footstep_map.step_time
    return decisions


def test_straight_path_is_followed_without_turning_and_ends():
    planner = NavigationPlanner(
        PlannerConfig(mode="paper"), footstep_map=FMAP, path=FunctionPath("line", x_end=2.0)
    )
    decisions = walk(planner)
    assert all(d.dphi == pytest.approx(0.0, abs=1e-12) for d in decisions[:-1])
    assert all(abs(d.V) < 1e-20 for d in decisions)
    end = decisions[-1]
    assert end.reached_end and end.stop and end.fallback is Fallback.NONE
    assert end.next_step == FMAP.next(decisions[-2].next_step, 0.0, stop=True)
    assert len(decisions) == 21  # 0.1 m steps, the centre line passes x = 2.0 at step 20


def test_offset_start_converges_to_the_path():
    path = FunctionPath("sine", amplitude=0.3, wavelength=3.0, x_end=6.0)
    planner = NavigationPlanner(PlannerConfig(mode="paper", p=1e4), footstep_map=FMAP, path=path)
    decisions = walk(planner, Footstep(0.0, 0.6, 0.0, "left"))
    assert abs(decisions[0].error) == pytest.approx(0.5)
    assert max(abs(d.error) for d in decisions[-20:]) < 0.1
    assert all(abs(d.dphi) <= 0.3 + 1e-12 for d in decisions)
    assert decisions[-1].reached_end


def test_drawn_u_turn_is_followed_back():
    path = PolylinePath(((0, 0), (2, 0), (2.0, 1.2), (0, 1.2)), interpolation="spline")
    planner = NavigationPlanner(PlannerConfig(mode="paper", p=1e4), footstep_map=FMAP, path=path)
    decisions = walk(planner, n=400)
    assert decisions[-1].reached_end
    assert max(abs(d.error) for d in decisions) < 0.4
    assert decisions[-1].next_step.x < 0.3  # came back


def test_a_moving_obstacle_grows_the_distance_barrier_by_its_motion_over_a_step():
    walker = Obstacle(Ellipse((2.0, 0.5), (0.3, 0.2)), ConstantVelocity((0.3, -0.4)))
    still = Obstacle(Ellipse((4.0, -0.5), (0.2, 0.2)))
    obstacles = [still, walker]
    planner = NavigationPlanner(
        PlannerConfig(mode="paper"),
        footstep_map=FMAP,
        path=FunctionPath("line"),
        obstacles=obstacles,
    )
    inf = planner.inflation
    assert inf.motion == pytest.approx(0.5 * FMAP.step_time)  # |v| = 0.5 m/s, the fastest
    assert inf.parts() == {**inf._asdict(), "total": inf.total}
    assert list(inf.parts()) == [
        "footprint",
        "map_error",
        "margin",
        "centre_offset",
        "motion",
        "total",
    ]
    # the motion is the distance barrier's alone, and not part of the total either way
    old = NavigationPlanner(
        PlannerConfig(mode="paper", barrier="containment"),
        footstep_map=FMAP,
        path=FunctionPath("line"),
        obstacles=obstacles,
    )
    assert old.inflation.motion == 0.0 and old.inflation.total == inf.total
    # the moving obstacle's row is its signed distance minus total + centre_offset + motion
    # at the barrier point (the walking centre, with the default barrier_point)
    values = planner.barrier_values(START, 0.0)
    centre = FMAP.centre(START)
    r = inf.total + inf.centre_offset
    assert values[0] == pytest.approx(float(ellipse_distance(still.ellipse, centre)) - r)
    d = float(ellipse_distance(walker.ellipse_at(0.0), centre))
    assert values[1] == pytest.approx(d - r - inf.motion)


def test_inflation_is_reported_and_applied():
    fmap = FMAP.with_(error_bound=0.02)
    obstacle = Obstacle(Ellipse((2.0, 0.5), (0.3, 0.2), 0.4), name="rock")
    config = PlannerConfig(mode="paper", margin=0.05)
    planner = NavigationPlanner(
        config, footstep_map=fmap, path=FunctionPath("line"), obstacles=[obstacle]
    )
    inf = planner.inflation
    radius = 0.5 * math.hypot(0.24, 0.13)
    assert inf == Inflation(footprint=radius, map_error=0.02, margin=0.05, centre_offset=0.1)
    assert inf.footprint == BIPED_FOOT.radius
    assert inf.total == pytest.approx(radius + 0.07)
    assert planner.inflated_obstacles[0].ellipse == obstacle.ellipse.inflated(inf.total)
    assert planner.inflated_obstacles[0].name == "rock"
    dec = planner.decide(START, 0.0)
    # the distance barrier: the signed distance of the footprint disc to the obstacle itself
    expected = ellipse_distance(obstacle.ellipse, dec.next_step.position) - inf.total
    assert dec.barriers[0] == pytest.approx(float(expected), abs=1e-12)
    # eq. 29 on the containment ellipse, kept for comparison
    old = NavigationPlanner(
        replace(config, barrier="containment"),
        footstep_map=fmap,
        path=FunctionPath("line"),
        obstacles=[obstacle],
    )
    dec = old.decide(START, 0.0)
    expected = old.inflated_obstacles[0].ellipse.barrier(dec.next_step.position)
    assert dec.barriers[0] == pytest.approx(float(expected))


def test_obstacle_on_the_path_is_avoided():
    obstacle = Obstacle(Ellipse((1.5, 0.0), (0.25, 0.25)))
    planner = NavigationPlanner(
        PlannerConfig(mode="paper", p=1e4),
        footstep_map=FMAP,
        path=FunctionPath("line", x_end=3.5),
        obstacles=[obstacle],
    )
    decisions = walk(planner, n=300)
    assert decisions[-1].reached_end
    assert any(d.active.any() for d in decisions)
    for d in decisions:
        if d.status == Status.OPTIMAL or d.fallback == "stop":
            assert d.barriers[0] >= -1e-9
    assert max(abs(d.error) for d in decisions) > 0.2  # it had to leave the path


def test_no_heading_passes_then_stop_is_taken_and_recorded():
    # straight into a wide wall right ahead: every heading in the box enters it (further
    # away the box's edge headings pass on the nonlinear map: "grid_heading" takes them)
    wall = Obstacle(Ellipse((0.3, 0.0), (0.05, 2.0)))
    planner = NavigationPlanner(
        PlannerConfig(mode="paper", fallback="stop"),
        footstep_map=FMAP,
        path=FunctionPath("line"),
        obstacles=[wall],
    )
    dec = planner.decide(START, 0.0)
    assert dec.status == Status.INFEASIBLE
    assert solve(planner.build_problem(START, 0.0)).status == Status.INFEASIBLE
    assert dec.fallback == "stop" and dec.stop and dec.dphi == 0.0
    assert dec.next_step == FMAP.next(START, 0.0, stop=True)
    assert not dec.active.any()


def test_when_stepping_in_place_fails_too_the_max_min_barrier_heading_is_taken():
    # an obstacle running at the robot: standing still does not satisfy the row either
    runner = Obstacle(Ellipse((0.9, 0.0), (0.15, 0.15)), ConstantVelocity((-0.8, 0.0)))
    planner = NavigationPlanner(
        PlannerConfig(mode="paper", fallback="stop"),
        footstep_map=FMAP,
        path=FunctionPath("line"),
        obstacles=[runner],
    )
    dec = planner.decide(START, 0.0)
    assert dec.status == Status.INFEASIBLE and dec.fallback == "max_min_barrier"
    # brute force over the same candidates: headings on the box and stepping in place
    grid = np.linspace(-0.3, 0.3, 121)
    cands = [FMAP.next(START, float(x)) for x in grid] + [FMAP.next(START, 0.0, stop=True)]
    t1 = FMAP.step_time
    best = max(float(planner.barrier_values(c, t1).min()) for c in cands)
    assert float(planner.barrier_values(dec.next_step, t1).min()) == pytest.approx(best)


@pytest.mark.parametrize("solver", ["cvxpy", "clarabel"])
def test_reference_solvers_drive_the_planner_safely_and_agree_when_inactive(solver):
    path = FunctionPath("sine", amplitude=0.4, x_end=4.0)
    obstacles = [Obstacle(Ellipse((2.0, 0.1), (0.2, 0.3)))]
    exact = NavigationPlanner(
        PlannerConfig(mode="paper"), footstep_map=FMAP, path=path, obstacles=obstacles
    )
    ref = NavigationPlanner(
        PlannerConfig(mode="paper", solver=solver),
        footstep_map=FMAP,
        path=path,
        obstacles=obstacles,
    )
    step, t = START, 0.0
    for _ in range(60):
        a, b = exact.decide(step, t), ref.decide(step, t)
        if b.status == Status.OPTIMAL:
            assert b.barriers.min() >= -1e-7
        # the references solve the linearized program (eq. 26) the exact planner now only
        # builds (it solves eq. 30 on the map): they agree with its exact solution
        lin = solve(exact.build_problem(step, t))
        once = b.iterations == 1  # the reference's answer, not a re-linearized one
        if once and lin.status == Status.OPTIMAL and not lin.active.any() and b.status == "optimal":
            assert b.dphi == pytest.approx(lin.dphi, abs=1e-5)
        step, t = a.next_step, t + FMAP.step_time
        ref.tracker.progress = exact.tracker.progress  # follow the exact planner's trajectory


def test_linearization_is_checked_on_the_footstep_map():
    # head-on at a round obstacle with large turns: the affine footstep of eq. 26 errs, a
    # barrier fails on the footstep map and the rows are re-linearized about the solution
    # (the linearized programs: eq. 29's containment rows; the distance rows with the exact
    # solver are solved on the map itself, tests/test_map_program.py)
    fmap = FootstepMap(step_length=0.125, step_width=0.25)
    config = PlannerConfig(mode="paper", gamma=0.5, p=1.0, dphi_max=0.5, barrier="containment")
    obstacle = Obstacle(Ellipse((1.0, 0.0), (0.5, 0.5)))
    planner = NavigationPlanner(
        config, footstep_map=fmap, path=FunctionPath("line", x_end=3.0), obstacles=[obstacle]
    )
    step, t = Footstep(0.0, 0.0, 0.0, "left"), 0.0
    relinearized = 0
    for _ in range(40):
        d = planner.decide(step, t)
        if d.reached_end:
            break
        if d.status == Status.OPTIMAL:
            margins = planner.true_margins(step, t, d.dphi)
            assert margins.min() >= -1e-9
            if d.iterations > 1:
                relinearized += 1
                first = solve(planner.build_problem(step, t))
                assert planner.true_margins(step, t, first.dphi).min() < 0.0
        step, t = d.next_step, t + fmap.step_time
    assert relinearized > 0


def test_preview_does_not_disturb_the_planner():
    path = PolylinePath(((0, 0), (1, 0), (1.5, 1.0)), interpolation="spline")
    planner = NavigationPlanner(PlannerConfig(mode="paper"), footstep_map=FMAP, path=path)
    fresh = NavigationPlanner(PlannerConfig(mode="paper"), footstep_map=FMAP, path=path)
    first = planner.decide(START, 0.0)
    fresh.decide(START, 0.0)
    ahead = planner.preview(first.next_step, 0.45, 8)
    assert len(ahead) == 8
    a, b = planner.decide(first.next_step, 0.45), fresh.decide(first.next_step, 0.45)
    assert a.dphi == b.dphi and a.progress == b.progress
    assert ahead[0] == a.next_step
    assert len(planner.preview(START, 0.0, 500)) < 500  # the path ends


def test_setters_and_reset():
    planner = NavigationPlanner(
        PlannerConfig(mode="paper"), footstep_map=FMAP, path=FunctionPath("line")
    )
    planner.decide(START, 0.0)
    assert planner.tracker.progress is not None
    planner.reset()
    assert planner.tracker.progress is None
    planner.set_obstacles([Obstacle(Ellipse((3.0, 0.0), (0.2, 0.2)))])
    assert len(planner.decide(START, 0.0).barriers) == 1
    planner.set_config(PlannerConfig(mode="paper", margin=0.1))
    assert planner.inflation.margin == 0.1
    planner.set_path(FunctionPath("line", offset=1.0))
    assert planner.decide(START, 0.0).error == pytest.approx(-1.0)


def test_bad_config_is_named():
    with pytest.raises(ParameterError, match=r"^PlannerConfig.gamma = 0.0: must be in \(0, 1\]$"):
        PlannerConfig(mode="paper", gamma=0.0)
    with pytest.raises(
        ParameterError, match=r"^PlannerConfig.dphi_max = -0.1: must be in \(0, 3.2\]$"
    ):
        PlannerConfig(mode="paper", dphi_max=-0.1)
    with pytest.raises(
        ParameterError, match=r"^PlannerConfig.lookahead = 1e-300: must be in \[0.01, 1e\+06\]$"
    ):
        PlannerConfig(mode="paper", lookahead=1e-300)  # atan(e / lookahead) would divide by ~0
    with pytest.raises(ParameterError, match=r"^PlannerConfig.solver = 'osqp': 'exact', "):
        PlannerConfig(mode="paper", solver="osqp")
    planner = NavigationPlanner(
        PlannerConfig(mode="paper"), footstep_map=FMAP, path=FunctionPath("line")
    )
    with pytest.raises(ParameterError, match=r"^step = .*: position and heading must be finite$"):
        planner.decide(Footstep(math.nan, 0.0, 0.0, "left"), 0.0)
    with pytest.raises(ParameterError, match=r"^time = inf: must be finite$"):
        planner.decide(START, math.inf)
    with pytest.raises(ParameterError, match=r"^obstacles\[0\] = 3: an Obstacle$"):
        NavigationPlanner(
            PlannerConfig(mode="paper"), footstep_map=FMAP, path=FunctionPath("line"), obstacles=[3]
        )


def test_v_is_the_clf_value_with_its_heading_term():
    config = PlannerConfig(mode="paper", heading_weight=0.04)
    planner = NavigationPlanner(config, footstep_map=FMAP, path=FunctionPath("line", offset=-0.2))
    step = Footstep(0.0, 0.1, 0.3, "left")
    dec = planner.decide(step, 0.0)
    e = FMAP.centre(step)[1] + 0.2
    assert dec.error == pytest.approx(e)
    v_now = dec.V
    # the heading error is to the line-of-sight heading -atan(e / lookahead), lookahead 1 m
    assert v_now == pytest.approx(e**2 + 0.04 * (0.3 + math.atan(e / 1.0)) ** 2)
    # and the row's decrease condition is what the solver saw: dV + c3 V = clf(dphi)
    problem = planner.build_problem(step, 0.0)
    nxt = FMAP.next(step, dec.dphi)
    tr = planner.tracker
    # the row predicts the next centre along the walking line (no stance-foot lever arm)
    line = FMAP.centre(FMAP.next(step, 0.0)) + walking_line_slope(FMAP, step) * dec.dphi
    e1 = tr.locate(line).error
    v1 = e1**2 + 0.04 * (nxt.heading + math.atan(e1 / 1.0)) ** 2
    assert float(problem.clf_value(dec.dphi)) == pytest.approx(v1 - 0.9 * v_now, abs=1e-4)
