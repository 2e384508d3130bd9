"""The walker's step limits reach the planner from one place and are enforced everywhere."""

import dataclasses
import math
from importlib import resources

import numpy as np
import pytest

from app.runs.session import BipedWalker, StepWalker
from app.scenes.scene import SceneError, load_scene, loads_scene
from app.web import edits
from controllers.errors import ParameterError
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.planner import NavigationPlanner, PlannerConfig
from robot.gait_config import GaitConfig

LIMITS = StepLimits()


def test_the_gait_publishes_its_max_turn_and_the_step_model_answers_to_it():
    assert GaitConfig().limits == LIMITS
    assert GaitConfig(max_turn=0.25).limits == StepLimits(max_turn=0.25)
    assert StepWalker(FootstepMap()).limits == GaitConfig().limits


@pytest.mark.parametrize("bad", [0.0, -0.1, math.nan, math.inf])
def test_bad_limits_are_refused(bad):
    with pytest.raises(
        ParameterError, match=rf"^StepLimits.max_turn = {bad!r}: must be finite and > 0$"
    ):
        StepLimits(max_turn=bad)


def test_the_planner_refuses_a_box_beyond_the_walker_and_accepts_the_edge():
    make = lambda config: NavigationPlanner(  # noqa: E731
        config, footstep_map=FootstepMap(), path=FunctionPath("line"), limits=LIMITS
    )
    planner = make(PlannerConfig(dphi_max=0.3))
    message = r"^PlannerConfig.dphi_max = 0.31: exceeds the walker's max_turn = 0.3$"
    with pytest.raises(ParameterError, match=message):
        make(PlannerConfig(dphi_max=0.31))
    with pytest.raises(ParameterError, match=message):
        planner.set_config(PlannerConfig(dphi_max=0.31))
    assert planner.config.dphi_max == 0.3


def test_a_scene_beyond_the_walker_is_refused_naming_file_field_and_both_numbers(tmp_path):
    text = resources.files("static_scenes").joinpath("fig5.toml").read_text()
    assert "dphi_max = 0.3" in text
    bad = tmp_path / "scene.toml"
    bad.write_text(text.replace("dphi_max = 0.3", "dphi_max = 0.5"))
    with pytest.raises(SceneError) as err:
        load_scene(bad)
    assert str(err.value) == f"{bad}: planner.dphi_max = 0.5: exceeds the walker's max_turn = 0.3"
    edge = loads_scene(text.replace("dphi_max = 0.3", "dphi_max = 0.30"))
    assert edge.planner.dphi_max == 0.3


def test_a_gui_edit_beyond_the_walker_is_refused():
    with pytest.raises(edits.EditError) as err:
        edits.SetParameters(dphi_max=0.5).config(PlannerConfig(), LIMITS)
    assert str(err.value) == "PlannerConfig.dphi_max = 0.5: exceeds the walker's max_turn = 0.3"
    new = edits.SetParameters(dphi_max=0.25).config(PlannerConfig(), LIMITS)
    assert new.dphi_max == 0.25


def test_the_biped_refuses_a_turn_beyond_its_limit_instead_of_clamping_it():
    walker = BipedWalker()
    biped = walker.biped
    assert walker.limits == biped.limits == GaitConfig().limits
    k = biped.gait.k
    committed = biped.gait.steps[k + 1]
    with pytest.raises(ParameterError) as err:
        biped.command(-0.35)
    assert str(err.value) == (
        "dphi = -0.35: must be within the turn limit 0.3 rad at length 0.1 m "
        "(max_turn = 0.3 up to 0.1 m, fast_turn = 0.1 at 0.145 m)"
    )
    assert biped.gait.steps[k + 1] is committed  # the refused command changed nothing
    biped.command(0.29)  # before the swing starts: sets the footstep about to swing
    turned, stance = biped.gait.steps[k + 1], biped.gait.steps[k]
    assert turned.yaw == stance.yaw + (0.29 + biped.stride.beta())


