"""The horizon planner's choice among its candidate plans, and the state it reports.

:func:`choose` ranks every candidate plan of one decision of
:class:`~controllers.navigation.horizon.HorizonPlanner` as the beam ranks them (tier, then cost,
then, among unsafe ones, the latest first violation; :meth:`Stances.score`) and classifies the
pick (``PlannerState``, ``Status``, ``Fallback``). The candidates: the beam's best, the known
plans (the previous plan shifted, warm; stepping in place, hold;
:func:`~controllers.navigation.candidates.known_candidates`) and the local refinements of the
best (:func:`~controllers.navigation.candidates.refinements`). The fallback searches:

- unavoidable: if no candidate is safe, every first step followed by steps in place (stop, back
  off, step aside) is tried too; the pick still unsafe is ``unavoidable``
  (``Fallback.MAX_TIME_TO_COLLISION``);
- blocked: if the decaying plan makes no progress (``progress_epsilon`` [m]) among obstacles,
  the beam searches again with the decay off (``gamma = 1``: ``B' >= 0``); if that progresses
  it is taken (``Fallback.DECAY_RELAXED``), else the state is ``blocked`` and the robot steps in
  place at its heading if that is as safe (``Fallback.HOLD``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from controllers.navigation.footstep_map import Side
from controllers.navigation.lattice import STOP, Lattice
from controllers.navigation.search import Result, beam_search, evaluate
from controllers.navigation.search_data import HELD_UNSAFE, SAFE, UNSAFE, Problem, Stances
from controllers.results import Fallback, PlannerState, Status

__all__ = ["Choice", "choose"]

_HYSTERESIS = 1e-3  # [m of cost] the shifted previous plan is kept unless beaten by this


@dataclass(frozen=True)
class Choice:
    """The picked plan and what the decision reports.

    Attributes:
        result: the search result holding the picked plan.
        index: the plan's index in ``result``'s last batch.
        status, state, fallback: the decision's classification.
        tiers: (C,) every candidate's tier, in candidate order (the beam's best, the known
            plans, the refinements, then any unavoidable backups).
    """

    result: Result
    index: int
    status: Status
    state: PlannerState
    fallback: Fallback
    tiers: np.ndarray


def choose(
    problem: Problem,
    start: Stances,
    side: Side,
    lattices: tuple[Lattice, Lattice],
    *,
    beam: int,
    progress_epsilon: float,
    result: Result,
    known: Result,
    checked: Result,
    names: dict[str, int],
) -> Choice:
    """The plan to commit among the candidates of one decision (see the module docstring):
    ``result`` the beam's, ``known`` the known plans (indexed by ``names``: ``"warm"``,
    ``"hold"``), ``checked`` the refinements; ``start`` the root at stance foot ``side``,
    ``lattices`` the first and later steps' commands, ``beam`` the beam width."""
    n = problem.depth
    # every candidate: (result, index in its last batch), ranked as the beam ranks
    cands = [(result, result.best)]
    cands += [(known, i) for i in range(len(known.final))]
    cands += [(checked, i) for i in range(len(checked.final))]
    if all(int(r.final.tier[i]) >= UNSAFE for r, i in cands):
        # the beam found no safe plan: try every first step followed by steps in place
        # (stop, back off, step aside) before saying unavoidable
        fine = lattices[0]
        rows = [fine] + [STOP.take(np.zeros(len(fine), int))] * n
        backups = evaluate(problem, start, side, rows)
        cands += [(backups, i) for i in range(len(fine))]
    scores = {id(r): r.final.score(problem.progress0) for r, _ in cands}
    keys = [np.array([float(scores[id(r)][j][i]) for r, i in cands]) for j in range(3)]
    tiers, costs = keys[2].astype(int), keys[1]
    pick = int(np.lexsort(keys)[0])
    if "warm" in names:
        w = 1 + names["warm"]
        if tiers[w] <= min(tiers[pick], SAFE) and costs[w] <= costs[pick] + _HYSTERESIS:
            pick = w  # keep the previous plan unless clearly beaten (no dithering)
    chosen, index = cands[pick]
    tier = int(tiers[pick])
    gain = float(chosen.final.progress[index] - problem.progress0)
    status, state, fallback = Status.OPTIMAL, PlannerState.TRACKING, Fallback.NONE
    if result.constrained or tier >= SAFE:
        state = PlannerState.EVADING
    if tier in (SAFE, HELD_UNSAFE):
        fallback = Fallback.DECAY_RELAXED  # (a held-unsafe plan may decay or not)
    if tier >= UNSAFE:
        status, state = Status.UNAVOIDABLE, PlannerState.UNAVOIDABLE
        fallback = Fallback.MAX_TIME_TO_COLLISION
    elif tier <= SAFE and gain <= progress_epsilon and result.constrained:
        # (unconstrained, little progress is the walker turning round a sharp corner)
        # no decaying plan progresses: blocked only if no safe one does either (the decay
        # B' >= (1 - gamma) B forbids entering a channel a few mm wider than the robot at
        # any useful speed); search again with the decay off (gamma = 1: B' >= 0)
        relaxed = result  # (the same search if the decay demoted no step)
        if result.demoted:
            relaxed, _ = beam_search(replace(problem, gamma=1.0), start, side, lattices, beam)
        rf = relaxed.final
        r_gain = float(rf.progress[relaxed.best] - problem.progress0)
        if int(rf.tier[relaxed.best]) <= SAFE and r_gain > progress_epsilon:
            chosen, index = relaxed, relaxed.best
            state, fallback = PlannerState.EVADING, Fallback.DECAY_RELAXED
        else:
            status, state = Status.BLOCKED, PlannerState.BLOCKED
            hold = 1 + names["hold"]
            if tiers[hold] <= tier:
                chosen, index = cands[hold]
                fallback = Fallback.HOLD
    return Choice(chosen, index, status, state, fallback, tiers)
