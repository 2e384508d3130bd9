"""The receding-horizon planner on the step model: moving obstacles (head-on, overtaking,
crossing, pincer) with no collision by the exact sole and swing checks
(``footprint.sole_distance`` / ``swing_distance``, not the planner's disc cover); static
scenes (a corner next to a pillar, a dead end, clutter, gaps) without a 2-cycle; an
unavoidable case reported as such; every command within the walker's limits; the warm
start (the previous plan shifted, closed by a step in place) stays feasible among static
obstacles."""

from __future__ import annotations

import math

import numpy as np
import pytest
from horizon_cases import FMAP, LIMITS, START, person, walk

from controllers.navigation.config import PlannerConfig
from controllers.navigation.footstep_map import Footstep
from controllers.navigation.horizon import HorizonPlanner
from controllers.navigation.lattice import STOP, Lattice
from controllers.navigation.obstacles import Ellipse, Obstacle
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.search import beam_search
from controllers.navigation.search_data import DECAYING
from controllers.results import PlannerState, Status


@pytest.mark.parametrize("speed", [0.1, 0.2, 0.3])
@pytest.mark.parametrize("offset", [0.0, 0.15])
def test_head_on(speed, offset):
    w = walk([person(4.0, offset, -speed, 0.0)], steps=40)
    assert not w.refused
    top = LIMITS.max_length / FMAP.step_time  # [m/s] the robot's top speed on this map
    if speed <= 0.8 * top:  # issue 14: no collision with obstacles up to 0.8x the top speed
        assert w.sole >= 0.0 and w.swing >= 0.0, (w.sole, w.swing)
    elif w.collided:  # faster ones: a contact is announced (unavoidable) before it happens
        before = w.decisions[: w.first_contact]
        assert any(d.state == PlannerState.UNAVOIDABLE for d in before), w.states()


@pytest.mark.parametrize("speed", [0.05, 0.15])
def test_overtaking(speed):
    w = walk([person(1.2, 0.0, speed, 0.0)], steps=40)
    assert not w.refused
    assert w.sole >= 0.0 and w.swing >= 0.0


@pytest.mark.parametrize("speed", [0.15, 0.25])
def test_crossing(speed):
    w = walk([person(2.0, 1.5, 0.0, -speed)], steps=40)
    assert not w.refused
    assert w.sole >= 0.0 and w.swing >= 0.0


def test_pincer():
    w = walk([person(3.0, 1.2, -0.1, -0.2), person(3.0, -1.2, -0.1, 0.2)], steps=40)
    assert not w.refused
    assert w.sole >= 0.0 and w.swing >= 0.0


def test_unavoidable_is_reported_never_a_silent_unsafe_step():
    """A fast obstacle aimed at the robot from close by: the planner says unavoidable (and
    takes the step hit latest) whenever it commits a step whose plan is unsafe."""
    w = walk([person(1.3, 0.0, -0.9, 0.0, r=0.4)], steps=6)
    states = w.states()
    assert PlannerState.UNAVOIDABLE in states
    for d in w.decisions:
        if d.state == PlannerState.UNAVOIDABLE:
            assert d.status == Status.UNAVOIDABLE and d.fallback == "max_time_to_collision"
        else:
            assert d.status in (Status.OPTIMAL, Status.BLOCKED)


def test_a_corner_next_to_a_pillar_is_passed_or_blocked_without_oscillating():
    wall = Obstacle(Ellipse((2.0, 1.0), (1.6, 0.1)))  # along the path, left of it
    pillar = Obstacle(Ellipse((2.3, -0.45), (0.15, 0.15)))
    w = walk([wall, pillar], steps=90)  # 63 steps to the end at the walker's 0.13 m steps
    assert w.sole >= 0.0 and w.swing >= 0.0
    assert w.two_cycles() == 0
    assert w.reached_end or w.decisions[-1].status == Status.BLOCKED


def test_a_dead_end_is_reported_blocked_and_held():
    cup = [
        Obstacle(Ellipse((2.6, 0.0), (0.1, 0.9))),  # the end
        Obstacle(Ellipse((1.8, 0.75), (0.9, 0.1))),  # the sides
        Obstacle(Ellipse((1.8, -0.75), (0.9, 0.1))),
    ]
    w = walk(cup, steps=50, config=PlannerConfig(detour_weight=0.0))
    assert w.sole >= 0.0 and w.swing >= 0.0
    assert w.two_cycles() == 0
    tail = w.decisions[-10:]
    assert all(d.status == Status.BLOCKED for d in tail)
    assert all(d.state == PlannerState.BLOCKED for d in tail)
    # holding, not walking into it: each foot steps back onto its own place (the two feet may
    # stand staggered along the heading)
    for now, before in zip(w.steps[-8:], w.steps[-10:-2], strict=True):
        assert abs(now.x - before.x) < 0.01 and abs(now.y - before.y) < 0.01