def test_a_fixed_step_length_is_admitted_within_the_walker_and_refused_beyond():
    limits = GaitConfig().limits
    limits.admit(
        PlannerConfig(mode="paper", step_length=limits.max_length, dphi_max=limits.fast_turn)
    )
    limits.admit(PlannerConfig(mode="paper", step_length=0.05))
    with pytest.raises(ParameterError) as err:
        limits.admit(PlannerConfig(mode="paper", step_length=0.15))
    assert str(err.value) == (
        "PlannerConfig.step_length = 0.15: outside the walker's [min_length, max_length] = "
        "[-0.07, 0.145] m"
    )
    with pytest.raises(ParameterError) as err:
        limits.admit(PlannerConfig(mode="paper", step_length=0.145, dphi_max=0.3))
    assert str(err.value) == (
        "PlannerConfig.dphi_max = 0.3: exceeds the walker's turn limit 0.1 rad at "
        "step_length = 0.145 m"
    )
    zero = r"^PlannerConfig.step_length = 0.0: must be in \(0, 10\]$"
    with pytest.raises(ParameterError, match=zero):
        PlannerConfig(mode="paper", step_length=0.0)


def test_a_scene_with_a_step_length_beyond_the_walker_exits_2_naming_both_numbers(tmp_path, capsys):
    from app.commands.cli import main

    text = resources.files("static_scenes").joinpath("fig5.toml").read_text()
    good = tmp_path / "fast.toml"
    good.write_text(text.replace("dphi_max = 0.3", "dphi_max = 0.1\nstep_length = 0.13"))
    assert load_scene(good).planner.step_length == 0.13
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("dphi_max = 0.3", "dphi_max = 0.1\nstep_length = 0.15"))
    assert main(["scene", "check", str(bad)]) == 2
    assert capsys.readouterr().err.strip() == (
        f"stepsafe: error: {bad}: planner.step_length = 0.15: outside the walker's "
        "[min_length, max_length] = [-0.07, 0.145] m"
    )


def test_scene_check_prints_the_walkers_published_limits(capsys):
    from app.commands.cli import main

    path = str(resources.files("static_scenes").joinpath("fig5.toml"))
    assert main(["scene", "check", path]) == 0
    out = capsys.readouterr().out.splitlines()
    lines = GaitConfig().limits.describe()
    assert out[-len(lines) :] == [f"  {line}" for line in lines]
    assert "  max_length = 0.145 m: longest forward step length" in out
    assert len(lines) == len(dataclasses.fields(StepLimits))  # every limit, once


def test_the_planner_commands_the_fixed_length_and_predicts_with_it():
    fmap = FootstepMap(step_length=0.1064, length_gain=0.99, side_gain=0.98)
    config = PlannerConfig(mode="paper", step_length=0.13, dphi_max=0.1)
    planner = NavigationPlanner(
        config, footstep_map=fmap, path=FunctionPath("sine", amplitude=0.5), limits=LIMITS
    )
    step, lengths = Footstep(0.0, 0.0, 0.0, "left"), []
    for k in range(6):
        dec = planner.decide(step, fmap.step_time * k)
        lengths.append(dec.length)
        # the predicted footstep is the walker's map at the commanded length
        assert dec.next_step == fmap.next(step, dec.dphi, length=dec.length)
        step = dec.next_step
    # from standing within restart_change (0.1 m), then the fixed length
    assert lengths == [0.1, 0.13, 0.13, 0.13, 0.13, 0.13]
    planner.reset()
    assert planner.decide(Footstep(0.0, 0.0, 0.0, "left"), 0.0).length == 0.1
    nominal = NavigationPlanner(
        PlannerConfig(mode="paper"), footstep_map=fmap, path=FunctionPath("line")
    )
    dec = nominal.decide(Footstep(0.0, 0.0, 0.0, "left"), 0.0)
    assert dec.length is None and nominal.footstep_map is fmap
    assert dec.next_step == fmap.next(Footstep(0.0, 0.0, 0.0, "left"), dec.dphi)


