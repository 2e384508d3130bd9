"""The footstep map's linearization against finite differences of its nonlinear form."""

import math

import numpy as np
import pytest

from controllers.errors import ParameterError
from controllers.navigation.footstep_map import Footstep, FootstepMap


@pytest.mark.parametrize("side", ["left", "right"])
@pytest.mark.parametrize("heading", [0.0, 0.7, -2.5])
def test_affine_matches_central_differences(side, heading):
    fmap = FootstepMap(step_length=0.12, step_width=0.2, heading_gain=1.1, heading_bias=0.01)
    step = Footstep(0.3, -0.2, heading, side)
    for dphi0 in (0.0, 0.2):
        c, g = fmap.affine(step, dphi0)
        eps = 1e-6
        fd = (fmap.next(step, dphi0 + eps).position - fmap.next(step, dphi0 - eps).position) / (
            2 * eps
        )
        np.testing.assert_allclose(g, fd, atol=1e-8)
        np.testing.assert_allclose(c + g * dphi0, fmap.next(step, dphi0).position, atol=1e-12)


def test_next_alternates_sides_and_lands_on_the_correct_side():
    fmap = FootstepMap()
    left = Footstep(0.0, 0.1, 0.0, "left")
    right = fmap.next(left, 0.0)
    assert right.side == "right"
    assert right.y == pytest.approx(0.1 - fmap.step_width)
    assert right.x == pytest.approx(fmap.step_length)
    assert fmap.next(right, 0.0).y == pytest.approx(0.1)


def test_stop_steps_in_place_and_holds_heading():
    fmap = FootstepMap()
    step = Footstep(1.0, 2.0, math.pi / 2, "right")
    nxt = fmap.next(step, 0.3, stop=True)
    assert nxt.heading == step.heading
    assert nxt.x == pytest.approx(1.0 - fmap.step_width)
    assert nxt.y == pytest.approx(2.0)


def test_bad_parameter_is_named():
    with pytest.raises(
        ParameterError, match=r"^FootstepMap.step_time = -1.0: must be in \[0.01, 100\]$"
    ):
        FootstepMap(step_time=-1.0)
    with pytest.raises(
        ParameterError, match=r"^FootstepMap.heading_gain = 1e-300: must be in \[0.001, 10\]$"
    ):
        FootstepMap(heading_gain=1e-300)


@pytest.mark.parametrize("side", ["left", "right"])
def test_turn_in_place_lands_beside_the_stance_foot_across_the_new_heading(side):
    fmap = FootstepMap(step_width=0.19, heading_gain=1.05, heading_bias=0.01)
    step = Footstep(0.4, -1.0, 0.7, side)
    turned = fmap.turn_in_place(step, 0.25)
    phi = 0.7 + 1.05 * 0.25  # the gain applies, the forward-step bias does not
    assert turned.heading == pytest.approx(phi)
    assert turned.side != side
    d = turned.position - step.position
    assert np.linalg.norm(d) == pytest.approx(0.19)
    # purely lateral in the new heading's frame, to the right of a left stance foot
    along = d @ [math.cos(phi), math.sin(phi)]
    across = d @ [-math.sin(phi), math.cos(phi)]
    assert along == pytest.approx(0.0, abs=1e-12)
    assert across == pytest.approx(-0.19 if side == "left" else 0.19)
    # the walking centre turns about the stance foot: half a step width from it
    assert np.linalg.norm(fmap.centre(turned) - step.position) == pytest.approx(0.095)


def test_turn_in_place_by_zero_is_stepping_in_place_and_stop_is_unchanged():
    fmap = FootstepMap(heading_bias=0.02)
    step = Footstep(1.0, 2.0, -0.4, "left")
    assert fmap.turn_in_place(step, 0.0) == fmap.next(step, 0.0, stop=True)
    # the existing call keeps its meaning: stop holds the heading whatever dphi says
    assert fmap.next(step, 0.3, stop=True) == fmap.turn_in_place(step, 0.0)
    assert fmap.next(step, 0.3, stop=True).heading == -0.4


def test_the_map_at_a_length_predicts_what_next_does_with_that_length():
    fmap = FootstepMap(step_length=0.1064, length_gain=0.99, side_gain=0.98, heading_bias=0.01)
    assert fmap.at_length(None) is fmap
    fast = fmap.at_length(0.13)
    step = Footstep(0.3, -0.2, 0.4, "right")
    for dphi in (-0.1, 0.0, 0.07):
        assert fast.next(step, dphi) == fmap.next(step, dphi, length=0.13)
        assert fast.next(step, dphi, length=0.05) == pytest.approx(
            fmap.next(step, dphi, length=0.05)
        )
        c, g = fast.affine(step, dphi)
        c0, g0 = fmap.affine(step, dphi, length=0.13)
        assert np.array_equal(c, c0) and np.array_equal(g, g0)
    assert fast.forward(None) == fmap.forward(0.13) == 0.1064 + 0.99 * 0.03
