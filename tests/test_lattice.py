"""The horizon planner's input lattice accepts exactly what the walker's StepLimits.check
accepts."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.errors import ParameterError
from controllers.navigation.lattice import (
    COARSE,
    FINE,
    STOP,
    Lattice,
    admissible,
    admissible_pairs,
    build_lattice,
    forward_lengths,
)
from controllers.navigation.limits import StepLimits


def _accepted(limits, dphi, length, side, swing, previous, first, turns=()) -> bool:
    try:
        limits.check(dphi, length, side, swing, previous, step=0 if first else None, turns=turns)
    except ParameterError:
        return False
    return True


LIMITS = (
    StepLimits(),
    StepLimits(max_turn=0.3, min_length=-0.05, max_length=0.2, max_length_change=0.05),
)


@pytest.mark.parametrize("limits", LIMITS)
@pytest.mark.parametrize("spec", [FINE, COARSE])
def test_every_lattice_command_passes_check_exactly_when_admissible(limits, spec):
    lat = build_lattice(limits, 0.3, spec)
    previous = np.array([0.0, -0.05, 0.02, 0.089, 0.1, 0.13, limits.max_length])
    for first in (False, True):
        mask = admissible(lat, previous, limits, first=first)
        for swing in ("left", "right"):
            side = lat.signed_side(swing)
            for i, prev in enumerate(previous):
                for c in range(len(lat)):
                    length = 0.0 if lat.in_place[c] else lat.length[c]
                    want = _accepted(limits, lat.dphi[c], length, side[c], swing, prev, first)
                    assert mask[i, c] == want, (prev, first, swing, lat.take(np.array([c])))


@pytest.mark.parametrize("spec", [FINE, COARSE])
def test_after_turns_the_lattice_admits_exactly_what_check_accepts(spec):
    # the settle rule: a step's turn limit at its length binds the two turns before it
    limits = StepLimits()
    lat = build_lattice(limits, 0.3, spec)
    turns = np.array([[0.0, 0.0], [0.3, 0.0], [0.0, -0.3], [0.256, 0.1], [-0.1, 0.15], [0.2, 0.2]])
    previous = np.array([0.1, 0.12, 0.145, 0.1, 0.145, 0.11])
    mask = admissible(lat, previous, limits, turns=turns)
    pairs = admissible_pairs(lat.take(np.zeros(len(previous), int)), previous, limits, turns=turns)
    for i, prev in enumerate(previous):
        for c in range(len(lat)):
            length = 0.0 if lat.in_place[c] else lat.length[c]
            side = lat.signed_side("left")[c]
            want = _accepted(limits, lat.dphi[c], length, side, "left", prev, False, turns[i])
            assert mask[i, c] == want, (prev, turns[i], lat.take(np.array([c])))
        want0 = _accepted(limits, lat.dphi[0], lat.length[0], 0.0, "left", prev, False, turns[i])
        assert pairs[i] == want0
    # after a 0.3 rad turn no admitted step is longer than full_turn_length; after calm ones
    # the longest is
    longest = [lat.length[mask[i] & ~lat.in_place].max() for i in range(len(previous))]
    assert longest[1] <= limits.full_turn_length and longest[2] <= limits.full_turn_length
    assert longest[0] == limits.max_length


def test_every_built_command_passes_the_static_rules():
    """A built lattice holds no command the walker refuses after every previous length."""
    limits = StepLimits()
    lat = build_lattice(limits, 0.3, FINE)
    assert admissible(lat, np.linspace(-0.07, 0.165, 50), limits).any(axis=0).all()
    assert np.all(np.abs(lat.dphi) <= 0.3 + 1e-12)
    assert STOP.in_place[0] and STOP.dphi[0] == 0.0


def test_random_commands_pairwise_match_check():
    rng = np.random.default_rng(3)
    limits = StepLimits()
    n = 4000
    lat = Lattice(
        rng.uniform(-0.5, 0.5, n),
        rng.uniform(-0.1, 0.2, n),
        rng.uniform(-0.01, 0.1, n),
        rng.random(n) < 0.2,
    )
    lat = Lattice(lat.dphi, np.where(lat.in_place, 0.0, lat.length), lat.side, lat.in_place)
    prev = rng.choice([0.0, 0.05, 0.1, 0.165, -0.07], n)
    for first in (False, True):
        ok = admissible_pairs(lat, prev, limits, first=first)
        side = lat.signed_side("right")
        for c in range(n):
            want = _accepted(limits, lat.dphi[c], lat.length[c], side[c], "right", prev[c], first)
            assert ok[c] == want


def test_forward_lengths_let_a_full_step_slow_to_a_stop():
    limits = StepLimits()
    for n in (2, 4, 8):
        lengths = forward_lengths(limits, n)
        assert len(lengths) == n and lengths == sorted(lengths)
        assert lengths[-1] == limits.max_length
        slower = [v for v in lengths if abs(v - limits.max_length) <= limits.max_length_change]
        assert min(slower) <= limits.restart_change  # full length -> stoppable in one step