def test_a_side_step_right_after_a_long_step_is_refused_and_one_step_later_accepted():
    # The rhythm the MuJoCo falls shared: 0.145 m steps alternating with ~0.09 m side steps.
    lim = StepLimits()
    with pytest.raises(ParameterError) as err:
        lim.check(0.0, 0.08, 0.08, "left", 0.12)
    assert str(err.value) == (
        "side = 0.08: must be 0 after a step of 0.12 m (side steps only after steps up to "
        "side_length = 0.08 m)"
    )
    lim.check(0.0, 0.09, 0.0, "left", 0.145)  # slowing down first is fine
    lim.check(0.0, 0.08, 0.08, "left", 0.08)  # and a side step after a step up to side_length
    with pytest.raises(ParameterError, match=r"^side = 0.08: must be 0 after a step of 0.09 m"):
        lim.check(0.0, 0.08, 0.08, "left", 0.09)  # the stress runs' 0.09-0.10 m side steps
    lim.check(0.0, -0.01, -0.08, "right", -0.07)


def test_the_biped_refuses_a_side_step_after_a_long_step_and_walks_it_after_a_short_one():
    biped = BipedWalker().biped
    lim = biped.limits

    def outward() -> float:  # towards the next swing foot, the other one than the stance's
        stance = biped.gait.steps[biped.gait.k].side
        return lim.max_side if stance == "right" else -lim.max_side

    for _ in range(lim.first_side_step):
        biped.walk_step(0.0, length=0.06)
    for length in (0.12, lim.max_length, 0.09):  # within max_length_change a step
        biped.walk_step(0.0, length=length)
    with pytest.raises(ParameterError) as err:
        biped.walk_step(0.0, length=0.08, side=outward())
    assert str(err.value) == (
        f"side = {outward()!r}: must be 0 after a step of 0.09 m (side steps only after steps "
        "up to side_length = 0.08 m)"
    )
    assert biped.walk_step(0.0, length=0.08) is not None
    assert biped.walk_step(0.0, length=0.08, side=outward()) is not None
    assert not biped.fallen


def test_a_long_step_waits_until_the_two_turns_before_it_are_within_its_turn_limit():
    # The fresh-seed slips: 0.145 m steps within two steps of 0.26-0.3 rad turns.
    lim = StepLimits()
    with pytest.raises(ParameterError) as err:
        lim.check(0.0, 0.145, 0.0, "left", 0.11, turns=(0.03, 0.256))
    assert str(err.value) == (
        "length = 0.145: must be at most 0.1099 m after turns of 0.03, 0.256 rad (the turn "
        "limit at a step's length, 0.1 rad here, binds the settle_steps = 2 turns before it)"
    )
    assert lim.longest_after((0.03, 0.256)) == pytest.approx(0.1099)
    lim.check(0.0, 0.1099, 0.0, "left", 0.11, turns=(0.03, 0.256))
    lim.check(0.0, 0.145, 0.0, "left", 0.11, turns=(0.03, 0.1, 0.3))  # the third is past
    lim.check(0.0, 0.145, 0.0, "left", 0.11, turns=(-0.1, 0.1))
    assert lim.longest_after(()) == lim.max_length
    assert lim.turn_limit(lim.longest_after((0.2,))) == pytest.approx(0.2)


def test_the_biped_refuses_a_long_step_right_after_a_large_turn():
    biped = BipedWalker().biped
    lim = biped.limits
    biped.walk_step(0.3, length=0.1)
    assert biped.commanded_turns() == [0.3, 0.0]
    with pytest.raises(ParameterError) as err:
        biped.walk_step(0.0, length=0.145)
    assert str(err.value).startswith("length = 0.145: must be at most 0.1 m after turns of 0.3, ")
    assert biped.walk_step(0.0, length=0.1) is not None  # one calm step is not yet enough
    with pytest.raises(ParameterError):
        biped.walk_step(0.0, length=0.145)
    assert biped.walk_step(0.0, length=0.1) is not None
    assert biped.walk_step(0.0, length=lim.max_length) is not None
    assert not biped.fallen


