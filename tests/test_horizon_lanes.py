"""A held stance in a moving obstacle's lane (controllers.navigation.search_hold) and the
planner's ways out of it (candidates.escape_candidates): a person walking down the path
towards the robot, too far off for the hold's window, is stepped round instead of waited for;
a slow person crossing ahead is crossed in front of (walking on leaves its lane in time)."""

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


@pytest.mark.parametrize(
    ("y0", "vy"), [(-1.0, 0.05), (-2.5, 0.15), (2.5, -0.15), (-1.2, 0.05), (-2.0, 0.1)]
)
def test_a_slow_person_crossing_ahead_is_crossed_in_front_of_not_waited_for(y0, vy):
    # A person crossing the path 2.5 m ahead at 0.05-0.15 m/s: its lane is followed for 15 s
    # after the hold, so every plan walking on ended, 8 steps out, inside it, unsafe held,
    # and the robot stood before the lane until the person had crossed (from y0 = -1.0 at
    # 0.05 m/s: 31 decisions blocked, x = 4 m passed after 66 steps; from -2.5 at 0.15 m/s
    # after 60). Walking straight on leaves the lane before the person comes, so such a plan
    # is no hold there (search_hold._walk_on) and the robot crosses in front, clear of it.
    w = walk([person(2.5, y0, 0.0, vy)], steps=60)
    assert not w.refused, w.refused
    assert w.sole >= 0.0 and w.swing >= 0.0, (w.sole, w.swing)
    states = w.states()
    assert PlannerState.BLOCKED not in states and PlannerState.UNAVOIDABLE not in states
    passed = next(i for i, s in enumerate(w.steps) if s.x > 4.0)
    assert passed <= 32, passed  # 28-30 steps: the pace of the open path


def test_with_walking_on_a_person_coming_down_the_path_is_still_stepped_round():
    # Head-on, walking straight on along the path never leaves the lane, so the robot still
    # steps out of the way (as in the first test here) instead of walking into the person;
    # walking on may put the side step off a little (README: head_on +7 % steps).
    w = walk([person(5.0, 0.0, -0.5 * TOP, 0.0)], steps=60)
    assert w.sole >= 0.0 and w.swing >= 0.0, (w.sole, w.swing)
    assert max(abs(s.y) for s in w.steps) > 0.3


@pytest.mark.parametrize("seed", [108, 155])
def test_a_generated_crowd_the_robot_stood_before_is_walked_through(seed):
    # moving_crowd seeds whose runs were stuck (stalls of 48 and 36 steps: the robot stood
    # before a slow crossing mover's lane, about 0.5 m from everything); walking on now counts
    # as a way out of the lane, and each reaches its end without a long stall or a contact
    from app.sweeps.family import load_sweep
    from app.sweeps.jobs import run_job, sweep_jobs

    jobs = sweep_jobs(load_sweep("moving_crowd"), seed + 1, ("step",), planners=("horizon",))
    row = run_job(next(j for j in jobs if j.seed == seed))
    row = row.get("row", row)
    assert row["reached_end"] and row["collisions"] == 0 and row["falls"] == 0, row
    assert not row["stuck"] and not row["blocked"], row
    assert row["longest_stall_steps"] < 20, row["longest_stall_steps"]
