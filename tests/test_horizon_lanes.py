"""A held stance in a moving obstacle's lane (controllers.navigation.search_hold) and the
planner's ways out of it (candidates.escape_candidates): a person walking down the path
towards the robot, too far off for the hold's window, is stepped round instead of waited for."""

from __future__ import annotations

import numpy as np
import pytest
from horizon_cases import FMAP, LIMITS, person, walk

from controllers.navigation.candidates import escape_candidates
from controllers.navigation.footstep_map import other_side
from controllers.navigation.lattice import admissible_pairs
from controllers.results import PlannerState

TOP = LIMITS.max_length / FMAP.step_time  # [m/s] the robot's top speed on this map


@pytest.mark.parametrize("ratio", [0.9, 1.0])
@pytest.mark.parametrize("offset", [0.0, 0.1])
def test_a_person_as_fast_as_the_robot_coming_down_the_path_is_stepped_round(ratio, offset):
    # 5 m off at the robot's own top speed: over the horizon and its hold (8 + 1 + 8 steps)
    # it comes no nearer than ~0.9 m to a robot waiting where it stands, so a plan that
    # waits looks safe; followed on, its path runs through that stance (the lane). Without
    # the lane the robot waited on the path and was walked into (as sweep seed 24 was).
    w = walk([person(5.0, offset, -ratio * TOP, 0.0)], steps=60)
    assert not w.refused, w.refused
    assert w.sole >= 0.0 and w.swing >= 0.0, (w.sole, w.swing, w.states())
    assert PlannerState.UNAVOIDABLE not in w.states()
    assert max(abs(s.y) for s in w.steps) > 0.3  # it left the path's line


@pytest.mark.parametrize("previous", [0.0, 0.05, 0.1, 0.145, -0.07])
def test_every_escape_is_a_sequence_the_walker_takes(previous):
    n = 8
    for swing in ("left", "right"):
        rows = escape_candidates(LIMITS, n, previous, 0.3, swing)
        assert len(rows) == 5 and all(len(r) == n + 1 for r in rows)
        for r in rows:
            prev, foot = previous, swing
            turns = np.zeros((1, LIMITS.settle_steps))
            for j in range(n + 1):
                c = r.take(np.array([j]))
                ok = admissible_pairs(c, np.array([prev]), LIMITS, turns=turns)
                assert ok[0], (previous, swing, j, c)
                prev = 0.0 if c.in_place[0] else float(c.length[0])
                turns = np.roll(turns, 1, axis=1)
                turns[0, 0] = c.dphi[0]
                foot = other_side(foot)
        # the side steps go towards their side: 4 side steps in 8 steps from a stop
        left = rows[0]
        if previous == 0.0:
            assert np.count_nonzero(left.side) == n // 2