def _walk_checked(planner, fmap, step, steps, turns, switch=None, *, until_end=False):
    """Up to ``steps`` decisions from ``step`` (standing), each command checked against the
    walker's limits with the true previous length and ``turns`` (filled in, latest first);
    ``switch``: {k: config} set before step k; ``until_end``: stop after the stop at the
    path's end. Returns the commanded lengths [m] and the last decision."""
    lengths, previous = [], 0.0
    for k in range(steps):
        if switch and k in switch:
            planner.set_config(switch[k])
        dec = planner.decide(step, fmap.step_time * k)
        length = fmap.nominal_length if dec.length is None else dec.length  # None: nominal
        length = 0.0 if dec.stop else length
        swing = "right" if step.side == "left" else "left"
        LIMITS.check(dec.dphi, length, dec.side, swing, previous, step=k, turns=turns)
        previous, lengths = length, [*lengths, length]
        turns.insert(0, dec.dphi)
        step = dec.next_step
        if until_end and dec.reached_end and dec.stop:
            break
    return lengths, dec


def test_a_paper_mode_edit_to_a_long_step_waits_for_the_turns_to_settle():
    # A 0.3 rad turn at a corner, then an edit to 0.145 m (dphi_max 0.1): the planner
    # approaches the new length within the length change and the settle rule, so the walker
    # takes every command (it refuses 0.145 m within two steps of a 0.3 rad turn).
    fmap = FootstepMap()
    path = PolylinePath([(0.0, 0.0), (0.3, 0.0), (0.3, 3.0)])
    planner = NavigationPlanner(
        PlannerConfig(mode="paper", step_length=0.1, dphi_max=0.3),
        footstep_map=fmap,
        path=path,
        limits=LIMITS,
    )
    turns: list[float] = []
    switch = {4: PlannerConfig(mode="paper", step_length=0.145, dphi_max=0.1)}
    lengths, _ = _walk_checked(planner, fmap, Footstep(0.0, 0.0, 0.0, "left"), 10, turns, switch)
    assert turns[-4] == pytest.approx(0.3)  # the corner's turn, right before the edit
    assert lengths == [0.1] * 6 + [0.145] * 4


def test_a_paper_mode_fallback_after_a_long_fixed_step_slows_down_instead_of_stopping():
    # At a fixed 0.145 m step before a wall the paper mode's fallback steps in place; the
    # walker cannot stop from 0.145 m (restart_change 0.10 m), so the planner takes the
    # slower step it accepts, and says so (the step's length), instead of a refused stop.
    fmap = FootstepMap()
    planner = NavigationPlanner(
        PlannerConfig(mode="paper", step_length=0.145, dphi_max=0.1),
        footstep_map=fmap,
        path=FunctionPath("line", x_end=6.0),
        obstacles=[Obstacle(Ellipse((2.0, 0.0), (0.3, 0.8)))],
        limits=LIMITS,
    )
    step, previous, turns, slowed = Footstep(0.0, 0.0, 0.0, "left"), 0.0, [], 0
    for k in range(30):
        dec = planner.decide(step, fmap.step_time * k)
        length = 0.0 if dec.stop else dec.length
        swing = "right" if step.side == "left" else "left"
        LIMITS.check(dec.dphi, length, 0.0, swing, previous, step=k, turns=turns)
        slowed += previous == 0.145 and dec.fallback != "none"
        if dec.stop:
            assert dec.next_step == fmap.turn_in_place(step, dec.dphi)
        else:
            assert dec.next_step == fmap.next(step, dec.dphi, length=dec.length)
        previous = length
        turns.insert(0, dec.dphi)
        step = dec.next_step
    assert slowed  # the fallback came right after a full-length step