def test_clutter_makes_progress_or_says_blocked_without_a_2_cycle():
    rng = np.random.default_rng(7)
    obstacles = []
    while len(obstacles) < 12:
        c = (rng.uniform(0.8, 6.0), rng.uniform(-1.0, 1.0))
        if math.hypot(c[0], c[1] - 0.0) < 0.8:
            continue
        axes = tuple(rng.uniform(0.1, 0.35, 2))
        obstacles.append(Obstacle(Ellipse(c, axes, rng.uniform(-3, 3))))
    w = walk(obstacles, steps=80)
    assert w.sole >= 0.0 and w.swing >= 0.0
    assert w.two_cycles() == 0
    assert w.reached_end or w.decisions[-1].status == Status.BLOCKED or w.progress() > 2.0


def _gap_pair(semi_axes, yaw, gap, x=2.0):
    a, b = semi_axes
    reach = math.sqrt((a * math.sin(yaw)) ** 2 + (b * math.cos(yaw)) ** 2)
    return [
        Obstacle(Ellipse((x, gap / 2 + reach), semi_axes, yaw)),
        Obstacle(Ellipse((x, -gap / 2 - reach), semi_axes, yaw)),
    ]


GAPS = {
    "circles": ((0.5, 0.5), 0.0),
    "long_ellipses": ((0.4, 2.5), 0.0),
    "rotated_walls": ((3.0, 0.08), math.pi / 2 - 0.35),
}


@pytest.mark.parametrize("shape", GAPS)
def test_a_gap_of_robot_width_plus_two_map_errors_plus_2_cm_is_passed(shape):
    fmap = FMAP.with_(error_bound=0.01)
    robot = fmap.step_width + 0.13  # feet apart plus a sole
    gap = robot + 2 * fmap.error_bound + 0.02
    start = Footstep(0.0, 0.1, 0.0, "left")
    w = walk(_gap_pair(*GAPS[shape], gap), steps=70, fmap=fmap, start=start)
    assert w.sole >= 0.0 and w.swing >= 0.0
    assert w.reached_end or max(s.x for s in w.steps) > 2.5, max(s.x for s in w.steps)


def test_every_command_passes_the_walker_limits_on_a_drawn_path():
    path = PolylinePath(((0, 0), (2, 0), (2.5, 1.5), (1.0, 2.5)), interpolation="spline")
    w = walk(
        [person(2.0, 1.0, 0.0, -0.1), Obstacle(Ellipse((1.0, 0.05), (0.2, 0.2)))],
        path=path,
        steps=60,
    )
    assert not w.refused
    assert w.sole >= 0.0 and w.swing >= 0.0


@pytest.mark.parametrize("seed", range(4))
def test_static_warm_start_stays_feasible(seed):
    """Among static obstacles the previous plan, shifted by one step and closed by a step in
    place, is again a safe and decaying plan from where the committed step lands."""
    rng = np.random.default_rng(seed)
    obstacles = [
        Obstacle(Ellipse((rng.uniform(0.8, 2.5), rng.uniform(-0.8, 0.8)), (0.25, 0.2), 0.3))
        for _ in range(3)
    ]
    path = FunctionPath("line", x_end=8.0)
    config = PlannerConfig()
    planner = HorizonPlanner(
        config, footstep_map=FMAP, limits=LIMITS, obstacles=obstacles, path=path
    )
    tracker = path.tracker()
    step, t = START, 0.0
    for _ in range(12):
        dec = planner.decide(step, t, tracker)
        if dec.state in (PlannerState.UNAVOIDABLE,) or not dec.plan:
            break
        plan = planner.committed()
        nxt, t = dec.next_step, t + FMAP.step_time
        # the shifted plan from the committed step, evaluated as the planner would
        problem = planner.build_problem(nxt, t, tracker.locate(FMAP.centre(nxt)).progress)
        start = planner.start(problem, nxt)
        tail = Lattice.concat(plan.take(np.arange(1, len(plan))), STOP)
        rows = [tail.take(np.array([j])) for j in range(len(tail))]
        _, out = beam_search(problem, start, nxt.side, (STOP, STOP), 0, extra=rows)
        if dec.status == Status.OPTIMAL and dec.fallback == "none":  # a decaying plan
            assert int(out.final.tier[0]) == DECAYING
        step = nxt
