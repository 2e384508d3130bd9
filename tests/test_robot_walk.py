"""The closed-loop biped: walking, turning, stopping, the stride controller and the footstep map.

Every run is deterministic (MuJoCo with fixed commands), so the bounds below are margins over
measured values, stated in each test.
"""

import itertools
import math

import numpy as np
import pytest

from controllers.navigation.footstep_map import FootstepMap
from robot.biped import Biped, Touchdown
from robot.fresh_seeds import fresh_seed_errors
from robot.identified import load_identified
from robot.identify import (
    linearize_capture_point_map,
    linearize_stride_map,
    random_commands,
    run_commands,
)
from robot.step_map import (
    SEQUENCES,
    VALIDATION_SEEDS,
    identify_step_map,
    random_step_commands,
    region_summary,
    run_step_commands,
    step_prediction_errors,
    sustained_step_commands,
)
from robot.stride import StrideController


@pytest.fixture(scope="module")
def biped() -> Biped:
    return Biped()


def test_walks_30_steps_straight_to_the_expected_place(biped):
    first = biped.reset()
    assert first.side == "left"
    tds = run_commands(biped, np.zeros(30))
    assert not biped.fallen
    last = tds[-1]
    assert last.step_index == 30 and last.side == "left"
    # 30 steps of the nominal 0.10 m: the footstep lands within 0.35 m of x = 3 m (measured
    # 3.30 m: the robot overshoots its plan by 10 mm a step, which the identified map's 0.110 m
    # knows) and within 0.1 m of the start line.
    assert abs(last.x - 3.0) < 0.35
    assert abs(last.y - first.y) < 0.1
    assert abs(last.heading) < 0.05
    assert all(0.04 < b.x - a.x < 0.16 for a, b in itertools.pairwise(tds[1:]))


def test_touchdowns_alternate_feet_at_the_step_period(biped):
    biped.reset()
    tds = run_commands(biped, np.zeros(6))
    assert [td.side for td in tds] == ["left", "right"] * 3 + ["left"]
    step_time = biped.gait.config.step_time  # T_ss + T_ds (0.39 s)
    np.testing.assert_allclose(np.diff([td.time for td in tds[1:]]), step_time, atol=1e-6)
    assert isinstance(tds[1], Touchdown)
    assert tds[1].footstep.side == "right"


@pytest.mark.parametrize("dphi", [0.2, -0.1])
def test_turns_by_the_commanded_amount(biped, dphi):
    start = biped.reset()
    tds = run_commands(biped, np.full(20, dphi))
    assert not biped.fallen
    # Starting to walk and turn at once is a transient (measured worst 0.07 rad at 0.2
    # rad/step); from the sixth touchdown on the DLQR keeps the measured heading within
    # 0.03 rad of the desired one (measured worst 0.015 rad).
    for k, td in enumerate(tds):
        error = abs(td.heading - (start.heading + k * dphi))
        assert error < (0.1 if k < 6 else 0.03)
    assert abs(tds[-1].heading - 20 * dphi) < 0.04


def test_without_the_heading_loop_the_robot_does_not_turn_as_commanded(biped):
    biped.reset()
    biped.stride.forced_beta = 0.0  # open loop: the stride controller is off
    tds = run_commands(biped, np.full(20, 0.3))
    biped.stride.forced_beta = None
    assert abs(tds[-1].heading - 6.0) > 0.04


def test_dlqr_closed_loop_is_schur_stable():
    shipped = load_identified()
    assert shipped is not None
    ctrl = StrideController(shipped.stride)
    eig = np.linalg.eigvals(shipped.stride.A - shipped.stride.B @ ctrl.K)
    assert np.all(np.abs(eig) < 1.0)
    assert ctrl.spectral_radius < 0.9


def test_finite_difference_jacobians_agree_for_two_step_sizes(biped):
    a1, b1, _ = linearize_stride_map(biped, eps=0.02)
    a2, b2, _ = linearize_stride_map(biped, eps=0.05)
    assert a1 == pytest.approx(a2, abs=0.03)
    assert b1 == pytest.approx(b2, abs=0.03)
    # Heading is rotation invariant physics and beta sets the landing yaw: both near 1.
    assert 0.9 < a1 < 1.1 and 0.9 < b1 < 1.1


def test_the_gait_damps_capture_point_errors_within_a_step():
    # Why the stride state is the heading only: the CoM rows of the step-to-step map, from
    # velocity kicks of the simulated robot, contract (measured spectral radius 0.28), and a
    # footstep shift moves the next capture point the way it should (d xi_y / d p_y > 0).
    a_xi, b_xi = linearize_capture_point_map(Biped(), points=2)
    assert np.max(np.abs(np.linalg.eigvals(a_xi))) < 0.6
    assert b_xi[1, 1] > 0.1


