"""The route field's goal between decisions
(:class:`~controllers.navigation.route_cache.RouteCache`): it only moves on along the path. A
goal that followed the robot both ways made detour cycles on
MuJoCo (static_clutter seeds 113 and 482 stalled 104 and 117 steps): backing out of a pocket
moved the goal back before an obstacle covering the path, whose shorter way round was the
other side, and walking that way moved it past again."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.navigation.local_path import LocalPath
from controllers.navigation.obstacles import Ellipse, Obstacle
from controllers.navigation.paths import FunctionPath
from controllers.navigation.route import ROUTE_SPACING, RouteField
from controllers.navigation.route_cache import ROUTE_AHEAD, ROUTE_MOVE, RouteCache

HALF_WIDTH = 0.2  # [m]
REACH = 1.0  # [m] how far the horizon's steps go


def _goal(field: RouteField) -> np.ndarray:
    return field.origin + field.spacing * field.goal_cell[::-1]


def _ask(cache: RouteCache, path, obstacles, s0: float) -> RouteField:
    """The field a decision with the walking centre on the path at arc length ``s0`` gets."""
    local = LocalPath.around(path, s0, behind=0.5, ahead=REACH + 4.0, spacing=0.1)
    centre = local.point_at([s0])[0]
    field = cache.field(obstacles, local, s0, centre, REACH, HALF_WIDTH, path=path)
    assert field is not None
    return field


def test_the_goal_is_kept_when_the_robot_walks_back_and_moves_on_when_it_walks_on():
    path = FunctionPath("line", x_end=20.0)
    obstacles = [Obstacle(Ellipse((2.0, 1.5), (0.3, 0.3)))]  # off the path: the goal is free
    cache = RouteCache()
    first = _ask(cache, path, obstacles, 1.0)
    assert _goal(first)[0] == pytest.approx(1.0 + REACH + ROUTE_AHEAD, abs=ROUTE_SPACING)
    back = _ask(cache, path, obstacles, 1.0 - 2.0 * ROUTE_MOVE)  # walked back 0.6 m
    assert back is first  # (the old rule, within 0.3 m either way, rebuilt it 0.6 m back)
    on = _ask(cache, path, obstacles, 1.0 + 1.2 * ROUTE_MOVE)
    assert on is not first
    assert _goal(on)[0] == pytest.approx(
        1.0 + 1.2 * ROUTE_MOVE + REACH + ROUTE_AHEAD, abs=ROUTE_SPACING
    )


def _clutter(seed: int) -> list[Obstacle]:
    """Ellipses on and about a sine path (some covering it for a metre or more)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(14):
        x = rng.uniform(1.0, 9.0)
        y = 0.5 * np.sin(x) + rng.uniform(-0.6, 0.6)
        a, b = rng.uniform(0.1, 0.9), rng.uniform(0.1, 0.4)
        out.append(Obstacle(Ellipse((x, y), (a, b), rng.uniform(-np.pi, np.pi))))
    return out


@pytest.mark.parametrize("seed", range(6))
def test_a_rebuilt_fields_goal_is_never_behind_the_last_one(seed):
    """A robot going back and forth along a cluttered path: the goal's arc length never falls
    (by more than the snap to its grid cell), whichever rebuild rule fires."""
    path = FunctionPath("sine", amplitude=0.5, x_start=-1.0, x_end=12.0)
    obstacles = _clutter(seed)
    rng = np.random.default_rng(100 + seed)
    cache, s0, last, rebuilt = RouteCache(), 0.0, -np.inf, 0
    previous = None
    for _ in range(60):
        s0 = float(np.clip(s0 + rng.uniform(-0.25, 0.35), 0.0, 6.0))
        field = _ask(cache, path, obstacles, s0)
        rebuilt += field is not previous
        previous = field
        local = LocalPath.around(path, s0, behind=0.5, ahead=REACH + 10.0, spacing=0.1)
        arc = float(local.project(_goal(field)[None, :])[0][0])
        assert arc >= last - ROUTE_SPACING
        last = max(last, arc)
    assert rebuilt >= 2  # the walk exercised the rebuilds
