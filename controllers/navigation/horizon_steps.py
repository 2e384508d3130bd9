"""The footsteps a horizon plan puts on the map, and the command that ends a walk.

:class:`~controllers.navigation.horizon.HorizonPlanner` commits the first of a plan's commands
(:class:`~controllers.navigation.lattice.Lattice`, one per step) and reports the footsteps the
footstep map predicts for all of them (the plan and its backup, drawn by the web preview).
"""

from __future__ import annotations

import math

from controllers.navigation.footstep_map import Footstep, FootstepMap, other_side
from controllers.navigation.lattice import STOP, Lattice
from controllers.navigation.limits import StepLimits

__all__ = ["next_footstep", "plan_footsteps", "stop_command"]


def next_footstep(fmap: FootstepMap, step: Footstep, cmds: Lattice, c: int) -> Footstep:
    """The footstep ``fmap`` predicts after ``step`` for command ``c`` of ``cmds`` (a step in
    place turns by its ``dphi``; a side offset goes towards the swing foot)."""
    dphi = float(cmds.dphi[c])
    if cmds.in_place[c]:
        return fmap.turn_in_place(step, dphi)
    side = float(cmds.signed_side(other_side(step.side))[c])
    return fmap.next(step, dphi, length=float(cmds.length[c]), side=side)


def plan_footsteps(fmap: FootstepMap, step: Footstep, cmds: Lattice) -> tuple[Footstep, ...]:
    """The footsteps ``fmap`` predicts for every command of ``cmds`` in turn, from ``step``."""
    out = []
    for c in range(len(cmds)):
        step = next_footstep(fmap, step, cmds, c)
        out.append(step)
    return tuple(out)


def stop_command(limits: StepLimits, length: float) -> Lattice:
    """At the path's end: a step in place, or, after a step of ``length`` [m] too long to stop
    from (``restart_change``), a shorter step towards one the walker may stop after."""
    if abs(length) <= limits.restart_change:
        return STOP
    slower = math.copysign(abs(length) - 0.95 * limits.max_length_change, length)
    return Lattice.of([(0.0, slower, 0.0, False)])
