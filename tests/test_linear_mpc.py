"""The linearized MPC-DCBF baseline (controllers.navigation.linear_mpc*), the on-map check
(controllers.navigation.map_check) and the bench section comparing them with the planner."""

import json
import math
import re

import numpy as np
import pytest

from app.commands.benches import planner_horizon
from app.commands.cli import main
from controllers.errors import ParameterError
from controllers.navigation.distance import signed_distance
from controllers.navigation.foot import BIPED_FOOT
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.limits import StepLimits
from controllers.navigation.linear_mpc import LinearMpcDcbf
from controllers.navigation.linear_mpc_qp import MpcConfig, linear_margins, objective
from controllers.navigation.map_check import check_on_map, rollout
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle
from controllers.navigation.paths import FunctionPath
from controllers.results import Status

FMAP = FootstepMap()
LINE = FunctionPath("line", x_start=-1.0, x_end=30.0)
OBSTACLES = (
    Obstacle(Ellipse((1.0, 0.05), (0.2, 0.15), 0.3)),
    Obstacle(Ellipse((2.0, -0.6), (0.2, 0.15)), ConstantVelocity((0.0, 0.1))),
    Obstacle(Ellipse((1.6, 0.8), (0.3, 0.1), -0.5), ConstantVelocity((-0.05, -0.05))),
)


def _mpc(backend="clarabel", obstacles=(), horizon=4):
    return LinearMpcDcbf(
        footstep_map=FMAP,
        path=LINE,
        obstacles=obstacles,
        config=MpcConfig(horizon=horizon),
        backend=backend,
    )


def _linear_model_footsteps(lin, u):
    """The linearization's model stepped forward one step at a time (not condensed)."""
    phi, p, out = lin.phi0, np.array(lin.p0, dtype=float), []
    for j, (dphi, length, side) in enumerate(u):
        phi = phi + FMAP.heading_gain * dphi + FMAP.heading_bias
        p = p + lin.a[j] * phi + lin.bl[j] * length + lin.bs[j] * side + lin.c[j]
        out.append((phi, p.copy()))
    return out


@pytest.mark.parametrize("backend", ["cvxpy", "clarabel"])
def test_without_obstacles_the_mpc_walks_onto_the_path_within_the_walkers_limits(backend):
    mpc, limits = _mpc(backend), StepLimits()
    step, t, previous = Footstep(0.0, 0.3, 0.2, "left"), 0.0, FMAP.nominal_length
    turns: list[float] = []
    for _ in range(40):
        plan = mpc.plan(step, t)
        assert plan.status == Status.OPTIMAL
        dphi, length, side = plan.commands[0]
        swing = "right" if step.side == "left" else "left"
        # raises on a command it refuses
        limits.check(dphi, length, side, swing, previous, turns=turns)
        step, t, previous = plan.footsteps[0], t + FMAP.step_time, length
        turns.insert(0, dphi)
    centre = FMAP.centre(step)
    assert abs(centre[1]) < 5e-3  # the line is y = 0
    assert abs(step.heading) < 5e-3
    assert step.x > 40 * 0.12  # it walks on, faster than the nominal 0.10 m steps


def test_among_obstacles_every_committed_command_is_one_the_walker_takes():
    mpc, limits = _mpc("clarabel", OBSTACLES), StepLimits()
    step, t, previous, sides = Footstep(0.0, 0.0, 0.0, "left"), 0.0, 0.0, []
    turns: list[float] = []
    for i in range(25):
        plan = mpc.plan(step, t, previous_length=previous, step_index=i, previous_turns=turns)
        if plan.status != Status.OPTIMAL:
            break
        dphi, length, side = plan.commands[0]
        swing = "right" if step.side == "left" else "left"
        limits.check(dphi, length, side, swing, previous, step=i, turns=turns)
        sides.append(side)
        step, t, previous = plan.footsteps[0], t + FMAP.step_time, length
        turns.insert(0, dphi)
    assert i >= 10  # it planned a while before any infeasible program
    assert max(abs(s) for s in sides) > 1e-3  # near the obstacles it stepped aside


