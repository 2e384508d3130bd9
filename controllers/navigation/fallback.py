"""What an infeasible step of eq. 30 does instead: the planner's named fallbacks, computed.

When no heading in the box satisfies every D-CBF row (the paper assumes this never happens),
:class:`controllers.navigation.planner.NavigationPlanner` takes one of these, all evaluated on the
(nonlinear) footstep map over a grid of ``FALLBACK_GRID`` headings in ``[-dphi_max, dphi_max]``:

- :func:`grid_heading`: a forward heading that satisfies every row on the footstep map where
  the solver's linearized rows found none;
- :func:`blocked_by_moving`: whether waiting in place can help (a moving obstacle blocks);
- :func:`best_turn_in_place`: the in-place turn that satisfies every row and most cheaply
  reopens a safe forward step (a two-step look-ahead);
- :func:`max_min_barrier`: when nothing satisfies the rows, the choice with the largest
  smallest barrier value.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from controllers.navigation.barrier import EllipseBarrier
from controllers.navigation.footstep_map import Footstep, FootstepMap, other_side
from controllers.navigation.turns import barrier_points, next_barrier_points, turned_in_place

FALLBACK_GRID = 121
"""headings tried by the fallbacks (odd: 0 is the middle one)"""

_NEAR = 32  # obstacles bounding the two-step score when there are many more (two_step_scores)
_FULL_UP_TO = 64  # up to this many obstacles two_step_scores takes every one's least margin

_BATCH_VALUES = 1 << 18  # barrier values evaluated at once by best_turn_in_place (2 MB)


def heading_grid(dphi_max: float) -> np.ndarray:
    """(FALLBACK_GRID,) headings over the box [rad]."""
    return np.linspace(-dphi_max, dphi_max, FALLBACK_GRID)


def row_rhs(bar: EllipseBarrier, fmap: FootstepMap, step: Footstep, time: float) -> np.ndarray:
    """(K,) ``(1 - gamma) B_i(p_k)`` at stance ``step`` and time ``time`` [s]."""
    return (1.0 - bar.gamma) * bar.values(bar.where(step, fmap), time)


def blocked_by_moving(
    bar: EllipseBarrier,
    fmap: FootstepMap,
    step: Footstep,
    time: float,
    *,
    moving: np.ndarray,
    dphi_max: float,
) -> bool:
    """Whether an obstacle flagged in ``moving`` (K,) bool violates its row for some forward
    heading of the box: then waiting in place can let it pass."""
    if not moving.any():
        return False
    points = bar.next_points(step, fmap, heading_grid(dphi_max))
    forward = bar.values_grid(points, time + fmap.step_time)
    return bool((forward - row_rhs(bar, fmap, step, time) < 0.0)[:, moving].any())


def best_turn_in_place(
    bar: EllipseBarrier, fmap: FootstepMap, step: Footstep, time: float, *, dphi_max: float
) -> float | None:
    """The ``"turn_in_place"`` heading change [rad], or None if no in-place turn passes.

    Of the in-place turns on the grid whose footstep (:meth:`FootstepMap.turn_in_place`)
    satisfies every row ``B_i(p_{k+1}) >= (1 - gamma) B_i(p_k)``: the smallest after which some
    forward step (the grid, on the footstep map) satisfies every row (of two as small, the one
    with the larger margin); if none does, the one with the largest such margin. ``0`` is not a
    candidate: in front of a static obstacle stepping in place leaves the state as it was (but
    for the stance side) and the same infeasible program would come back.
    """
    grid = heading_grid(dphi_max)
    turns = np.delete(grid, len(grid) // 2)
    now = row_rhs(bar, fmap, step, time)
    later = time + fmap.step_time
    side = other_side(step.side)
    heading, position = turned_in_place(fmap, step, turns)
    b_turned = bar.values_grid(barrier_points(bar, fmap, heading, position, side), later)
    passes = (b_turned - now).min(axis=1) >= 0.0
    # An ok turn beats every larger one, so visit the passing turns by growing |t| and stop
    # after the first magnitude with an ok turn: the rest could not win. Batches of turns
    # (growing, to stop early when an ok turn is near) share one (n, G, K) evaluation.
    order = [i for i in np.argsort(np.abs(turns), kind="stable").tolist() if passes[i]]
    cap = max(2, _BATCH_VALUES // max(1, len(grid) * len(bar)))
    keys: list[tuple[tuple, int]] = []  # (key, -index in turns): ties go to the first turn
    done_at = None  # |t| of the first ok turn
    start, batch = 0, 2
    while start < len(order) and (done_at is None or abs(turns[order[start]]) <= done_at):
        chosen = order[start : start + batch]
        start, batch = start + batch, min(2 * batch, cap)
        points = next_barrier_points(bar, fmap, heading[chosen], position[chosen], side, grid)
        scores = two_step_scores(bar, points, b_turned[chosen], later + fmap.step_time)
        for i, score in zip(chosen, scores, strict=True):
            t = float(turns[i])
            ok, small = score >= 0.0, -abs(t)
            keys.append(((ok, small if ok else score, score if ok else small), -i))
            if ok and done_at is None:
                done_at = abs(t)
    if not keys:
        return None
    return float(turns[-max(keys)[1]])


def two_step_scores(
    bar: EllipseBarrier, points: np.ndarray, b_now: np.ndarray, later: float
) -> list[float]:
    """``max_g min_i (B_i(points[j, g]) - (1 - gamma) b_now[j, i])`` for each of n stances j:
    the best D-CBF margin of a forward step (points (n, G, 2) [m] at time ``later`` [s]) after
    each of n in-place footsteps whose (n, K) barrier values are ``b_now``.

    Up to ``_FULL_UP_TO`` obstacles the least margin over them is
    :meth:`EllipseBarrier.min_margins` (with the distance barrier, a broad phase skips the
    obstacles that cannot be the least). With many more, the (G, K) margins of one stance are
    bounded from above by those of the ``_NEAR`` obstacles of smallest ``b_now`` (a min over
    fewer is larger); only the headings whose bound beats the best exact value so far need all
    K. Min and max are exact, so this is the same float as the full evaluation.
    """
    n, g, _ = points.shape
    scale = 1.0 - bar.gamma
    if len(bar) <= _FULL_UP_TO:
        offset = np.repeat(scale * b_now, g, axis=0)  # (n g, K): stance j's, g times
        least = bar.min_margins(points.reshape(-1, 2), later, offset).reshape(n, g)
        return least.max(axis=1).tolist()
    out = []
    for pts, b in zip(points, b_now, strict=True):
        near = np.argpartition(b, _NEAR)[:_NEAR]
        bound = (bar.values_grid(pts, later, only=near) - scale * b[near]).min(axis=1)
        best = -math.inf
        for j in np.argsort(-bound, kind="stable").tolist():
            if bound[j] <= best:
                break  # every remaining heading's margin is at most its bound
            least = bar.min_margins(pts[j : j + 1], later, scale * b)[0]
            best = max(best, float(least))
        out.append(best)
    return out


def max_min_barrier(
    bar: EllipseBarrier,
    fmap: FootstepMap,
    step: Footstep,
    time: float,
    *,
    dphi_max: float,
    turning: bool,
) -> tuple[float, bool]:
    """``(dphi, in_place)`` whose next footstep has the largest ``min_i B_i`` at the next
    touchdown: of the forward headings of the grid and the in-place steps (turning by each
    grid heading when ``turning``, else only holding the heading). Ties go to the first."""
    grid = heading_grid(dphi_max)
    turns = grid if turning else np.zeros(1)
    points = np.vstack(
        [bar.next_points(step, fmap, grid)]
        + [bar.where(fmap.turn_in_place(step, float(t)), fmap) for t in turns]
    )
    best = int(np.argmax(bar.min_margins(points, time + fmap.step_time, np.zeros(1))))
    if best >= len(grid):
        return float(turns[best - len(grid)]), True
    return float(grid[best]), False


def grid_heading(
    bar: EllipseBarrier,
    fmap: FootstepMap,
    step: Footstep,
    time: float,
    *,
    objective: Callable[[np.ndarray], np.ndarray],
    dphi_max: float,
) -> float | None:
    """The grid heading [rad] of least ``objective`` (eq. 30's, (G,) -> (G,)) among those
    whose next footstep satisfies every row on the footstep map, or None if none does.

    The solver works on rows linearized in ``dphi`` (eq. 26) and re-linearizes a few times; it
    can report infeasible where the footstep map itself has a safe heading. Without this the
    in-place turn that :func:`best_turn_in_place` chose because a forward step would pass
    could be followed by another in-place turn, and so on.
    """
    grid = heading_grid(dphi_max)
    points = bar.next_points(step, fmap, grid)
    ok = bar.min_margins(points, time + fmap.step_time, row_rhs(bar, fmap, step, time)) >= 0.0
    if not ok.any():
        return None
    return float(grid[ok][int(np.argmin(objective(grid[ok])))])
