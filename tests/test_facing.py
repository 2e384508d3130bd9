"""The horizon planner's cost to go of its end heading (controllers/navigation/facing.py): a
robot facing away from its path turns back to it instead of walking it backwards or crabbing."""

import math

import numpy as np
import pytest

from app.runs.session import run_scenario
from app.scenes.scene import loads_scene
from controllers.navigation.facing import facing_cost
from controllers.navigation.limits import StepLimits
from robot.identified import walker_map

FMAP, LIM = walker_map(), StepLimits()


def cost(a, progress=0.0, end=math.inf, heading=0.0):
    return facing_cost(
        np.asarray(a, float) + heading,
        heading,
        progress,
        fmap=FMAP,
        limits=LIM,
        turn_weight=0.3,
        path_end=end,
    )


def test_the_cost_is_the_turn_back_far_from_the_end():
    a = np.linspace(-math.pi, math.pi, 2001)
    c = cost(a)
    assert cost(0.0) == 0.0 and np.all(c >= 0.0)
    assert np.allclose(c, c[::-1])  # either way round
    half = c[1000:]  # 0 .. pi
    assert np.all(np.diff(half) > 0.0)  # the farther off the path, the dearer
    step, turn = FMAP.step_length, LIM.max_turn
    assert cost(math.pi) == pytest.approx(0.3 * math.pi + step * math.pi / turn)
    # the turn's cost alone near 0, plus the progress lost while turning, ~ a^3
    assert cost(0.01) == pytest.approx(0.003, rel=1e-3)
    # the path's heading is where the cost is measured from, wrapped
    assert cost(0.5, heading=2.0 * math.pi - 0.1) == pytest.approx(cost(0.5))


def test_near_the_end_the_cost_is_at_most_backing_the_rest():
    fwd, back = FMAP.forward(LIM.max_length), -FMAP.forward(LIM.min_length)
    for rest in (0.0, 0.05, 0.2):
        assert cost(math.pi, progress=5.0 - rest, end=5.0) == pytest.approx(
            rest * (fwd / back - 1.0)
        )
    assert cost(math.pi, progress=6.0, end=5.0) == 0.0  # past the end


@pytest.mark.parametrize("heading", [math.pi, 2.4, -2.4, math.pi / 2, -math.pi / 2])
def test_a_robot_facing_away_turns_back_and_walks_the_path_forward(heading):
    # Before the cost: 60 of 60 steps backwards from +-2.4 and pi without reaching the end,
    # 2.0-3.8 m of 6 in 60 steps from +-pi/2. Measured with it: the end in 42-47 steps.
    scene = loads_scene(
        f'steps = 60\n[robot]\nheading = {heading}\n[path]\nkind = "line"\nx_end = 6.0\n'
    )
    trace = run_scenario(scene, model="step")
    rows = trace.rows
    assert trace.summary()["reached_end"] and len(rows) <= 50
    backward = [r for r in rows if not r.stop and r.step_length is not None and r.step_length < 0]
    assert len(backward) <= 6
    assert max(abs(r.y) for r in rows) < 0.6  # it turns back to the path, not off it
    assert abs(rows[-1].heading) < 0.5


def test_on_mujoco_a_robot_facing_back_turns_round_without_a_fall():
    # measured: the end in 46 steps, 5 of them backwards
    scene = loads_scene(
        f'steps = 60\n[robot]\nheading = {math.pi}\n[path]\nkind = "line"\nx_end = 6.0\n'
    )
    trace = run_scenario(scene, model="mujoco")
    summary = trace.summary()
    assert summary["reached_end"] and summary["falls"] == 0 and len(trace.rows) <= 50
    assert abs(trace.rows[-1].heading) < 0.5


def test_the_detour_searchs_way_is_the_routes_not_the_world_x_axis():
    # RouteProgress gives the end-heading cost the way the route goes: round a wall across
    # x = 1 the way from behind it leads to one of the wall's ends, and nowhere is known where
    # the field cannot reach the goal (the detour search's heading used to be 0: world x).
    from controllers.navigation.obstacles import Ellipse, Obstacle
    from controllers.navigation.route import RouteField, RouteProgress

    wall = Obstacle(Ellipse((1.0, 0.0), (0.05, 1.0), 0.0))
    field = RouteField(
        [wall], np.array([[3.0, 0.0]]), np.array([-1.0, -2.5]), np.array([4.0, 2.5]), 0.2
    )
    follow = RouteProgress(field)
    # (0, 0.1), not (0, 0): on the line of symmetry both ends are as far and the way is
    # rightly unknown (nan) where the cells either side fall alike
    x = np.array([2.5, 0.0, 0.6, 0.6])
    y = np.array([0.0, 0.1, 0.6, -0.6])
    prog, err, heading = follow.project_xy(x, y)
    assert np.all(err == 0.0) and np.allclose(prog, -field.distance(np.column_stack((x, y))))
    assert abs(heading[0]) < 0.1  # in the open before the goal: straight at it
    # behind the wall: to one of its ends (~1.25 m out; the grid's octile metric rounds the
    # way to 45 degrees), from above it to the upper end, from below to the lower
    assert 0.5 < abs(heading[1]) < 1.2
    assert 0.5 < heading[2] < 1.5 and -1.5 < heading[3] < -0.5
    # inside the wall's blocked cells the field does not reach the goal: no way known
    _, _, inside = follow.project_xy(np.array([1.0]), np.array([0.0]))
    assert np.isnan(inside[0])
    assert (
        facing_cost(
            np.array([1.0]),
            inside,
            np.array([-3.0]),
            fmap=FMAP,
            limits=LIM,
            turn_weight=0.3,
            path_end=RouteProgress.END,
        )[0]
        == 0.0
    )


def test_a_walker_as_fast_backwards_pays_nothing_for_facing_away():
    fast_back = StepLimits(min_length=-LIM.max_length - 0.2)  # (beyond the biped's own)
    c = facing_cost(
        np.array([math.pi, 1.0]),
        0.0,
        0.0,
        fmap=FMAP,
        limits=fast_back,
        turn_weight=0.3,
        path_end=math.inf,
    )
    assert np.all(c == 0.0)
