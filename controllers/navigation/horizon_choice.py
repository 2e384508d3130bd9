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
  it is taken (``Fallback.DECAY_RELAXED``), else the detour search below is tried, and if that
  finds nothing either the state is ``blocked`` and the robot steps in place at its heading if
  that is as safe (``Fallback.HOLD``). Progress here is counted from the most the robot has
  reached (:attr:`Stall.peak`): before a wall, the map's error drifts a held stance into the
  barrier, the robot steps back, and walking back to where it stood is no progress (with the
  start's progress it flipped between ``evading`` and ``blocked`` every few steps);
- stalled (:class:`Stall`: the path progress did not grow by :data:`STALL_GAIN` in
  :data:`STALL_STEPS` decisions, e.g. a plan that keeps putting its progress off behind steps
  in place, or a hold in a pocket): the *detour search* looks for the way round with path
  tracking off: its progress is the route field's walking distance to its goal, negated
  (:class:`~controllers.navigation.route.RouteProgress`), so the cost is the effort less the
  progress towards the field's goal, a cost-to-go without the tracking term's local minima
  (progress sooner is rewarded, ``Weights.early``; ``gamma = 1``). A safe plan of it that
  brings the walking centre more than ``progress_epsilon`` nearer that goal is taken
  (``Fallback.DETOUR``), and the detour goes on until the path progress passes the stall's best
  by :data:`PAST`. If the cheapest plan gains too little, the safe plan that gains most is
  taken if it gains enough and does not step in place first (a way out of a pocket costs
  more effort than it gains within the horizon; one that puts its gain off would hold), and a
  detour going on keeps its previous plan, shifted, unless a new one is
  :data:`DETOUR_HYSTERESIS` cheaper. It is tried only where the route field sees a way from
  the robot to its goal (:func:`_route_open`), so a static dead end is ``blocked`` exactly
  when the route field sees no way round. Where the field sees a way but the search finds
  none along it, the field's tight cells about the robot are shut (``reroute``,
  :meth:`~controllers.navigation.route_cache.RouteCache.shut`: a diagonal channel barely wider
  than the robot that the footsteps cannot thread) and the search runs once more on the field
  so changed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from controllers.navigation.footstep_map import Side
from controllers.navigation.lattice import STOP, Lattice
from controllers.navigation.route import UNREACHABLE, RouteField, RouteProgress
from controllers.navigation.search import Result, beam_search, evaluate
from controllers.navigation.search_data import HELD_UNSAFE, SAFE, UNSAFE, Problem, Stances
from controllers.results import Fallback, PlannerState, Status

__all__ = ["Choice", "Stall", "choose"]

_HYSTERESIS = 1e-3  # [m of cost] the shifted previous plan is kept unless beaten by this
STALL_STEPS = 6
"""decisions without :data:`STALL_GAIN` of path progress after which the planner is stalled
(2.7 s at the biped's 0.45 s steps)"""
STALL_GAIN = 0.05
"""[m] path progress that counts as moving on, for :class:`Stall`"""
PAST = 0.5
"""[m] a detour goes on until the path progress exceeds the stall's best by this"""
EARLY = 0.2
"""[-] the detour search's reward per step for the gain made so far (``Weights.early``)"""
DETOUR_HYSTERESIS = 0.05
"""[m of cost] a detour's previous plan (shifted) is kept unless a new one is this much cheaper"""
DETOUR_BEAM = 4
"""the detour search keeps this many times the beam (it runs only when stalled)"""