def test_the_linear_model_is_exact_at_the_reference():
    mpc = _mpc(obstacles=OBSTACLES)
    step = Footstep(0.1, -0.05, 0.15, "right")
    mpc.tracker.update(FMAP.centre(step))
    ref = np.array([[0.1, 0.12, 0.0], [-0.2, 0.08, 0.05], [0.3, 0.05, 0.0], [0.0, 0.1, -0.03]])
    lin = mpc.linearize(step, 0.0, ref, previous_length=0.1)
    feet = rollout(FMAP, step, ref)
    for (phi, p), foot in zip(_linear_model_footsteps(lin, ref), feet, strict=True):
        assert phi == pytest.approx(foot.heading, abs=1e-12)
        np.testing.assert_allclose(p, foot.position, atol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_its_solution_satisfies_the_linearized_dcbf_rows_and_both_back_ends_agree(seed):
    rng = np.random.default_rng(seed)
    step = Footstep(0.0, float(rng.uniform(-0.2, 0.2)), float(rng.uniform(-0.3, 0.3)), "left")
    plans = {}
    for backend in ("cvxpy", "clarabel"):
        mpc = _mpc(backend, OBSTACLES, horizon=5)
        for i in range(3):  # the third call is linearized about a shifted previous plan
            plan = mpc.plan(step, 0.45 * i)
        assert plan.status == Status.OPTIMAL
        plans[backend] = (mpc, plan)
    mpc, plan = plans["clarabel"]
    lin, u = plan.linearization, plan.commands
    # the rows by hand: h_lin(p_{j+1}) >= (1 - gamma) h_lin(p_j), h_lin(p_0) the true h now
    before = lin.h0
    for j, (_, p) in enumerate(_linear_model_footsteps(lin, u)):
        after = lin.normals[j] @ p + lin.offsets[j]
        assert np.all(after - (1.0 - mpc.config.gamma) * before >= -1e-7)
        before = after
    assert linear_margins(mpc.setup, lin, u).min() >= -1e-7
    assert lin.h0 == pytest.approx(mpc.h(step.position, 0.9))
    # the DPP program (states as variables) and the condensed QP are one program
    cvx_plan = plans["cvxpy"][1]
    np.testing.assert_allclose(cvx_plan.linearization.ref, lin.ref, atol=1e-5)
    np.testing.assert_allclose(cvx_plan.commands, u, atol=1e-5)
    assert cvx_plan.objective == pytest.approx(plan.objective, rel=1e-6, abs=1e-8)
    assert objective(mpc.setup, lin, u) == pytest.approx(plan.objective, rel=1e-9, abs=1e-12)


def test_a_stance_inside_an_obstacle_is_infeasible_not_a_step():
    wall = (Obstacle(Ellipse((0.05, 0.0), (0.3, 0.3))),)
    plan = _mpc("clarabel", wall).plan(Footstep(0.0, 0.0, 0.0, "left"), 0.0)
    assert plan.status == Status.INFEASIBLE
    assert plan.commands is None and plan.footsteps == ()
    assert _mpc("cvxpy", wall).plan(Footstep(0.0, 0.0, 0.0, "left"), 0.0).status == (
        Status.INFEASIBLE
    )


def test_a_reference_of_the_wrong_shape_is_refused():
    with pytest.raises(
        ParameterError, match=re.escape("reference = (3, 3): must have shape (4, 3)")
    ):
        _mpc().plan(Footstep(0.0, 0.0, 0.0, "left"), 0.0, reference=np.zeros((3, 3)))
    with pytest.raises(
        ParameterError, match=re.escape("MpcConfig.horizon = 0: must be an int >= 1")
    ):
        MpcConfig(horizon=0)
    with pytest.raises(ParameterError, match=re.escape("obstacles[1] = 3: an Obstacle")):
        _mpc(obstacles=(OBSTACLES[0], 3))


def _brute_sole_distance(obstacle, step, t, n=60):
    """Least signed distance of a grid of points covering the sole (an upper bound of the
    exact one, within the grid spacing)."""
    u = np.linspace(-0.5, 0.5, n)
    local = np.stack(np.meshgrid(u * BIPED_FOOT.length, u * BIPED_FOOT.width), -1).reshape(-1, 2)
    c, s = math.cos(step.heading), math.sin(step.heading)
    pts = local @ np.array([[c, s], [-s, c]]) + step.position
    e = obstacle.ellipse_at(t)
    return float(signed_distance(pts, np.array(e.center), np.array(e.semi_axes), e.yaw).min())


def test_the_map_check_flags_a_plan_whose_sole_lands_on_an_obstacle():
    start = Footstep(0.0, 0.0, 0.0, "left")
    commands = np.tile([0.0, 0.1, 0.0], (4, 1))
    feet = rollout(FMAP, start, commands)
    # an obstacle moving onto the third footstep by the time it lands
    target = feet[2].position
    mover = Obstacle(
        Ellipse((target[0] + 0.5, target[1]), (0.05, 0.05)), ConstantVelocity((-0.5 / 1.35, 0.0))
    )
    check = check_on_map([mover], start, feet, 0.0, FMAP.step_time, radius=0.1, gamma=0.3)
    assert check.collides and check.unsafe
    assert check.sole[2] < 0.0 and check.sole[:2].min() > 0.0
    assert check.sole[2] == pytest.approx(_brute_sole_distance(mover, feet[2], 1.35), abs=5e-3)
    # the same plan with the obstacle staying where it started is safe
    still = Obstacle(mover.ellipse)
    safe = check_on_map([still], start, feet, 0.0, FMAP.step_time, radius=0.1, gamma=0.3)
    assert not safe.unsafe and safe.sole.min() > 0.0


def test_the_map_check_flags_a_dcbf_violation_without_a_collision():
    start = Footstep(0.0, 0.0, 0.0, "left")
    feet = rollout(FMAP, start, np.tile([0.0, 0.16, 0.0], (3, 1)))
    # ahead, clear of every sole, but approached faster than (1 - gamma) allows
    ahead = Obstacle(Ellipse((0.75, 0.0), (0.1, 0.3)))
    check = check_on_map([ahead], start, feet, 0.0, FMAP.step_time, radius=0.14, gamma=0.1)
    h = [signed_distance(f.position, np.array([0.75, 0.0]), np.array([0.1, 0.3])) - 0.14
         for f in (start, *feet)]  # fmt: skip
    expected = [h[j + 1] - 0.9 * h[j] for j in range(3)]
    np.testing.assert_allclose(check.dcbf, expected, atol=1e-12)
    assert not check.collides and check.dcbf_violated and check.unsafe
    assert min(expected) < 0.0


def test_the_bench_compares_the_planner_and_the_baseline_on_the_map(capsys):
    assert main(["bench", "planner", "--quick", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert "by_k" in result and "exact_growth_10_to_1000" in result  # the existing figures
    section = result["horizon_comparison"]
    assert section["horizon"] == planner_horizon.default_horizon()
    assert set(section["by_case"]) == {
        f"{m}_k{k}" for m in ("static", "moving") for k in (1, 10, 100)
    }
    available = planner_horizon.horizon_available()
    assert section["horizon_mode_available"] is available
    for row in section["by_case"].values():
        assert (row["horizon"] is not None) is available
        for name in ("paper", "mpc_cvxpy", "mpc_clarabel"):
            r = row[name]
            assert r["median_us"] > 0 and r["p99_us"] >= r["median_us"]
            assert r["first_unsafe_fraction"] <= r["unsafe_fraction"] <= 1.0
            assert (
                max(r["collision_fraction"], r["dcbf_violation_fraction"]) <= (r["unsafe_fraction"])
            )
            assert sum(r["statuses"].values()) == 5
        for name in ("mpc_cvxpy", "mpc_clarabel"):
            assert (row[name]["ratio_to_horizon"] is None) is not available
            # the two back ends solve the same program: the same answers on the map
        assert row["mpc_cvxpy"]["statuses"] == row["mpc_clarabel"]["statuses"]
        assert row["mpc_cvxpy"]["unsafe_fraction"] == row["mpc_clarabel"]["unsafe_fraction"]
    planner_horizon.report(section)
    printed = capsys.readouterr().out
    assert "planner vs linearized MPC-DCBF baseline (N = " in printed
    for case in section["by_case"]:
        assert f"{case:<11} mpc_cvxpy " in printed
    assert "target horizon_10x_faster_than_mpc_cvxpy: " in printed


def test_the_bench_refuses_a_bad_horizon_with_one_line(capsys):
    assert main(["bench", "planner", "--horizon", "0"]) == 2
    assert capsys.readouterr().err == "stepsafe: error: --horizon = 0: must be in [1, 50]\n"
