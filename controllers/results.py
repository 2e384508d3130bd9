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


class Fallback(StrEnum):
    """Which substitute input was applied when the program had no usable solution."""

    NONE = "none"
    """No fallback: the input is the program's solution (status is optimal)."""
    MAX_BARRIER_MARGIN = "max_barrier_margin"
    """The input within the bounds that maximizes the barrier margin (least violation)."""
    CLOSEST_TO_ZERO = "closest_to_zero"
    """No barrier to protect: the input within the bounds closest to zero."""
