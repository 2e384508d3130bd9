"""Per-step commands (dphi, length, side): the published limits, the ends of every range,
reversals, stop-and-go, side steps and late commands.

MuJoCo runs are deterministic and short (10-20 steps, a few simulated seconds); the speed
bounds are margins under the values ``stepsafe bench robot`` measured (stated per test).
"""

import dataclasses
import itertools
import math

import pytest

from controllers.errors import ParameterError
from controllers.navigation.limits import StepLimits
from robot.biped import Biped, Touchdown
from robot.gait import GaitConfig
from robot.identified import load_identified
from robot.step_map import random_step_commands, stride_speed, sustained_step_commands


@pytest.fixture(scope="module")
def biped() -> Biped:
    return Biped()


def _walk(biped: Biped, commands) -> list[Touchdown]:
    """Touchdowns (from the initial stance) under ``(dphi, length, side)`` commands; asserts
    no fall."""
    biped.reset()
    tds = [biped.last_touchdown]
    for k, (dphi, length, side) in enumerate(commands):
        td = biped.walk_step(dphi, length=length, side=side)
        assert td is not None, f"fell at step {k}"
        tds.append(td)
    return tds


def _local(a: Touchdown, b: Touchdown) -> tuple[float, float]:
    """Forward and leftward advance [m] from ``a`` to ``b`` in ``b``'s heading frame."""
    c, s = math.cos(b.heading), math.sin(b.heading)
    dx, dy = b.x - a.x, b.y - a.y
    return c * dx + s * dy, -s * dx + c * dy


def _speed(tds: list[Touchdown], start: int = 6) -> tuple[float, float]:
    """Forward and leftward speed [m/s] from touchdown ``start`` to the last of the same foot."""
    end = len(tds) - 1 if (len(tds) - 1 - start) % 2 == 0 else len(tds) - 2
    return stride_speed(tds[start], tds[end])


def test_the_walker_publishes_the_limits_it_enforces(biped):
    lim = biped.limits
    assert lim == dataclasses.replace(StepLimits(), max_turn=GaitConfig().max_turn)
    assert lim.min_length < 0 < lim.max_length
    # the shipped identification was made under the same limits
    assert load_identified().record["limits"] == dataclasses.asdict(lim)
    # the random and sustained commands of identification and bench stay within them
    for make in (random_step_commands, sustained_step_commands):
        commands = make(300, 5, lim)
        previous = 0.0
        for k, (dphi, length, side) in enumerate(commands):
            swing = "right" if k % 2 == 0 else "left"
            turns = commands[k - 1 :: -1, 0] if k else ()
            lim.check(float(dphi), float(length), float(side), swing, previous, step=k, turns=turns)
            previous = length
        # and reach both ends of the length range (the longest after calm turns), stops and
        # side steps
        assert make(1000, 5, lim)[:, 1].max() == lim.max_length
        assert commands[:, 1].min() == lim.min_length
        assert (commands[:, 1] == 0).any() and (commands[:, 2] != 0).any()


def test_commands_outside_the_limits_are_refused_naming_the_limit(biped):
    biped.reset()
    with pytest.raises(
        ParameterError,
        match=r"^length = 0.2: must be in \[min_length, max_length\] = \[-0.07, 0.145\] m$",
    ):
        biped.command(0.0, length=0.2)
    with pytest.raises(
        ParameterError,
        match=r"^length = 0.12: must be within 0.1 m of the previous step's 0 m "
        r"\(max_length_change = 0.06, restart_change = 0.1 from or to length 0\)$",
    ):
        biped.command(0.0, length=0.12)
    with pytest.raises(
        ParameterError,
        match=r"^side = -0.05: must be 0 on step 0 from standing \(side steps from step "
        r"first_side_step = 3 on, 0 the first\)$",
    ):
        biped.command(0.0, length=0.05, side=-0.05)
    with pytest.raises(ParameterError, match=r"^dphi = 0.31: must be within the turn limit 0.3"):
        biped.command(0.31)
    with pytest.raises(ParameterError, match=r"^side = 0.09: must be within max_side = 0.08 m$"):
        biped.command(0.0, side=0.09)
    # refused commands change nothing; the limits themselves are accepted
    assert biped.gait.steps[-1].length == pytest.approx(0.1)
    biped.command(0.3, length=0.08)
    biped.walk_step(0.0, length=0.08)
    with pytest.raises(ParameterError, match=r"^side = 0.05: must be 0 on step 1 from standing"):
        biped.command(0.0, length=0.08, side=0.05)
    biped.walk_step(0.0, length=0.08)
    biped.walk_step(0.0, length=0.08)
    # the fourth swing foot is the left one: a right side step would cross the legs
    with pytest.raises(
        ParameterError, match=r"^side = -0.01: must point towards the swing foot \(left: side >= 0"
    ):
        biped.command(0.0, length=0.08, side=-0.01)
    with pytest.raises(
        ParameterError,
        match=r"^side = 0.05: must be 0 at length 0.13 m "
        r"\(side steps up to side_length = 0.08 m\)$",
    ):
        biped.command(0.0, length=0.13, side=0.05)
    with pytest.raises(
        ParameterError,
        match=r"^side = 0.05: must be 0 with dphi = 0.25 rad \(side steps with \|dphi\| up to "
        r"side_turn = 0.2 rad\)$",
    ):
        biped.command(0.25, length=0.0, side=0.05)
    biped.command(0.2, length=0.0, side=0.08)
    assert StepLimits().turn_limit(0.145) == pytest.approx(0.1)
    assert StepLimits().turn_limit(0.1225) == pytest.approx(0.2)


