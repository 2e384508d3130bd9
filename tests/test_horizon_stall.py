"""Static stalls of the horizon planner (issue 14: 0 stuck runs, ``blocked`` only where no
route exists), each cause fixed reproduced by a small scene on the step model, with every sole
and swing checked by exact distances (:mod:`tests.horizon_cases`)."""

from __future__ import annotations

import numpy as np
import pytest

from app.sweeps.route import route_exists
from controllers.navigation.config import PlannerConfig
from controllers.navigation.horizon_choice import PAST, STALL_GAIN, STALL_STEPS, Stall
from controllers.navigation.obstacles import Ellipse, Obstacle
from controllers.navigation.paths import FunctionPath
from controllers.navigation.route import ROUTE_MARGIN, RouteField
from controllers.results import Fallback, PlannerState, Status
from tests.horizon_cases import FMAP, walk

HALF_WIDTH = 0.5 * FMAP.step_width + 0.065  # the planner's half width on the kinematic map


def _cup(x: float = 2.6) -> list[Obstacle]:
    """A U open towards the robot, on the path: its end across the path at ``x``."""
    return [
        Obstacle(Ellipse((x, 0.0), (0.1, 0.9))),
        Obstacle(Ellipse((x - 0.8, 0.75), (0.9, 0.1))),
        Obstacle(Ellipse((x - 0.8, -0.75), (0.9, 0.1))),
    ]


def test_the_stall_memory_counts_decisions_without_progress_and_ends_a_detour_past_it():
    s = Stall()
    s.update(1.0)
    for _ in range(STALL_STEPS - 1):
        s.update(1.0 + 0.5 * STALL_GAIN)  # less than STALL_GAIN: no progress
        assert not s.stalled
    s.update(1.0)
    assert s.stalled
    s.detour()
    s.update(0.2)  # a detour may lose progress: it goes on
    assert s.stalled and s.until == pytest.approx(1.0 + PAST)
    s.update(1.0 + PAST)  # past the stall: tracking again
    assert not s.stalled and s.best == 1.0 + PAST


def _gap_field(gap: float) -> RouteField:
    """The field to a goal behind a wall across the path with a gap of ``gap`` [m] at y = 0,
    the wall reaching the box's edges (no way round)."""
    reach = 3.0
    wall = [
        Obstacle(Ellipse((1.0, gap / 2 + reach), (0.1, reach))),
        Obstacle(Ellipse((1.0, -gap / 2 - reach), (0.1, reach))),
    ]
    lo, hi = np.array([-1.0, -2.0]), np.array([3.0, 2.0])
    return RouteField(
        wall, np.array([[2.5, 0.0]]), lo, hi, HALF_WIDTH, margin=ROUTE_MARGIN, tight_cost=4.0
    )


def test_the_route_field_opens_no_gap_the_robot_does_not_fit():
    """The field used to open gaps up to a cell's half diagonal (7 cm) narrower than the
    robot and led it into them; now a cell is free only where the robot fits at its centre."""
    start = np.array([[0.0, 0.0]])
    narrow = _gap_field(2 * HALF_WIDTH - 0.03)
    assert narrow.detour(start)[0] >= 50.0  # unreachable: no way through
    wide = _gap_field(2 * HALF_WIDTH + 2 * ROUTE_MARGIN + 0.1)
    assert wide.detour(start)[0] < 0.05  # open, straight through
    tight = _gap_field(2 * HALF_WIDTH + 0.03)  # it fits, narrowly: open, but slow
    assert 0.0 < tight.detour(start)[0] < 50.0


def test_a_cup_on_the_path_is_walked_round_not_reported_blocked():
    """The cup of the dead-end test, with the route field on: the robot used to walk into it
    and hold there (``blocked``) although the way round is open. From the cup's mouth the way
    round needs ~5 steps of turning in place and ~6 of walking before the field's detour
    falls: the detour search follows the field's walking distance to its goal instead, which
    falls with every step back out (horizon_choice._detour)."""
    cup = _cup()
    path = FunctionPath("line", x_end=6.0)
    assert route_exists(path.sample(400), cup, np.array([0.0, 0.0]), HALF_WIDTH) is True
    w = walk(cup, path=path, steps=160)
    assert w.sole >= 0.0 and w.swing >= 0.0
    assert not w.refused
    assert w.reached_end
    assert w.two_cycles() == 0


def test_a_path_behind_a_wall_is_blocked_and_held():
    """No route to the end (the route check says so): ``blocked``, holding a safe stance,
    not the detour search wandering off."""
    wall = [Obstacle(Ellipse((2.2, 0.0), (0.1, 4.0)))]
    path = FunctionPath("line", x_end=3.5)
    assert route_exists(path.sample(400), wall, np.array([0.0, 0.0]), HALF_WIDTH) is False
    w = walk(wall, path=path, steps=60)
    assert w.sole >= 0.0 and w.swing >= 0.0
    assert not w.reached_end
    tail = w.decisions[-8:]
    assert all(d.status == Status.BLOCKED and d.state == PlannerState.BLOCKED for d in tail)
    assert w.two_cycles() == 0


def test_progress_put_off_behind_steps_in_place_is_caught_by_the_detour_search():
    """A pillar on the path with the robot off it: plans that step in place first and make
    their progress at the horizon's end (the tracking cost is lower the later one deviates)
    used to be re-made at every decision, the robot stepping in place for good."""
    pillar = Obstacle(Ellipse((1.55, 0.15), (0.4, 0.39), 0.45))
    small = Obstacle(Ellipse((1.37, -0.65), (0.16, 0.1), 1.0))
    path = FunctionPath("line", x_end=4.0)
    w = walk([pillar, small], path=path, steps=140, config=PlannerConfig())
    assert w.sole >= 0.0 and w.swing >= 0.0
    assert w.reached_end
    fallbacks = {str(d.fallback) for d in w.decisions}
    assert str(Fallback.HOLD) not in fallbacks
