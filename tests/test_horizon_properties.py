"""Properties of one horizon decision on random scenes (hypothesis): a committed step that is
not reported unavoidable is clear of every obstacle by the exact sole and swing checks; a
decision is reported unavoidable only when no first step of the lattice has a safe plan
(itself followed by steps in place); every command passes ``StepLimits.check``."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from controllers.navigation.config import PlannerConfig
from controllers.navigation.footprint import sole_distance, swing_distance
from controllers.navigation.footstep_map import Footstep, FootstepMap, other_side
from controllers.navigation.horizon import HorizonPlanner
from controllers.navigation.lattice import STOP, Lattice
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle
from controllers.navigation.paths import FunctionPath
from controllers.navigation.search import beam_search
from controllers.navigation.search_data import UNSAFE
from controllers.results import Status

FMAP = FootstepMap(error_bound=0.01)
LIMITS = StepLimits()
PATH = FunctionPath("line", x_start=-5.0, x_end=20.0)


@st.composite
def scenes(draw):
    n = draw(st.integers(1, 4))
    obstacles = []
    for _ in range(n):
        c = (draw(st.floats(0.2, 1.5)), draw(st.floats(-0.8, 0.8)))
        axes = (draw(st.floats(0.05, 0.4)), draw(st.floats(0.05, 0.4)))
        e = Ellipse(c, axes, draw(st.floats(-3.0, 3.0)))
        if draw(st.booleans()):
            v = (draw(st.floats(-0.5, 0.5)), draw(st.floats(-0.5, 0.5)))
            obstacles.append(Obstacle(e, ConstantVelocity(v)))
        else:
            obstacles.append(Obstacle(e))
    start = Footstep(0.0, draw(st.floats(-0.1, 0.1)), draw(st.floats(-0.4, 0.4)), "left")
    previous = draw(st.sampled_from([0.0, 0.05, 0.1, LIMITS.max_length]))
    return obstacles, start, previous


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenes())
def test_a_committed_step_is_clear_unless_reported_unavoidable(scene):
    obstacles, start, previous = scene
    other = FMAP.next(start, 0.0, stop=True)
    if any(sole_distance(o, f, 0.0) < 0.0 for o in obstacles for f in (start, other)):
        return  # the robot must start clear
    planner = HorizonPlanner(
        PlannerConfig(horizon=4), footstep_map=FMAP, limits=LIMITS, obstacles=obstacles, path=PATH
    )
    planner.prime(previous=other, length=previous, first=previous == 0.0)
    dec = planner.decide(start, 0.0, PATH.tracker())
    length = 0.0 if dec.stop else dec.length
    LIMITS.check(
        dec.dphi,
        length,
        dec.side,
        other_side(start.side),
        previous,
        step=0 if previous == 0.0 else None,
    )
    t1 = FMAP.step_time
    nxt = dec.next_step
    clear = min(
        min(sole_distance(o, nxt, t1), swing_distance(o, other, nxt, 0.0, t1)) for o in obstacles
    )
    if dec.status != Status.UNAVOIDABLE:
        assert clear >= 0.0, (dec, clear)
        return
    # unavoidable: no lattice first step has a safe plan of steps in place after it
    planner.prime(previous=other, length=previous, first=previous == 0.0)
    problem = planner.build_problem(start, 0.0, FMAP.centre(start)[0] + 5.0)
    root = planner.start(problem, start)
    fine = planner.lattices()[0]
    n = problem.depth
    rows = [fine] + [STOP.take(np.zeros(len(fine), int))] * n
    _, out = beam_search(problem, root, start.side, (STOP, STOP), 0, extra=rows)
    assert np.all(out.final.tier >= UNSAFE)


def test_the_lattice_holds_only_commands_within_the_box():
    planner = HorizonPlanner(
        PlannerConfig(dphi_max=0.2), footstep_map=FMAP, limits=LIMITS, obstacles=(), path=PATH
    )
    for lat in planner.lattices():
        assert isinstance(lat, Lattice) and np.all(np.abs(lat.dphi) <= 0.2 + 1e-12)