def test_a_switch_to_the_horizon_mode_mid_run_keeps_the_walkers_rules_on_the_steps_before():
    # The paper mode turns 0.3 rad a step round a corner, then the scene switches to the
    # horizon planner, which wants the longest step on the straight after it: its first
    # commands must respect the turns and the length the paper mode commanded (primed), and
    # so must the paper mode's after a switch back (at a fixed 0.145 m).
    fmap = FootstepMap()
    path = PolylinePath([(0.0, 0.0), (0.2, 0.0), (0.2, 8.0)])
    planner = NavigationPlanner(
        PlannerConfig(mode="paper", step_length=0.1, dphi_max=0.3),
        footstep_map=fmap,
        path=path,
        limits=LIMITS,
    )
    turns: list[float] = []
    switch = {
        5: PlannerConfig(mode="horizon"),
        12: PlannerConfig(mode="paper", step_length=0.145, dphi_max=0.1),
    }
    lengths, _ = _walk_checked(planner, fmap, Footstep(0.0, 0.0, 0.0, "left"), 16, turns, switch)
    timeline = turns[::-1]
    assert timeline[3:5] == pytest.approx([0.3, 0.3])  # the corner, right before the switch
    assert max(lengths[5:12]) == pytest.approx(LIMITS.max_length)  # the horizon hurried on
    assert lengths[-1] == pytest.approx(0.145)


def test_a_switch_to_a_fixed_step_after_the_horizons_step_back_goes_through_zero():
    # Backing off from a person coming head-on (-0.07 m steps), then a switch to the paper
    # mode at a fixed 0.05 m: the approach is 0, then 0.05 m (it was -0.01 m, a fixed-length
    # map the planner refused with a ParameterError, which ends a run or pauses the web app).
    fmap = FootstepMap()
    planner = NavigationPlanner(
        PlannerConfig(mode="horizon"),
        footstep_map=fmap,
        path=FunctionPath("line", x_end=8.0),
        obstacles=[Obstacle(Ellipse((1.6, 0.0), (0.3, 0.3)), ConstantVelocity((-0.3, 0.0)))],
        limits=LIMITS,
    )
    turns: list[float] = []
    switch = {3: PlannerConfig(mode="paper", step_length=0.05, dphi_max=0.3)}
    lengths, _ = _walk_checked(planner, fmap, Footstep(0.0, 0.1, 0.0, "left"), 6, turns, switch)
    assert lengths[:3] == pytest.approx([-0.07] * 3)
    assert lengths[3:] == pytest.approx([0.0, 0.05, 0.05])


def test_an_edit_back_to_the_nominal_step_approaches_it_within_the_length_change():
    # A fixed 0.01 m step, then the nominal one (step_length omitted): 0.07 m, then the
    # nominal 0.10 m (it commanded 0.10 m at once, which the walker refuses).
    fmap = FootstepMap()
    planner = NavigationPlanner(
        PlannerConfig(mode="paper", step_length=0.01, dphi_max=0.3),
        footstep_map=fmap,
        path=FunctionPath("line", x_end=8.0),
        limits=LIMITS,
    )
    turns: list[float] = []
    switch = {3: PlannerConfig(mode="paper", dphi_max=0.3)}
    lengths, _ = _walk_checked(planner, fmap, Footstep(0.0, 0.1, 0.0, "left"), 6, turns, switch)
    nominal = fmap.nominal_length
    assert lengths == pytest.approx([0.01, 0.01, 0.01, 0.07, nominal, nominal])


@pytest.mark.parametrize(
    ("dphi", "want", "status"),
    [
        (-0.30000000176502273, -0.3, "optimal"),  # Clarabel's answer the walker refused
        (0.3 + 1e-7, 0.3, "optimal"),
        (0.2, 0.2, "optimal"),
        (0.3 + 1e-3, None, "solver_failure"),  # not a tolerance: a failed solve
    ],
)
def test_a_solvers_answer_just_outside_the_box_is_taken_on_its_edge(dphi, want, status):
    import numpy as np

    from controllers.navigation.paper_mode import within_box
    from controllers.navigation.problem import NavSolution

    sol = within_box(NavSolution(dphi, 0.0, 0.0, "optimal", np.zeros(0, bool), 0.0), 0.3)
    assert sol.status == status
    if want is not None:
        assert sol.dphi == want  # exactly the edge: the walker takes it
        LIMITS.check(sol.dphi, 0.1, 0.0, "right", 0.1)


