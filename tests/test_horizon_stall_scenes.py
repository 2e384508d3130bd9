"""Generated static scenes where the horizon planner stalled with a route to the end (issue 14:
0 stuck runs, ``blocked`` only where no route exists), replayed on the step model from the
shipped ``static_clutter`` family by seed, and the route field's goal where obstacles cover
the path ahead."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from app.runs.session import Session
from app.sweeps.family import generate, load_sweep
from controllers.navigation.local_path import LocalPath
from controllers.navigation.obstacles import Ellipse, Obstacle
from controllers.navigation.paths import FunctionPath
from controllers.navigation.route_cache import RouteCache

# On main before this test: 38 blocked (the field's goal inside obstacles covering 2 m of the
# path), 184 stuck (a detour shuffling in place: the beam ranked unfinished plans without the
# field's detour), 259 blocked (the way out of a pocket walks back along the path, which the
# arc-length progress ranked below holding). Session 12: 727 and 886 blocked (the route
# field's diagonal channel of tight cells a cell wide, which the footsteps could not thread:
# the detour search found no plan along it), and once that channel was shut 886 shuffled 36
# steps in a channel (the detour re-ranked afresh every decision, no previous plan kept).
STALLED = (38, 184, 259, 727, 886)


@pytest.mark.parametrize("seed", STALLED)
def test_a_generated_scene_that_stalled_reaches_the_end(seed):
    scene = generate(load_sweep("static_clutter"), seed)  # (the paper mode, as generated)
    scene = replace(scene, planner=replace(scene.planner, mode="horizon"))
    s = Session(scene, model="step")
    states = []
    while not s.done:
        s.step()
        if s.decision is not None:
            states.append(str(s.decision.state))
    assert s.reached_end
    assert min(r.clearance for r in s.trace.rows) >= 0.0
    assert not any(r.collision for r in s.trace.rows)
    assert "blocked" not in states


def test_the_route_goal_is_past_obstacles_covering_the_path_ahead():
    # a wall along the path from x = 2.5 to 5.5: every one of the first 2 m of goal points
    # past the horizon lies inside it
    wall = [Obstacle(Ellipse((4.0, 0.0), (1.5, 0.3)))]
    path = FunctionPath("line", x_end=8.0)
    local = LocalPath.around(path, 0.0, behind=0.5, ahead=6.0)
    field = RouteCache().field(wall, local, 0.0, np.array([0.0, 0.0]), 1.3, 0.165, path=path)
    assert field.reachable
    goal = field.origin + field.spacing * field.goal_cell[::-1]
    assert goal[0] > 5.5 + 0.165
    # without the whole path the goal stays inside the wall, as before
    blind = RouteCache().field(wall, local, 0.0, np.array([0.0, 0.0]), 1.3, 0.165)
    assert not blind.reachable