def test_walks_fastest_and_turning_at_the_longest_step(biped):
    lim = biped.limits
    ramp = [(0.0, 0.08, 0.0), (0.0, 0.14, 0.0)]
    tds = _walk(biped, ramp + [(0.0, lim.max_length, 0.0)] * 18)
    forward, _ = _speed(tds, start=10)
    assert forward > 0.39  # measured 0.409 m/s (bench robot: ranges.fastest; 0.45 s gait 0.311)
    tds = _walk(biped, ramp + [(-lim.fast_turn, lim.max_length, 0.0)] * 12)
    # measured -1.19 rad for the -1.2 commanded (at 0.165 m, no longer allowed: -1.32)
    assert tds[-1].heading == pytest.approx(-12 * lim.fast_turn, abs=0.1)


def test_walks_backward_in_place_and_at_the_largest_turn(biped):
    lim = biped.limits
    tds = _walk(biped, [(0.0, lim.min_length, 0.0)] * 14)
    forward, _ = _speed(tds)
    assert forward < -0.1  # measured -0.12 m/s
    tds = _walk(biped, [(0.0, 0.0, 0.0)] * 10)
    assert abs(_speed(tds)[0]) < 0.03  # measured 0.014 m/s
    for turn in (lim.max_turn, -lim.max_turn):
        tds = _walk(biped, [(turn, None, 0.0)] * 10)
        assert tds[-1].heading == pytest.approx(10 * turn, abs=0.15)