def test_rollouts_from_a_saved_state_are_bit_identical(biped):
    biped.reset()
    run_commands(biped, [0.1, 0.1])
    state = biped.get_state()
    one = run_commands(biped, [0.2, -0.1])
    biped.set_state(state)
    two = run_commands(biped, [0.2, -0.1])
    assert one == two


def test_stops_in_place_and_restarts(biped):
    biped.reset()
    run_commands(biped, np.full(6, 0.1))
    before = biped.last_touchdown
    stops = []
    for _ in range(6):
        td = biped.walk_step(None)
        assert td is not None
        stops.append(td)
    # Stepping in place: no step moves more than 4 cm along the heading, nor turns.
    for a, b in zip([before, *stops[:-1]], stops, strict=True):
        forward = math.cos(a.heading) * (b.x - a.x) + math.sin(a.heading) * (b.y - a.y)
        assert abs(forward) < 0.04
        assert abs(b.heading - a.heading) < 0.03
    restart = run_commands(biped, np.zeros(8))
    assert not biped.fallen
    moved = math.hypot(restart[-1].x - stops[-1].x, restart[-1].y - stops[-1].y)
    assert moved > 0.6


def test_tick_api_reports_touchdowns(biped):
    biped.reset()
    biped.command(0.1)
    cfg = biped.gait.config  # the first swing starts after start_time
    first = cfg.start_time - cfg.double_support + cfg.step_time
    seen = []
    for _ in range(round((first + 2.5 * cfg.step_time) / cfg.control_dt)):
        td = biped.tick()
        if td is not None:
            seen.append(td)
    assert [td.time for td in seen] == pytest.approx([first + k * cfg.step_time for k in range(3)])
    assert seen[-1].heading == pytest.approx(0.3, abs=0.1)  # start-up transient
    pts = biped.collision_points()
    assert pts.shape == (9, 2)


def test_footstep_map_prediction_error_is_under_the_stored_bound(biped):
    # fresh seeds (identification fitted on 0, bound set on 1-48): random (dphi, l, s)
    fmap = biped.footstep_map
    assert fmap.source.startswith("identified")
    assert load_identified().record["validation_seeds"] == list(VALIDATION_SEEDS)
    for seed in (73, 74):
        commands = random_step_commands(30, seed, biped.limits)
        biped.reset()
        tds = run_step_commands(biped, commands)
        errors = step_prediction_errors(fmap, tds, commands)
        assert errors.max() < fmap.error_bound
        # and the identified map beats the purely kinematic one
        kin = FootstepMap(step_length=0.1, step_width=0.2)
        assert errors.mean() < step_prediction_errors(kin, tds, commands).mean()


def test_footstep_map_bound_record_is_the_tail_level_of_the_identification():
    shipped = load_identified()
    record = shipped.record["error_bound"]
    assert shipped.footstep_map.error_bound == record["bound"] >= record["max"]
    assert shipped.record["validation_seeds"] == list(range(1, 49))
    assert record["n"] == 39_200  # 400 + 400 fit steps, seeds 1-48 of both kinds
    # the fresh seeds (python -m robot.fresh_seeds: 49-72) are neither fitted nor bounded on
    assert not set(range(49, 73)) & {0, *shipped.record["validation_seeds"]}


def test_footstep_map_bound_holds_on_fresh_seeds(biped):
    # The acceptance check on a bounded subset of the fresh seeds 49-72: seeds 70-71 of both
    # kinds, 1,600 steps that neither the fit nor the bound saw (seed 70's random run has the
    # largest error of all 19,200 fresh steps, 46.7 mm), none above the bound.
    result = fresh_seed_errors(biped, (70, 71), 400)
    for kind in SEQUENCES:
        assert result[kind]["regions"]["all"]["n"] == 800
        assert result[kind]["above"] == 0, result[kind]["regions"]["all"]


def _held(lim, length: float, turns: list[float]) -> list[tuple[float, float, float]]:
    return [(turn, length, 0.0) for turn in turns]


def _to(lim, previous: float, target: float) -> list[tuple[float, float, float]]:
    """Straight steps from ``previous`` to ``target`` [m], each as far as the limits allow."""
    out = []
    while abs(previous - target) > 1e-12:
        previous = lim.reachable(previous, target)
        out.append((0.0, previous, 0.0))
    return out


