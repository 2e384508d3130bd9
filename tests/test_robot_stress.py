"""The adversarial command patterns (robot.stress): every command legal, and walked."""

import numpy as np
import pytest

from controllers.navigation.limits import StepLimits
from robot.biped import Biped
from robot.stress import PATTERNS, nearest_legal, stress_run

LIM = StepLimits()


def test_nearest_legal_is_accepted_by_the_limits_for_any_wish():
    rng = np.random.default_rng(0)
    moved = 0
    for _ in range(20_000):
        previous = rng.choice([LIM.min_length, 0.0, LIM.side_length, LIM.max_length, 0.05])
        turns = list(rng.uniform(-LIM.max_turn, LIM.max_turn, LIM.settle_steps))
        if previous > LIM.full_turn_length:  # a long step came only after calm turns
            turns = [min(max(t, -LIM.fast_turn), LIM.fast_turn) for t in turns]
        swing = "left" if rng.uniform() < 0.5 else "right"
        step = int(rng.integers(0, 6))
        wish = (rng.uniform(-1, 1), rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.2))
        got = nearest_legal(LIM, *wish, swing=swing, previous=previous, step=step, turns=turns)
        LIM.check(*got, swing, previous, step=step, turns=turns)
        moved += got != wish
    assert moved > 10_000  # most wishes were outside the limits


def test_nearest_legal_keeps_a_legal_command():
    got = nearest_legal(LIM, 0.1, 0.05, -0.06, swing="right", previous=0.05, step=5, turns=[0.1])
    assert got == pytest.approx((0.1, 0.05, -0.06))


def test_nearest_legal_drops_a_side_step_the_rules_forbid():
    # at length side_length + 1 cm; inward; before first_side_step
    beyond = LIM.side_length + 0.01
    assert (
        nearest_legal(LIM, 0.0, beyond, 0.08, swing="left", previous=beyond, step=5, turns=[])[2]
        == 0.0
    )
    assert (
        nearest_legal(LIM, 0.0, 0.05, 0.08, swing="right", previous=0.05, step=5, turns=[])[2]
        == 0.0
    )
    assert (
        nearest_legal(LIM, 0.0, 0.05, 0.08, swing="left", previous=0.05, step=0, turns=[])[2] == 0.0
    )


@pytest.mark.parametrize("seed", range(len(PATTERNS)))
def test_each_pattern_walks_its_steps_without_a_fall(seed):
    run = stress_run(seed, 24, Biped())
    assert run["pattern"] == PATTERNS[seed]
    assert run["fell"] is None
    assert len(run["errors"]) == len(run["commands"]) == 24
    commands = np.array([c[:3] for c in run["commands"]])
    if run["pattern"] == "crab":  # side steps on one foot's swings
        assert np.count_nonzero(commands[:, 2]) >= 8
    if run["pattern"] == "spin":
        assert sum(c[3] for c in run["commands"]) >= 3  # turns in place