@dataclass
class Stall:
    """The planner's memory of its path progress [m] for the detour search (see the module
    docstring): the best progress so far, decisions since it last grew by
    :data:`STALL_GAIN`, and while a detour goes on the progress that ends it."""

    best: float = -math.inf
    since: int = 0
    until: float | None = None
    peak: float = -math.inf
    """the most path progress reached so far [m] (what ``blocked`` measures a plan's gain from)"""

    def update(self, progress: float) -> None:
        """Record the path progress [m] at a decision."""
        self.peak = max(self.peak, progress)
        if self.until is not None and progress >= self.until:
            self.until = None  # past the stall: back to tracking the path
            self.best, self.since = progress, 0
        elif progress > self.best + STALL_GAIN:
            self.best, self.since = progress, 0
        else:
            self.since += 1

    @property
    def stuck(self) -> bool:
        """Whether the progress did not grow by :data:`STALL_GAIN` in :data:`STALL_STEPS`
        decisions (whatever the plans promised)."""
        return self.since >= STALL_STEPS

    @property
    def stalled(self) -> bool:
        """Whether the detour search leads (stalled, or a detour going on)."""
        return self.until is not None or self.since >= STALL_STEPS

    def detour(self) -> None:
        """A detour is taken: it goes on until the progress passes the best by :data:`PAST`."""
        if self.until is None:
            self.until = self.best + PAST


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
    stall: Stall | None = None,
    reroute: Callable[[np.ndarray], RouteField | None] | None = None,
) -> Choice:
    """The plan to commit among the candidates of one decision (see the module docstring):
    ``result`` the beam's, ``known`` the known plans (indexed by ``names``: ``"warm"``,
    ``"hold"``), ``checked`` the refinements; ``start`` the root at stance foot ``side``,
    ``lattices`` the first and later steps' commands, ``beam`` the beam width; ``stall`` the
    planner's progress memory (None: no detour search); ``reroute`` shuts the route field's
    tight channel at a walking centre [m] when the detour search finds no way along it
    (:meth:`~controllers.navigation.route_cache.RouteCache.shut`; it returns the changed field)."""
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
    searched: list[tuple[Result, int] | None] = []

    # a detour going on keeps to its plan (shifted) unless clearly beaten: re-ranked afresh
    # each decision, the detour flipped between ways out (turning left, then right, stepping
    # forward, then back: static_clutter seed 886 shuffled 36 steps in a channel)
    warm = None
    if stall is not None and stall.until is not None and "warm" in names:
        warm = known.commands(names["warm"])

    def search(p: Problem) -> tuple[Result, int] | None:
        return _detour(p, start, side, lattices, beam, progress_epsilon, warm)

    def way_round() -> tuple[Result, int] | None:
        # the detour search, once per decision
        if not searched:
            searched.append(_way_round(problem, start, search, reroute))
        return searched[0]

    if stall is not None and stall.stalled and tier <= SAFE:
        found = way_round()
        if found is not None:
            stall.detour()
            state = PlannerState.EVADING
            return Choice(*found, Status.OPTIMAL, state, Fallback.DETOUR, tiers)
    # progress is counted from the most reached so far: a plan that only walks back to where
    # the robot already stood (after a step back at a wall it cannot pass) is no progress, so
    # the state stays blocked instead of flipping to evading every other step
    reached = problem.progress0 if stall is None else max(problem.progress0, stall.peak)
    gain = float(chosen.final.progress[index] - reached)
    status, state, fallback = Status.OPTIMAL, PlannerState.TRACKING, Fallback.NONE
    if result.constrained or tier >= SAFE:
        state = PlannerState.EVADING
    if tier in (SAFE, HELD_UNSAFE):
        fallback = Fallback.DECAY_RELAXED  # (a held-unsafe plan may decay or not)
    if tier >= UNSAFE:
        status, state = Status.UNAVOIDABLE, PlannerState.UNAVOIDABLE
        fallback = Fallback.MAX_TIME_TO_COLLISION
    elif tier <= SAFE and (
        (gain <= progress_epsilon and result.constrained) or _dead_end(problem, start, stall)
    ):
        # (unconstrained, little progress is the walker turning round a sharp corner)
        # no decaying plan progresses: blocked only if no safe one does either (the decay
        # B' >= (1 - gamma) B forbids entering a channel a few mm wider than the robot at
        # any useful speed); search again with the decay off (gamma = 1: B' >= 0)
        relaxed = result  # (the same search if the decay demoted no step)
        if result.demoted:
            relaxed, _ = beam_search(replace(problem, gamma=1.0), start, side, lattices, beam)
        rf = relaxed.final
        r_gain = float(rf.progress[relaxed.best] - reached)
        # a relaxed plan that keeps putting its progress off (stepping in place first, each
        # decision again: the robot stuck before a dead end) is no progress
        postponed = stall is not None and stall.stuck
        if int(rf.tier[relaxed.best]) <= SAFE and r_gain > progress_epsilon and not postponed:
            chosen, index = relaxed, relaxed.best
            state, fallback = PlannerState.EVADING, Fallback.DECAY_RELAXED
        elif stall is not None and (found := way_round()):
            stall.detour()
            chosen, index = found
            state, fallback = PlannerState.EVADING, Fallback.DETOUR
        else:
            status, state = Status.BLOCKED, PlannerState.BLOCKED
            hold = 1 + names["hold"]
            if tiers[hold] <= tier:
                chosen, index = cands[hold]
                fallback = Fallback.HOLD
    return Choice(chosen, index, status, state, fallback, tiers)


def _dead_end(problem: Problem, start: Stances, stall: Stall | None) -> bool:
    """Whether the robot is stuck (:attr:`Stall.stuck`) where the route field (of the static
    obstacles) has a free goal but sees no way to it: then a plan's promised progress is no
    progress. Before a wall across the path at ``gamma = 0.6`` the plans ended in a 3 cm step
    after six steps in place, each decision again, and the robot held 55 steps reporting
    ``evading`` (its gain, 3 cm, was above ``progress_epsilon``)."""
    if stall is None or not stall.stuck or problem.route is None or not problem.route.reachable:
        return False  # (no static obstacles, or no free goal: the field cannot tell)
    return not _route_open(problem, start)


def _route_open(problem: Problem, start: Stances) -> bool:
    """Whether the route field sees a way from the robot to its goal: without one the path is
    blocked and the detour search would only inch towards the obstacle (a plan 2 cm nearer a
    wall across the path "gains" 2 cm), so it is not tried."""
    route = problem.route
    if route is None or not route.reachable:
        return False
    here = _centre(start)
    # the robot's own cell may be blocked (it stands nearer an obstacle than the cells' rule
    # lets a centre: a free cell is one the robot fits in with room to spare); the way round
    # then starts from a free cell a short step away
    return bool(np.any(route.detour(here + _NEAR) < UNREACHABLE))


