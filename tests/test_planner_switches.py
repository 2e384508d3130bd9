"""Edits mid-run, as the web app makes them: random planner settings (mode, solver, barrier,
step length, turn box, horizon, beam, hold) switched every few steps among random static and
moving obstacles. Every command must be one the walker takes after the steps really taken, and
no decision or preview may raise (the websocket fuzz found three that did: a solver's turn
just outside the box, a fixed step approached through -0.01 m, the nominal step commanded at
once after a short one)."""

from __future__ import annotations

import dataclasses
import random

import pytest

from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle, Static
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.planner import NavigationPlanner, PlannerConfig

LIMITS = StepLimits()
FMAP = FootstepMap()


def _config(rng: random.Random) -> PlannerConfig:
    mode = rng.choice(["paper", "horizon"])
    kw: dict = {"mode": mode, "dphi_max": rng.choice([0.3, 0.2, 0.1, 0.05, 1e-3])}
    if mode == "paper":
        kw["step_length"] = rng.choice([None, 0.1, 0.145, 0.12, 0.05, 0.01])
        if kw["step_length"] is not None:  # (the planner refuses a box beyond the turn limit)
            kw["dphi_max"] = min(kw["dphi_max"], LIMITS.turn_limit(kw["step_length"]))
        kw["solver"] = rng.choice(["exact", "cvxpy", "clarabel"])
        kw["barrier"] = rng.choice(["distance", "containment"])
    else:
        kw["horizon"] = rng.choice([1, 2, 4, 8])
        kw["beam"] = rng.choice([1, 2, 16])
        kw["hold_steps"] = rng.choice([0, 8])
    return PlannerConfig(**kw)


def _obstacles(rng: random.Random) -> list[Obstacle]:
    out = []
    for _ in range(rng.randint(0, 5)):
        e = Ellipse(
            (rng.uniform(0.5, 4.0), rng.uniform(-0.6, 0.6)),
            (rng.uniform(0.05, 0.3), rng.uniform(0.05, 0.3)),
            rng.uniform(-3.0, 3.0),
        )
        v = (rng.uniform(-0.3, 0.1), rng.uniform(-0.1, 0.1))
        out.append(Obstacle(e, ConstantVelocity(v) if rng.random() < 0.4 else Static()))
    return out


@pytest.mark.parametrize("seed", range(24))
def test_random_edits_mid_run_give_only_commands_the_walker_takes(seed):
    rng = random.Random(seed)
    planner = NavigationPlanner(
        _config(rng),
        footstep_map=FMAP,
        path=FunctionPath("sine", amplitude=0.3, x_end=8.0),
        obstacles=_obstacles(rng),
        limits=LIMITS,
    )
    step, previous, turns, switches = Footstep(0.0, 0.1, 0.0, "left"), 0.0, [], 0
    for k in range(30):
        if rng.random() < 0.25:
            planner.set_config(_config(rng))
            switches += 1
        dec = planner.decide(step, k * FMAP.step_time)
        length = FMAP.nominal_length if dec.length is None else dec.length
        length = 0.0 if dec.stop else length
        swing = "right" if step.side == "left" else "left"
        LIMITS.check(dec.dphi, length, dec.side, swing, previous, step=k, turns=turns)
        if rng.random() < 0.5:  # what the web app's preview asks after an edit
            planner.preview(dec.next_step, (k + 1) * FMAP.step_time, 4)
        previous = length
        turns.insert(0, dec.dphi)
        step = dec.next_step
        if dec.reached_end:
            break
    assert switches  # (every seed edits at least once)


def _wide_config(rng: random.Random) -> PlannerConfig:
    """:func:`_config` with the far ends of the other settings too (decay, margin, cap, hold,
    detour, relinearization)."""
    base = _config(rng)
    kw: dict = {"gamma": rng.choice([None, 1e-3, 0.3, 0.7, 1.0])}
    kw["margin"] = rng.choice([0.0, 0.05, 0.5, 3.0])
    if base.mode == "paper":
        kw["relinearize"] = rng.choice([0, 1, 3])
    else:
        kw["horizon"] = rng.choice([1, 4, 12])
        kw["hold_steps"] = rng.choice([0, 8, 20])
        kw["barrier_cap"] = rng.choice([0.01, 0.5, 5.0])
        kw["speed_uncertainty"] = rng.choice([0.0, 0.1, 2.0])
        kw["detour_weight"] = rng.choice([0.0, 1.0, 100.0])
        kw["progress_epsilon"] = rng.choice([0.0, 0.01, 1.0])
    return dataclasses.replace(base, **kw)


def _path(rng: random.Random):
    r = rng.random()
    if r < 0.3:
        return FunctionPath("sine", amplitude=rng.uniform(0, 1), x_end=rng.uniform(0.2, 6.0))
    if r < 0.5:
        return FunctionPath("line", x_end=rng.uniform(0.05, 6.0))
    points = [(0.0, 0.0)] + [(rng.uniform(-2, 5), rng.uniform(-2, 2)) for _ in range(4)]
    return PolylinePath(tuple(points))


# 44, 73: a fixed 0.12 / 0.145 m step reached the path's end and stopped at once, which the
# walker refuses (2 of seeds 0-79 before the fix; all 80 pass with it)
@pytest.mark.parametrize("seed", [*range(8), 44, 73])
def test_edits_of_settings_paths_and_obstacles_to_the_paths_end_give_walkable_commands(seed):
    rng = random.Random(1000 + seed)
    obstacles = _obstacles(rng)
    planner = NavigationPlanner(
        _wide_config(rng), footstep_map=FMAP, path=_path(rng), obstacles=obstacles, limits=LIMITS
    )
    step, previous, turns = Footstep(0.0, 0.0, rng.uniform(-3, 3), "left"), 0.0, []
    for k in range(30):
        if rng.random() < 0.2:
            planner.set_config(_wide_config(rng))
        if rng.random() < 0.1:
            planner.set_path(_path(rng))
        if rng.random() < 0.1:
            planner.set_obstacles(obstacles[: rng.randint(0, len(obstacles))])
        dec = planner.decide(step, k * FMAP.step_time)
        length = FMAP.nominal_length if dec.length is None else dec.length
        length = 0.0 if dec.stop else length
        swing = "right" if step.side == "left" else "left"
        LIMITS.check(dec.dphi, length, dec.side, swing, previous, step=k, turns=turns)
        if rng.random() < 0.3:
            planner.preview(dec.next_step, (k + 1) * FMAP.step_time, 4)
        previous = length
        turns.insert(0, dec.dphi)
        step = dec.next_step
        if dec.reached_end and dec.stop:
            break