def test_footstep_map_holds_its_bound_on_sustained_longest_steps(biped):
    """Held-out runs that hold the ends of the ranges for many steps (the random runs rarely
    do): the longest step with turns of both signs, a reversal to the most backward step and
    back, stops; and fresh sustained seeds. Every region's error stays within the bound."""
    lim, fmap = biped.limits, biped.footstep_map
    fast, back, turn = lim.max_length, lim.min_length, lim.fast_turn
    commands = [
        *_to(lim, 0.0, fast),
        *_held(lim, fast, [0.0] * 10 + [turn] * 6 + [-turn] * 6 + [turn, -turn] * 4),
        *_to(lim, fast, 0.0),
        *[(0.0, 0.0, 0.0), (0.0, 0.0, 0.0)],  # stop
        *_to(lim, 0.0, fast),
        *_held(lim, fast, [-turn] * 8),
        *_to(lim, fast, back),  # reversal
        *_held(lim, back, [lim.max_turn] * 6 + [-lim.max_turn] * 6),
        *_to(lim, back, 0.0),  # and back
        *_to(lim, 0.0, fast),
        *_held(lim, fast, [0.0] * 10),
    ]
    commands = np.array(commands)
    runs = [commands] + [sustained_step_commands(60, seed, lim) for seed in (41, 42)]
    for run in runs:  # measured max 29.0 / 22.1 / 18.8 mm (bound 46.9 mm)
        biped.reset()
        errors = step_prediction_errors(fmap, run_step_commands(biped, run), run)
        summary = region_summary(errors, run, lim)
        for region, stats in summary.items():
            if stats["n"]:
                assert stats["max"] <= fmap.error_bound, (region, stats)
        # the map knows the long steps: held at max_length the mean error is small
        held = (run[:, 1] == fast) & (np.arange(len(run)) >= 2)
        if held.any():  # measured 12.3 / 12.4 / 9.8 mm (0.13 m at 0.45 s: 7.8 / 5.4 / 6.4 mm)
            assert errors[held].mean() < 0.015


def test_heading_only_map_is_the_nominal_command(biped):
    fmap, step = biped.footstep_map, biped.reset()
    for dphi in (-0.3, 0.0, 0.2):
        nominal = fmap.next(step, dphi, length=fmap.nominal_length, side=0.0)
        assert nominal == fmap.next(step, dphi)


def test_reidentification_agrees_with_the_shipped_map(biped):
    shipped = biped.footstep_map
    fmap, _ = identify_step_map(biped, steps=40, fd_points=2, validation_seeds=())
    assert fmap.step_length == pytest.approx(shipped.step_length, abs=0.005)
    assert fmap.step_width == pytest.approx(shipped.step_width, abs=0.005)
    assert fmap.heading_gain == pytest.approx(shipped.heading_gain, abs=0.05)
    assert fmap.heading_bias == pytest.approx(shipped.heading_bias, abs=0.01)
    assert fmap.length_gain == pytest.approx(shipped.length_gain, abs=0.1)
    assert fmap.side_gain == pytest.approx(shipped.side_gain, abs=0.15)
    assert fmap.step_time == pytest.approx(shipped.step_time, abs=1e-6)


def _pushed(impulse: float, direction: tuple[float, float]) -> bool:
    """Whether the robot survives a 0.2 s pelvis push of ``impulse`` [N s] mid-swing."""
    biped = Biped()
    biped.reset()
    run_commands(biped, np.zeros(6))
    for _ in range(20):
        biped.tick()
    force = impulse / 0.2
    biped.push((force * direction[0], force * direction[1], 0.0), 0.2)
    return all(biped.walk_step(0.0) is not None for _ in range(10))


def test_push_correction_is_idle_when_undisturbed(biped):
    biped.reset()
    shifts = []
    for dphi in random_commands(30, seed=5):
        biped.walk_step(float(dphi))
        shifts.append(biped.foot_shift)
    # the dead band keeps the capture-point correction off in normal walking
    assert sum(1 for s in shifts[4:] if s != (0.0, 0.0)) <= 1


def test_survives_moderate_pushes_and_a_large_one_still_fells_it():
    # bench robot measures the largest survived impulse; here: 12 N s sideways (both ways)
    # and forward survive, 40 N s sideways does not (so the test can fail).
    assert _pushed(12.0, (0.0, 1.0))
    assert _pushed(12.0, (0.0, -1.0))
    assert _pushed(12.0, (1.0, 0.0))
    assert not _pushed(40.0, (0.0, 1.0))
