"""Closed-loop safety of the planner with the footstep map itself as the plant (hypothesis).

Whenever every row held (the program was feasible, or the fallback stepped in place, turning
or not, because that footstep satisfies the rows), every footstep so far is outside every
inflated obstacle, and for static obstacles the enforced barriers decay no faster than
``(1 - gamma)^k``.
"""

import math

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from controllers.navigation.distance import ellipse_distance
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle, Waypoints
from controllers.navigation.paths import FunctionPath
from controllers.navigation.planner import NavigationPlanner, PlannerConfig
from controllers.results import Status

TOL = 1e-7


def _obstacle(draw, moving: bool) -> Obstacle:
    x = draw(st.floats(0.6, 4.0))
    y = draw(st.floats(-1.0, 1.0))
    a = draw(st.floats(0.05, 0.6))
    b = draw(st.floats(0.05, 0.6))
    yaw = draw(st.floats(-math.pi, math.pi))
    if not moving:
        return Obstacle(Ellipse((x, y), (a, b), yaw))
    if draw(st.booleans()):
        motion = ConstantVelocity((draw(st.floats(-0.3, 0.3)), draw(st.floats(-0.3, 0.3))))
    else:
        legs = draw(st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=1, max_size=3))
        points = [(x, y)] + [(x + dx, y + dy) for dx, dy in legs]
        motion = Waypoints(tuple(points), speed=draw(st.floats(0.0, 0.4)), loop=draw(st.booleans()))
    return Obstacle(Ellipse((x, y), (a, b), yaw), motion)


@st.composite
def scenes(draw, moving: bool = False):
    obstacles = [_obstacle(draw, moving) for _ in range(draw(st.integers(1, 4)))]
    fmap = FootstepMap(
        step_length=draw(st.floats(0.06, 0.2)),
        step_width=draw(st.floats(0.1, 0.25)),
        heading_gain=draw(st.floats(0.85, 1.15)),
        heading_bias=draw(st.floats(-0.02, 0.02)),
        error_bound=draw(st.floats(0.0, 0.03)),
    )
    config = PlannerConfig(
        mode="paper",
        gamma=draw(st.floats(0.05, 1.0)),
        p=draw(st.sampled_from([1.0, 10.0, 1e4])),
        dphi_max=draw(st.floats(0.1, 0.5)),
        margin=draw(st.floats(0.0, 0.05)),
        barrier_point=draw(st.sampled_from(["centre", "foot"])),
    )
    path = draw(
        st.sampled_from(
            [FunctionPath("line", x_end=5.0), FunctionPath("sine", amplitude=0.5, x_end=5.0)]
        )
    )
    start = Footstep(0.0, draw(st.floats(-0.3, 0.3)), draw(st.floats(-0.5, 0.5)), "left")
    return NavigationPlanner(config, footstep_map=fmap, path=path, obstacles=obstacles), start


def rows_held(decision) -> bool:
    # these fallbacks are taken only when their footstep satisfies every row on the map
    held = ("stop", "turn_in_place", "grid_heading")
    return decision.status == Status.OPTIMAL or decision.fallback in held


def closed_loop(planner: NavigationPlanner, step: Footstep, n: int = 60):
    """Touchdowns and decisions while every row held; stops at the first that did not."""
    t, out = 0.0, [(step, 0.0, None)]
    for _ in range(n):
        dec = planner.decide(step, t)
        if dec.reached_end or not rows_held(dec):
            break
        step, t = dec.next_step, t + planner.footstep_map.step_time
        out.append((step, t, dec))
    return out


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenes())
def test_static_scenes_footsteps_stay_out_and_barriers_decay_at_most_geometrically(scene):
    planner, start = scene
    b0 = planner.barrier_values(start, 0.0)
    assume(np.all(b0 > 0.0))
    gamma = planner.config.gamma
    run = closed_loop(planner, start)
    r = planner.inflation.total
    for k, (step, t, dec) in enumerate(run):
        clear = [ellipse_distance(o.ellipse_at(t), step.position) - r for o in planner.obstacles]
        assert min(clear) >= -TOL  # the footprint disc (grown by the map error) stays out
        bk = planner.barrier_values(step, t)
        assert np.all(bk >= (1.0 - gamma) ** k * b0 - TOL * (1.0 + np.abs(b0)))
        if dec is not None:  # the decision reported this footstep's barriers
            np.testing.assert_allclose(dec.barriers, clear, rtol=1e-12, atol=1e-12)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenes(moving=True))
def test_moving_obstacles_footsteps_stay_out_while_the_rows_hold(scene):
    planner, start = scene
    assume(np.all(planner.barrier_values(start, 0.0) > 0.0))
    gamma = planner.config.gamma
    run = closed_loop(planner, start)
    prev = None
    r = planner.inflation.total
    for step, t, _ in run:
        for o in planner.obstacles:
            assert ellipse_distance(o.ellipse_at(t), step.position) - r >= -TOL
        bk = planner.barrier_values(step, t)
        if prev is not None:  # the time-varying barrier's own decay condition
            assert np.all(bk >= (1.0 - gamma) * prev - TOL * (1.0 + np.abs(prev)))
        prev = bk
