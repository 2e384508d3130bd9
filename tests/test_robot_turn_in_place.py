"""Turning in place: the planner's way out when no forward step is safe."""

import math

import numpy as np

from robot.biped import Biped


def test_turns_in_place_half_a_turn_and_walks_back():
    biped = Biped()
    biped.reset()
    for _ in range(4):
        td = biped.walk_step(0.0)
    before = td
    # The command is given in double support, so it sets the footstep about to swing: 13
    # in-place steps of 0.25 rad turn 3.25 rad (measured 3.26 rad).
    tds = [biped.walk_step(0.25, in_place=True) for _ in range(13)]
    assert not biped.fallen
    turned = tds[-1].heading - before.heading
    assert abs(turned - 3.25) < 0.1
    # Stepping in place keeps the feet near where they were: every footstep of the turn lies
    # within 0.25 m of the first one (the feet are 0.19 m apart; measured 0.19 m).
    xy = np.array([[t.x, t.y] for t in tds[1:]])
    assert np.max(np.linalg.norm(xy - xy[0], axis=1)) < 0.25
    for _ in range(10):
        td = biped.walk_step(0.0)
    assert not biped.fallen
    # Having turned about pi, the robot now walks back towards -x.
    assert td.x < before.x - 0.6
    assert abs(math.cos(td.heading) + 1.0) < 0.05
