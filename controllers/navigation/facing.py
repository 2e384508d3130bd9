"""The horizon planner's cost to go of a plan's end heading: turning back to the path.

The horizon sees a few steps, and within them turning costs (``turn_weight |dphi|`` a step)
while walking on in any direction gains progress: a robot facing back along its path walked
it backwards (``min_length`` a step, about half the forward speed), and one facing across it
crabbed with side steps, because turning round pays off only beyond the horizon. Measured on
the step model before this cost, started on a 6 m line facing back (+-2.4 or pi rad) the robot
walked backwards for 60 of 60 steps; facing across (+-pi / 2), it covered 2.0-3.8 m in 60
steps instead of 6.

So a plan ending at heading error ``a = |wrap(phi - path heading)|`` (the path's own tangent
where the walking centre projects, not the tracking term's line of sight: that one is lowered
by walking off the path sideways) pays what turning back will cost, in metres of progress
like every cost of the search, or what not turning does, whichever is less:

- turning back: ``B(a) = turn_weight a + l (a - sin a) / max_turn``, the turns' own cost plus
  the progress lost while turning at ``max_turn`` a step at the nominal step ``l``
  (``sum l (1 - cos a_k)`` over the turn, in the continuum);
- not turning: the rest ``L`` of the path walked at the backward step's advance,
  ``L (fwd / |back| - 1)`` (the extra steps times the progress a forward step makes, ``fwd``
  and ``back`` the advance at ``max_length`` and ``min_length``), so that near the path's end
  backing the last few centimetres is still allowed.

``B`` is smooth and small for small ``a`` (``turn_weight a`` plus ``l a^3 / (6 max_turn)``): a
plan that turns away from the path to pass an obstacle pays now for the turn back it will
need, which the horizon's own turn costs count only one way.
"""

from __future__ import annotations

import numpy as np

from controllers.angles import wrap
from controllers.navigation.footstep_map import FootstepMap
from controllers.navigation.limits import StepLimits


def facing_cost(
    heading: np.ndarray,
    path_heading: np.ndarray,
    progress: np.ndarray,
    *,
    fmap: FootstepMap,
    limits: StepLimits,
    turn_weight: float,
    path_end: float,
) -> np.ndarray:
    """The cost to go [m] (the shape of ``heading``) of ending at walking ``heading`` [rad]
    where the path runs at ``path_heading`` [rad] (``nan``: unknown, no cost), at arc length
    ``progress`` [m] of a path ending at ``path_end`` [m] (``inf``: closed) on ``fmap`` within
    ``limits``. (The horizon planner's detour search passes the route field's way and its
    ``-`` distance to the goal, :class:`~controllers.navigation.route.RouteProgress`.)"""
    # (a path heading of nan, no way known, costs nothing)
    a = np.nan_to_num(np.abs(wrap(np.asarray(heading, float) - path_heading)), nan=0.0)
    nominal = fmap.step_length  # the turns are taken at the nominal step
    turn_back = turn_weight * a + nominal * (a - np.sin(a)) / limits.max_turn
    fwd, back = fmap.forward(limits.max_length), -fmap.forward(limits.min_length)
    if fwd <= 0.0 or back <= 0.0:  # no backward walk to compare with
        return turn_back
    slower = fwd / back - 1.0  # what backing a metre costs more than walking it forward
    if slower <= 0.0:  # backing is as fast: facing away costs nothing
        return np.zeros_like(turn_back)
    rest = np.maximum(path_end - np.asarray(progress, float), 0.0)
    return np.minimum(turn_back, rest * slower)
