"""How a run ended, from its trace: stalls, and whether a stall was *stuck* or *blocked*.

A *stall* is a stretch of touchdowns ``i .. j`` over which the best path progress so far grew by
less than ``eps`` [m] (:func:`stalls`); one of ``min_steps`` footsteps or more is a long stall.
Issue 14 asks the planner to report ``blocked`` where no safe sequence makes progress and to
hold a safe stance, instead of oscillating in place. So a long stall is

- *blocked* when the planner reported ``planner_state = "blocked"`` at more than half of the
  stall's touchdowns (it knew, and said so, for most of the wait);
- *stuck* otherwise (a stall without that report: oscillating, turning in place, waiting
  silently).

A run is ``blocked`` when one of its long stalls was blocked, or when it ended short of the
path's end with the planner reporting blocked at its last decision (the step budget ran out
while it held); it is ``stuck`` when one of its long stalls was not blocked. The two are
independent: a run with two long stalls can be both.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np

BLOCKED = "blocked"
STATES = ("tracking", "evading", "blocked", "unavoidable")
"""the trace's ``planner_state`` values (``controllers.results.PlannerState``)"""


def stalls(progress: Sequence[float], eps: float) -> list[tuple[int, int]]:
    """The maximal stalls ``(i, j)`` (touchdown indices, ``i <= j``): for each ``j`` the
    earliest ``i`` with ``best[j] - best[i] < eps`` [m], ``best`` the running maximum of
    ``progress`` [m], kept when no later ``j`` has the same ``i`` (the stall ends there)."""
    best = np.maximum.accumulate(np.asarray(progress, dtype=float)) if len(progress) else []
    out: list[tuple[int, int]] = []
    i = 0
    for j in range(len(best)):
        while best[j] - best[i] >= eps:  # best is non-decreasing: i only moves forward
            i += 1
        if out and out[-1][0] == i:
            out[-1] = (i, j)  # the stall from i goes on
        else:
            out.append((i, j))
    return out


def longest_stall(progress: Sequence[float], eps: float) -> int:
    """Longest stall ``j - i`` [footsteps] (0 for no touchdown)."""
    return max((j - i for i, j in stalls(progress, eps)), default=0)


def stall_outcome(
    progress: Sequence[float], states: Sequence[str], reached_end: bool, *, eps: float, steps: int
) -> dict[str, Any]:
    """``stuck``, ``blocked``, ``longest_stall_steps`` and the number of touchdowns in each
    planner state (``tracking_steps`` .. ``unavoidable_steps``) of a run whose touchdowns had
    path ``progress`` [m] and ``planner_state`` ``states`` (empty: no decision); a long stall
    is one of ``steps`` footsteps or more."""
    if len(progress) != len(states):
        raise ValueError(f"{len(progress)} progress values for {len(states)} states")
    stuck = blocked = False
    for i, j in stalls(progress, eps):
        if j - i < steps:
            continue
        reported = sum(s == BLOCKED for s in states[i : j + 1])
        if 2 * reported > j - i + 1:
            blocked = True
        else:
            stuck = True
    decided = [s for s in states if s]
    if not reached_end and decided and decided[-1] == BLOCKED:
        blocked = True
    counts = Counter(states)
    return {
        "stuck": stuck,
        "blocked": blocked,
        "longest_stall_steps": longest_stall(progress, eps),
        **{f"{s}_steps": counts.get(s, 0) for s in STATES},
    }