def test_a_planner_primed_with_a_step_the_walker_cannot_take_is_refused_naming_it():
    from controllers.navigation.horizon import HorizonPlanner

    planner = HorizonPlanner(
        PlannerConfig(),
        footstep_map=FootstepMap(),
        limits=LIMITS,
        obstacles=[],
        path=FunctionPath("line"),
    )
    with pytest.raises(
        ParameterError,
        match=r"^HorizonPlanner.prime turns = \(-0.3000001, 0.1\): must be turns the walker "
        r"takes, within max_turn = 0.3 rad$",
    ):
        planner.prime(previous=None, length=0.1, first=False, turns=(-0.3000001, 0.1))
    with pytest.raises(ParameterError, match=r"^HorizonPlanner.prime length = 0.2: must be"):
        planner.prime(previous=None, length=0.2, first=False)


def test_a_switch_to_the_horizon_after_nominal_steps_knows_their_length():
    # Nominal paper-mode steps (0.10 m, step_length omitted), then the horizon planner with a
    # person coming head-on: it backs off, but only as fast as the walker slows from 0.10 m
    # (primed with the nominal step's length; it was primed with 0 and stepped back at once).
    fmap = FootstepMap()
    planner = NavigationPlanner(
        PlannerConfig(mode="paper", dphi_max=0.3),
        footstep_map=fmap,
        path=FunctionPath("line", x_end=8.0),
        obstacles=[Obstacle(Ellipse((2.0, 0.0), (0.3, 0.3)), ConstantVelocity((-0.3, 0.0)))],
        limits=LIMITS,
    )
    turns: list[float] = []
    switch = {3: PlannerConfig(mode="horizon")}
    lengths, _ = _walk_checked(planner, fmap, Footstep(0.0, 0.1, 0.0, "left"), 7, turns, switch)
    assert lengths[:3] == pytest.approx([fmap.nominal_length] * 3)
    assert min(lengths[3:]) < 0.0  # it did back off


def test_a_fixed_long_step_slows_down_to_stop_at_the_paths_end():
    # At a fixed 0.12 m step the path's end is a stop the walker refuses from 0.12 m
    # (restart_change 0.10 m): the planner takes the slower step first (the planner fuzz
    # found it stopping at once).
    fmap = FootstepMap()
    planner = NavigationPlanner(
        PlannerConfig(mode="paper", step_length=0.12, dphi_max=0.2),
        footstep_map=fmap,
        path=FunctionPath("line", x_end=1.0),
        limits=LIMITS,
    )
    start = Footstep(0.0, 0.1, 0.0, "left")
    lengths, dec = _walk_checked(planner, fmap, start, 20, [], until_end=True)
    assert dec.reached_end and dec.stop
    assert lengths[-3:] == pytest.approx([0.12, 0.06, 0.0])


def test_side_allowed_is_what_check_accepts_for_a_straight_side_step():
    # the generators' question (robot.step_map, robot.stress) answered as check() rules it
    rng = np.random.default_rng(3)
    lim = StepLimits()
    seen = set()
    for _ in range(5000):
        previous = float(rng.choice([0.0, 0.05, lim.side_length, 0.09, 0.12]))
        length = float(lim.reachable(previous, rng.uniform(lim.min_length, lim.max_length)))
        step = int(rng.integers(0, 6))
        try:
            lim.check(0.0, length, 0.04, "left", previous, step=step)
            accepted = True
        except ParameterError:
            accepted = False
        assert lim.side_allowed(length, previous, step) == accepted, (length, previous, step)
        seen.add(accepted)
    assert seen == {True, False}
