"""Status conventions shared by every optimization-based controller in stepsafe.

A controller never answers an infeasible or failed program with a silent nominal input: its
result carries a :class:`Status` saying what the solver found and a :class:`Fallback` saying
which documented substitute input, if any, was applied instead of the program's solution.
"""

from __future__ import annotations

from enum import StrEnum


class Status(StrEnum):
    """What the solver found for one program."""

    OPTIMAL = "optimal"
    """Solved to the solver's tolerance; the input is the program's minimizer."""
    INFEASIBLE = "infeasible"
    """The constraints cannot all hold (e.g. the barrier row and the input box conflict)."""
    SOLVER_FAILURE = "solver_failure"
    """The solver stopped without an answer (iteration limit, numerical trouble, exception)."""
    BLOCKED = "blocked"
    """No safe step sequence within the horizon makes progress along the path: the planner
    holds a safe stance (a static dead end, a path through an obstacle)."""
    UNAVOIDABLE = "unavoidable"
    """No safe first step exists against the obstacles' predicted motion: the step maximizes
    the time to collision."""


class Fallback(StrEnum):
    """Which substitute input was applied when the program had no usable solution.

    The first three are the CBF-CLF controller's (:mod:`controllers.cbf.program`), the next
    five the paper-mode navigation planner's (:mod:`controllers.navigation.planner`, in the
    order it tries them), the last four the horizon planner's
    (:mod:`controllers.navigation.horizon`). Traces record the value strings.
    """

    NONE = "none"
    """No fallback: the input is the program's solution (status is optimal)."""
    MAX_BARRIER_MARGIN = "max_barrier_margin"
    """The input within the bounds that maximizes the barrier margin (least violation)."""
    CLOSEST_TO_ZERO = "closest_to_zero"
    """No barrier to protect: the input within the bounds closest to zero."""
    GRID_HEADING = "grid_heading"
    """The least-cost heading of a grid over the box that passes every row on the footstep map."""
    STOP = "stop"
    """Step in place holding the heading."""
    TURN_IN_PLACE = "turn_in_place"
    """Step in place turning by the smallest turn after which a forward step passes."""
    MAX_MIN_BARRIER = "max_min_barrier"
    """No choice passes every row: the one with the largest smallest barrier value."""
    DECAY_RELAXED = "decay_relaxed"
    """Horizon planner: no plan keeps the barrier decay ``B_{j+1} >= (1 - gamma) B_{j-1}`` on
    every step; the plan keeps every barrier ``>= 0`` (safe, not decaying)."""
    HOLD = "hold"
    """Horizon planner, blocked: step in place holding the heading (as safe as the best plan)."""
    MAX_TIME_TO_COLLISION = "max_time_to_collision"
    """Horizon planner, unavoidable: the step whose plan violates a barrier latest, then
    least."""
    DETOUR = "detour"
    """Horizon planner, stalled: the path's progress stopped; the plan goes the detour
    field's way round the static obstacles (path tracking off) until the robot is past."""


class PlannerState(StrEnum):
    """What the navigation planner is doing at a touchdown (the trace's ``planner_state``,
    the web status)."""

    TRACKING = "tracking"
    """Following the path; no barrier constrains the plan."""
    EVADING = "evading"
    """A barrier constrains the plan: stepping aside, slowing, backing off or waiting."""
    BLOCKED = "blocked"
    """No safe sequence makes progress: holding a safe stance (``Status.BLOCKED``)."""
    UNAVOIDABLE = "unavoidable"
    """No safe first step exists: maximizing the time to collision (``Status.UNAVOIDABLE``)."""
