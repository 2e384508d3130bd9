"""The paper mode's one-step decision: eq. 30 solved at one touchdown, and its fallbacks.

:class:`PaperStep` holds what one decision of :class:`~controllers.navigation.planner.
NavigationPlanner` (``PlannerConfig.mode = "paper"``) needs and solves eq. 30 (the D-CLF row of
the path tracker and one D-CBF row per obstacle). With the distance barrier and the exact solver
(the default) eq. 30 is solved globally on the footstep map itself (:meth:`PaperStep.on_map`,
:mod:`controllers.navigation.map_program`: the rows' exact forbidden intervals on the map,
:mod:`controllers.navigation.arc_rows`, and the CLF on the map); otherwise the program with the
footstep linearized in ``dphi`` (eq. 26) is solved (:meth:`PaperStep.linearized`,
:mod:`controllers.navigation.exact` or a reference solver), its solution checked on the map and,
if a barrier fails there, re-linearized about it (``PlannerConfig.relinearize`` times at most).
When no heading passes, the status is ``infeasible`` and a named fallback is applied
(:meth:`PaperStep.fallback`). First, for the linearized programs only, ``"grid_heading"``: the
least-cost heading of a grid over the box whose footstep satisfies every row on the footstep
map, if one does (the linearized rows can miss it). Then, per ``PlannerConfig.fallback``:

- ``"turn_in_place"`` (default): ``"stop"`` (step in place) if a moving obstacle blocks the way
  and that footstep satisfies every barrier row, else ``"turn_in_place"``: step in place turning
  by the smallest turn that satisfies every row and after which some forward step does
  (:func:`controllers.navigation.fallback.best_turn_in_place`); a static scene's state changes,
  so it cannot loop;
- ``"stop"``: step in place if that footstep satisfies every barrier row.

Otherwise ``"max_min_barrier"``: of the headings on a grid over the box and the in-place steps
(turning ones with ``"turn_in_place"``), the one whose next foot has the largest smallest
real-foot barrier value (its footprint disc, not the centre point's grown one) on the footstep
map (it violates a row: there is no choice satisfying them all).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from controllers.navigation.arc_rows import ArcRows
from controllers.navigation.barrier import EllipseBarrier
from controllers.navigation.clf import PathClf
from controllers.navigation.config import Decision, PlannerConfig
from controllers.navigation.distance_barrier import DistanceBarrier
from controllers.navigation.fallback import (
    best_turn_in_place,
    blocked_by_moving,
    grid_heading,
    max_min_barrier,
    row_rhs,
)
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.map_program import MapObjective, solve_on_map
from controllers.navigation.obstacles import Obstacle
from controllers.navigation.paths import PathTracker
from controllers.navigation.problem import NavProblem, NavSolution
from controllers.results import Fallback, Status

__all__ = ["PaperStep"]

_VERIFY_TOL = 1e-9  # accepted violation of a barrier row on the footstep map (relative)


@dataclass(frozen=True)
class PaperStep:
    """One paper-mode decision's inputs (the planner's state at this touchdown).

    Attributes:
        config: parameters.
        fmap: the footstep map at this step's length.
        barrier: the barriers the rows enforce (at the configured barrier point).
        footsteps: the real foot's barriers (ranking ``"max_min_barrier"``).
        clf: the path CLF.
        tracker: the path tracker (already updated to this stance).
        obstacles: the obstacles (as given).
        solver: the linearized program's solver.
        decision: builds the planner's :class:`Decision` from the next footstep, the time [s]
            and the decision's fields (the planner's bookkeeping of the step length).
    """

    config: PlannerConfig
    fmap: FootstepMap
    barrier: EllipseBarrier | DistanceBarrier
    footsteps: EllipseBarrier | DistanceBarrier
    clf: PathClf
    tracker: PathTracker
    obstacles: Sequence[Obstacle]
    solver: Callable[[NavProblem], NavSolution]
    decision: Callable[..., Decision]

    def linearized(
        self, step: Footstep, time: float, problem: NavProblem, now: np.ndarray, common: dict
    ) -> Decision:
        """Eq. 30 with the footstep linearized (eq. 26), solved, checked on the map and
        re-linearized about the solution when a barrier fails there; ``now`` ((K,) ``B_i`` at
        the stance's barrier point) is reused for the re-linearized rows."""
        fmap, bar = self.fmap, self.barrier
        later = time + fmap.step_time
        solve_time, iterations = 0.0, 0
        for _ in range(self.config.relinearize + 1):
            sol = within_box(self.solver(problem), self.config.dphi_max)
            solve_time += sol.solve_time
            iterations += 1
            if sol.status != Status.OPTIMAL:
                break
            nxt = fmap.next(step, sol.dphi)
            # true_margins, with this step's barrier values reused from the rows
            margins = bar.values(bar.where(nxt, fmap), later) - problem.barrier.rhs
            tol = _VERIFY_TOL * (1.0 + np.abs(problem.barrier.rhs).max()) if len(margins) else 0
            if not len(margins) or margins.min() >= -tol:
                return self.decision(
                    nxt,
                    time,
                    dphi=sol.dphi,
                    d=sol.d,
                    active=sol.active,
                    solve_time=solve_time,
                    iterations=iterations,
                    **common,
                )
            # the affine footstep (eq. 26) erred: linearize about this solution and re-solve
            problem = replace(problem, barrier=bar.rows(step, fmap, time, sol.dphi, now=now))
        status = Status.INFEASIBLE if sol.status == Status.OPTIMAL else sol.status
        return self.fallback(step, time, problem, status, solve_time, iterations, common)

    def on_map(self, step: Footstep, time: float, problem: NavProblem, common: dict) -> Decision:
        """Eq. 30 solved globally on the footstep map (:mod:`controllers.navigation.
        map_program`): the barrier rows' exact forbidden intervals on the map's arc of next
        footsteps, the CLF on the map's next footstep; ``problem`` (the linearized program)
        gives the rows' right-hand sides and the fallbacks' reference."""
        fmap, bar = self.fmap, self.barrier
        rows = ArcRows(bar, step, fmap, time, problem.barrier.rhs)
        objective = MapObjective(self.clf, fmap, step, self.tracker, common["V"], self.config.p)
        sol, _ = solve_on_map(objective, rows, self.config.dphi_max)
        sol = within_box(sol, self.config.dphi_max)
        if sol.status == Status.OPTIMAL:  # its rows are checked on the map by the solve
            return self.decision(
                fmap.next(step, sol.dphi),
                time,
                dphi=sol.dphi,
                d=sol.d,
                active=sol.active,
                solve_time=sol.solve_time,
                iterations=1,
                **common,
            )
        return self.fallback(
            step, time, problem, sol.status, sol.solve_time, 1, common, slack=objective.slack
        )

    def fallback(
        self,
        step: Footstep,
        time: float,
        problem: NavProblem,
        status: Status,
        solve_time: float,
        iterations: int,
        common: dict,
        *,
        slack: Callable[[float], float] | None = None,
    ) -> Decision:
        """The configured fallback (:mod:`controllers.navigation.fallback`), named in the
        decision. ``slack`` (the CLF slack on the map) is given when the program was solved on
        the map (:meth:`on_map`): its ``infeasible`` is exact, so no grid heading can pass and
        ``"grid_heading"`` is not tried."""
        fmap, bar = self.fmap, self.barrier
        report = {"status": status, "solve_time": solve_time, "iterations": iterations, **common}
        stay = fmap.next(step, 0.0, stop=True)
        if not len(bar):  # a solver failure without obstacles: nothing to turn away from
            return self.decision(stay, time, stop=True, fallback=Fallback.STOP, **report)
        later = time + fmap.step_time
        stay_ok = (bar.values(bar.where(stay, fmap), later) - row_rhs(bar, fmap, step, time)).min()
        if slack is None:
            slack = lambda x: max(float(problem.clf_value(x)), 0.0)  # noqa: E731
            dphi = grid_heading(
                bar, fmap, step, time, objective=problem.objective, dphi_max=self.config.dphi_max
            )
            if dphi is not None:
                return self.decision(
                    fmap.next(step, dphi),
                    time,
                    dphi=dphi,
                    d=slack(dphi),
                    fallback=Fallback.GRID_HEADING,
                    **report,
                )
        turning = self.config.fallback == Fallback.TURN_IN_PLACE
        moving = np.array([o.moving for o in self.obstacles])
        dmax = self.config.dphi_max
        if stay_ok >= 0.0 and (
            not turning or blocked_by_moving(bar, fmap, step, time, moving=moving, dphi_max=dmax)
        ):
            return self.decision(stay, time, stop=True, fallback=Fallback.STOP, **report)
        if turning:
            turn = best_turn_in_place(bar, fmap, step, time, dphi_max=dmax)
            if turn is not None:
                nxt = fmap.turn_in_place(step, turn)
                return self.decision(
                    nxt, time, dphi=turn, stop=True, fallback=Fallback.TURN_IN_PLACE, **report
                )
        # ranked by the real foot's barrier (the footprint disc about the foot, not the
        # centre point's grown one): the step that keeps the foot farthest out
        dphi, in_place = max_min_barrier(
            self.footsteps, fmap, step, time, dphi_max=dmax, turning=turning
        )
        if in_place:
            return self.decision(
                fmap.turn_in_place(step, dphi),
                time,
                dphi=dphi,
                stop=True,
                fallback=Fallback.MAX_MIN_BARRIER,
                **report,
            )
        return self.decision(
            fmap.next(step, dphi),
            time,
            dphi=dphi,
            d=slack(dphi),
            fallback=Fallback.MAX_MIN_BARRIER,
            **report,
        )


BOX_SLACK = 1e-6
"""[rad] how far outside ``|dphi| <= dphi_max`` a solver's answer may lie and still be taken,
on the box's edge: interior-point solvers meet the box to their tolerance (Clarabel returned
-0.3000000018 rad at ``dphi_max = 0.3``, which the walker refuses beyond its 1e-9 rad)"""


def within_box(sol: NavSolution, dphi_max: float) -> NavSolution:
    """``sol`` with its ``dphi`` on the box ``[-dphi_max, dphi_max]`` when it lies outside by at
    most :data:`BOX_SLACK` [rad]; farther out it is a failed solve (``solver_failure``)."""
    if sol.status != Status.OPTIMAL or abs(sol.dphi) <= dphi_max:
        return sol
    if abs(sol.dphi) > dphi_max + BOX_SLACK:
        return replace(sol, status=Status.SOLVER_FAILURE)
    return replace(sol, dphi=math.copysign(dphi_max, sol.dphi))
