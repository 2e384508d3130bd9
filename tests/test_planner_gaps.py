"""Gaps between two obstacle tips: the exact distance barrier passes every gap 2 cm wider than
its footprint disc (circles, long ellipses, rotated walls); eq. 29 on containment ellipses
refuses the long ones.

With a fixed step length the D-CBF's decay ``h_{k+1} >= (1 - gamma) h_k`` also limits how fast a
tip may be approached head-on: these use ``gamma = 0.6``; at the default 0.3 head-on tips need
~10 cm of spare width (measured: +2 and +5 cm refused, +10 cm passed), a wall met at an angle
passes at +2 cm."""

import math
from dataclasses import replace

import numpy as np
import pytest

from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.obstacles import Ellipse, Obstacle
from controllers.navigation.paths import FunctionPath
from controllers.navigation.planner import NavigationPlanner, PlannerConfig

FMAP = FootstepMap(step_length=0.1, step_width=0.2, step_time=0.45, error_bound=0.0257)
START = Footstep(0.0, 0.1, 0.0, "left")
GAP_X = 2.0


def pair(semi_axes: tuple[float, float], yaw: float, gap: float) -> list[Obstacle]:
    """Two obstacles point-symmetric about (GAP_X, 0), each ``gap / 2`` from the x axis."""
    a, b = semi_axes
    reach = math.sqrt((a * math.sin(yaw)) ** 2 + (b * math.cos(yaw)) ** 2)  # extent along y
    up = Ellipse((GAP_X, gap / 2 + reach), semi_axes, yaw)
    down = Ellipse((GAP_X, -gap / 2 - reach), semi_axes, yaw)
    return [Obstacle(up, name="up"), Obstacle(down, name="down")]


def through(config: PlannerConfig, obstacles: list[Obstacle], gap: float) -> bool:
    """Whether the robot walks the line y = 0 to its end crossing x = GAP_X inside the gap."""
    planner = NavigationPlanner(
        config, footstep_map=FMAP, path=FunctionPath("line", x_end=4.0), obstacles=obstacles
    )
    step, t = START, 0.0
    crossed = False
    for _ in range(160):
        dec = planner.decide(step, t)
        if dec.reached_end:
            return crossed
        nxt = dec.next_step
        if (step.x - GAP_X) * (nxt.x - GAP_X) <= 0.0 and abs(0.5 * (step.y + nxt.y)) < gap / 2:
            crossed = True
        step, t = nxt, t + FMAP.step_time
    return False


SHAPES = {
    "circles": ((0.5, 0.5), 0.0),
    "long_ellipses": ((0.4, 2.5), 0.0),
    "walls": ((0.08, 3.0), 0.0),
    "rotated_walls": ((3.0, 0.08), math.pi / 2 - 0.35),
}


@pytest.mark.parametrize("shape", SHAPES)
def test_a_gap_wider_than_the_footprint_plus_two_cm_is_passed(shape):
    config = PlannerConfig(mode="paper", gamma=0.6)
    planner = NavigationPlanner(config, footstep_map=FMAP, path=FunctionPath("line"))
    inf = planner.inflation
    # the centre-point barrier's disc: footprint + map error + half the step width
    gap = 2.0 * (inf.total + inf.centre_offset) + 0.02
    axes, yaw = SHAPES[shape]
    assert through(config, pair(axes, yaw, gap), gap)


@pytest.mark.parametrize("shape", ["long_ellipses", "walls", "rotated_walls"])
def test_the_containment_ellipse_refuses_the_same_gap(shape):
    config = PlannerConfig(mode="paper", gamma=0.6)
    planner = NavigationPlanner(config, footstep_map=FMAP, path=FunctionPath("line"))
    inf = planner.inflation
    gap = 2.0 * (inf.total + inf.centre_offset) + 0.02
    axes, yaw = SHAPES[shape]
    assert not through(replace(config, barrier="containment"), pair(axes, yaw, gap), gap)


def test_the_gap_passed_is_tight():
    # 2 cm narrower than the footprint disc needs: refused
    config = PlannerConfig(mode="paper", gamma=0.6)
    planner = NavigationPlanner(config, footstep_map=FMAP, path=FunctionPath("line"))
    inf = planner.inflation
    gap = 2.0 * (inf.total + inf.centre_offset) - 0.02
    assert not through(config, pair((0.08, 3.0), 0.0, gap), gap)
    assert np.isfinite(gap)