def test_walks_side_stepping_at_the_largest_turn_and_turning_in_place(biped):
    """The ends of the side-step ranges together (max_side at side_length with side_turn, both
    ways) and turning in place at max_turn: no fall, turning as commanded."""
    lim = biped.limits
    commands = [(0.0, lim.side_length, 0.0)] * lim.first_side_step
    for k in range(lim.first_side_step, 16):
        outward = -1.0 if k % 2 == 0 else 1.0  # right swing on even steps
        turn = lim.side_turn if (k // 4) % 2 else -lim.side_turn
        commands.append((turn, lim.side_length, outward * lim.max_side))
    tds = _walk(biped, commands)
    realized = tds[-1].heading - tds[lim.first_side_step].heading
    # measured 0.588 rad for 0.6 commanded, and 4.004 rad turning in place for 4.0
    assert realized == pytest.approx(sum(c[0] for c in commands[lim.first_side_step :]), abs=0.1)
    biped.reset()
    for _ in range(10):
        assert biped.walk_step(lim.max_turn, in_place=True) is not None
    assert biped.last_touchdown.heading == pytest.approx(10 * lim.max_turn, abs=0.3)


@pytest.mark.parametrize("direction", [-1.0, 1.0])
def test_side_step_sequence_moves_sideways_by_the_side_offset(biped, direction):
    lim = biped.limits
    # right swing on even steps: side steps right there (direction -1) or left on odd ones
    outward = 0 if direction < 0 else 1
    commands = [
        (
            0.0,
            0.0,
            direction * lim.max_side if k % 2 == outward and k >= lim.first_side_step else 0.0,
        )
        for k in range(15)
    ]
    tds = _walk(biped, commands)
    per_pair = _speed(tds, start=2)[1] * 2 * biped.gait.config.step_time
    # measured 0.077 m per side step; the feet never cross (each step lands on its side)
    assert direction * per_pair > 0.06
    for a, b in itertools.pairwise(tds):
        lateral = _local(a, b)[1]
        assert (lateral < -0.1) if a.side == "left" else (lateral > 0.1)


def test_direction_reversals_and_stop_and_go(biped):
    lim = biped.limits
    lengths = [0.08, 0.0, -0.07, -0.01, 0.05, 0.01, 0.0, 0.08, 0.14, 0.145, 0.085, 0.025, -0.035]
    lengths += [-0.07]
    tds = _walk(biped, [(0.0, length, 0.0) for length in lengths])
    for (a, b), length in zip(itertools.pairwise(tds), lengths, strict=True):
        forward = _local(a, b)[0]
        # each step goes the commanded way, within the map's error bound
        assert forward == pytest.approx(length, abs=biped.footstep_map.error_bound + 0.01)
    # every change is within the limits (max_length_change, restart_change to or from 0)
    assert all(lim.reachable(a, b) == pytest.approx(b) for a, b in itertools.pairwise(lengths))


def test_a_command_after_the_deadline_applies_one_step_later(biped):
    biped.reset()
    biped.walk_step(0.0, length=0.1)
    dt = biped.gait.config.control_dt
    deadline = biped.limits.command_deadline
    for _ in range(round(deadline / dt) + 1):
        biped.tick()
    assert biped.command_is_late()
    biped.command(0.0, length=0.05)
    steps = biped.gait.steps
    assert steps[biped.gait.k + 1].length == pytest.approx(0.1)  # already committed
    td = biped.walk_step(0.0, length=0.05)
    assert td is not None
    assert biped.gait.steps[biped.gait.k + 1].length == pytest.approx(0.05)


def test_a_fixed_step_length_scene_walks_faster_on_both_models_within_the_map_bound():
    """fig5 with ``[planner] step_length = 0.145``: both models advance further than at the
    nominal step; each MuJoCo touchdown is within the map's bound of the step model's
    prediction from the one before (the bound is a one-step bound), and the two runs' first
    footsteps agree within it (they then drift apart as one-step errors add up)."""
    from importlib import resources

    import numpy as np

    from app.runs.session import BipedWalker, Session, StepWalker
    from app.scenes.scene import loads_scene
    from controllers.navigation.footstep_map import Footstep

    text = resources.files("static_scenes").joinpath("fig5.toml").read_text()
    fast = loads_scene(text.replace("dphi_max = 0.3", "dphi_max = 0.1\nstep_length = 0.145"))
    nominal = loads_scene(text.replace("dphi_max = 0.3", "dphi_max = 0.1"))
    fmap = load_identified().footstep_map  # the step model with the biped's map

    def run(scene, walker, n=20):
        session = Session(scene, walker=walker, steps=n)
        while not session.done:
            session.step()
        return session.trace.rows

    rows = {
        (name, model): run(scene, StepWalker(fmap) if model == "step" else BipedWalker())
        for name, scene in (("fast", fast), ("nominal", nominal))
        for model in ("step", "mujoco")
    }
    for model in ("step", "mujoco"):
        # measured 0.75 m further (step) and 0.84 m (MuJoCo)
        assert rows["fast", model][-1].x > rows["nominal", model][-1].x + 0.6
        assert not any(r.fallen for r in rows["fast", model])
    assert [r.step_length for r in rows["fast", "mujoco"][:3]] == [0.1, 0.145, 0.145]
    mujoco, step = rows["fast", "mujoco"], rows["fast", "step"]
    for a, b in itertools.pairwise(mujoco):  # measured max 28.2 mm (bound 46.9 mm)
        here = Footstep(a.x, a.y, a.heading, a.side)
        predicted = fmap.next(here, a.dphi, length=a.step_length, side=a.side_step)
        assert math.hypot(predicted.x - b.x, predicted.y - b.y) <= fmap.error_bound
    gap = [math.hypot(a.x - b.x, a.y - b.y) for a, b in zip(mujoco, step, strict=True)]
    # measured 4, 4, 1, 16 mm: the one-step errors add up from the 4th step on
    assert max(gap[:3]) <= fmap.error_bound
    assert np.isfinite(gap).all()


def test_the_stance_foot_does_not_twist_on_the_longest_steps(biped):
    """Held at max_length, the stance foot's yaw change during single support is the same
    every step (the sole's torsional friction, robot/biped.xml): measured s.d. 1.2 mrad over
    22 settled steps; with corner contacts alone 45 mrad (up to 73 mrad), the heading wobble
    no footstep map predicts."""
    import numpy as np

    lim, m, d = biped.limits, biped.model, biped.data
    foot = {side: m.body(f"{side}_foot").id for side in ("left", "right")}

    def yaw(side: str) -> float:
        r = d.xmat[foot[side]]
        return math.atan2(r[3], r[0])

    biped.reset()
    twists, length = [], 0.0
    for k in range(30):
        length = lim.reachable(length, lim.max_length)
        biped.command(0.0, length=length)
        stance, start = biped.gait.steps[biped.gait.k].side, None
        while biped.tick() is None:
            assert not biped.fallen
            if start is None and biped.gait.swing_started():
                start = yaw(stance)
        if k >= 8:
            sign = 1.0 if stance == "left" else -1.0
            twists.append(sign * (yaw(stance) - start))
    assert np.std(twists) < 0.01