_NEAR = np.vstack(
    [np.zeros((1, 2))]
    + [
        r * np.column_stack((np.cos(a), np.sin(a)))
        for r in (0.05, 0.10, 0.15)
        for a in [np.linspace(0.0, 2.0 * np.pi, 8, endpoint=False)]
    ]
)
"""(25, 2) [m] offsets about the walking centre where :func:`_route_open` looks for the route
field's way round: the centre and rings of 5, 10 and 15 cm (within a step)"""


def _way_round(
    problem: Problem,
    start: Stances,
    search: Callable[[Problem], tuple[Result, int] | None],
    reroute: Callable[[np.ndarray], RouteField | None] | None,
) -> tuple[Result, int] | None:
    """The detour search's plan (``search``: :func:`_detour` on a problem) where the route
    field sees a way round (:func:`_route_open`); if it finds none, the field's tight channel
    here is shut (``reroute``) and the search runs once more on the field so changed."""
    for _ in range(2):
        if not _route_open(problem, start):
            return None
        found = search(problem)
        if found is not None or reroute is None:
            return found
        field = reroute(_centre(start))
        if field is None:
            return None  # (no tight channel here: the field's way is one the search fails)
        problem = replace(problem, route=field)
    return None


def _centre(start: Stances) -> np.ndarray:
    """(2,) [m] the root's walking centre (midway between the feet)."""
    return np.array([0.5 * (start.x[0] + start.ox[0]), 0.5 * (start.y[0] + start.oy[0])])


def _detour(
    problem: Problem,
    start: Stances,
    side: Side,
    lattices: tuple[Lattice, Lattice],
    beam: int,
    epsilon: float,
    warm: Lattice | None = None,
) -> tuple[Result, int] | None:
    """The detour search (module docstring): its best plan if safe and bringing the walking
    centre more than ``epsilon`` [m] nearer the route field's goal, else None; ``warm`` (the
    previous detour plan, shifted) is kept if it still does and costs at most
    :data:`DETOUR_HYSTERESIS` more.

    Its progress is the route field's walking distance to the goal (:class:`RouteProgress`),
    not the path's arc length less the field's detour: the way out of a pocket walks back
    along the path, and the arc length lost there outweighed the detour saved (the field's
    detour is the distance less the straight one to the goal, which grows by less than the arc
    length falls), so every plan ranked below stepping in place and the robot held, blocked,
    with a way round in the field (static_clutter seed 259)."""
    follow = RouteProgress(problem.route)
    p0 = float(follow.progress(_centre(start)[None, :])[0])
    weights = replace(problem.weights, track=0.0, early=EARLY)
    detour = replace(
        problem,
        path=follow,
        progress0=p0,
        route=None,
        gamma=1.0,
        weights=weights,
        path_end=RouteProgress.END,  # the end heading's cost reads the route's way and length
    )
    root = replace(start, progress=np.array([p0]))
    found, _ = beam_search(detour, root, side, lattices, DETOUR_BEAM * beam)
    pick = _way_out(found, p0, epsilon)
    if warm is not None:
        rows = [warm.take(np.array([j])) for j in range(len(warm))]
        again = evaluate(detour, root, side, rows)
        kept = None if _first_in_place(again)[0] else _way_out(again, p0, epsilon)
        if kept is not None and (
            pick is None or _total(kept, p0) <= _total(pick, p0) + DETOUR_HYSTERESIS
        ):
            return kept
    return pick


def _way_out(found: Result, p0: float, epsilon: float) -> tuple[Result, int] | None:
    """The plan of ``found`` the detour takes: its best if safe and gaining more than
    ``epsilon`` [m] on the progress ``p0``; if the best gains too little (effort outweighs a
    slow way out of a pocket), the safe plan that gains most, if it gains enough and does
    not step in place first (one that puts its gain off is no way out); else None."""
    i, fi = found.best, found.final
    if i < 0 or int(fi.tier[i]) > SAFE:
        return None
    if float(fi.progress[i]) - p0 <= epsilon:
        gain = np.where(fi.tier <= SAFE, fi.progress - p0, -np.inf)
        gain[_first_in_place(found)] = -np.inf
        i = int(np.argmax(gain))
        if gain[i] <= epsilon:
            return None
    return found, i


def _total(pick: tuple[Result, int], p0: float) -> float:
    """The plan's cost less its progress from ``p0`` [m] (as the beam ranks safe plans)."""
    found, i = pick
    return float(found.final.cost[i] - (found.final.progress[i] - p0))


def _first_in_place(found: Result) -> np.ndarray:
    """(M,) whether each plan of the last batch of ``found`` steps in place first."""
    first = np.arange(len(found.final.tier))
    for stances, _ in reversed(found.layers[2:]):  # back to the first step's batch
        first = stances.parent[first]
    stances, lattice = found.layers[1]
    return np.asarray(lattice.in_place)[stances.command[first]]
