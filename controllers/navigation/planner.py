"""The step-to-step navigation planner: D-CLF path following with ellipse D-CBFs (eq. 30).

:class:`NavigationPlanner` is the stateful facade: it holds the path tracker, the obstacles,
their barriers and the solver, and at each touchdown :meth:`NavigationPlanner.decide` either
dispatches to the receding-horizon planner (``mode = "horizon"``,
:mod:`controllers.navigation.horizon`) or builds the program of
:mod:`controllers.navigation.problem` (CLF row from the path tracker, one barrier row per
obstacle) and solves it one step ahead (the paper mode, :mod:`controllers.navigation.
paper_mode`: eq. 30 on the footstep map or linearized, eq. 26, and the named fallbacks).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from controllers.errors import check
from controllers.navigation.barrier import EllipseBarrier
from controllers.navigation.clf import PathClf, centre_affine
from controllers.navigation.config import Decision, PlannerConfig
from controllers.navigation.distance_barrier import DistanceBarrier
from controllers.navigation.fallback import best_turn_in_place
from controllers.navigation.footprint import obstacle_speed
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.horizon import HorizonPlanner
from controllers.navigation.inflation import Inflation
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacles import Obstacle
from controllers.navigation.paper_mode import PaperStep
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.problem import NavProblem, NavSolution
from controllers.results import Fallback, Status

__all__ = ["Decision", "Inflation", "NavigationPlanner", "PlannerConfig"]

Path = FunctionPath | PolylinePath


class NavigationPlanner:
    """Stateful planner: holds the path tracker, the inflated obstacles and the solver.

    Args:
        config: parameters.
        footstep_map: the map predicting touchdowns (eq. 25/26).
        path: the desired path.
        obstacles: the obstacles (as given; the planner inflates them, see :attr:`inflation`).
        limits: the walker's step limits; a config whose ``dphi_max`` exceeds them is refused
            (None: no walker to answer to, e.g. a study of the footstep map alone).
    """

    def __init__(
        self,
        config: PlannerConfig,
        *,
        footstep_map: FootstepMap,
        path: Path,
        obstacles: Sequence[Obstacle] = (),
        limits: StepLimits | None = None,
    ) -> None:
        check(isinstance(config, PlannerConfig), "config", config, "a PlannerConfig")
        check(isinstance(footstep_map, FootstepMap), "footstep_map", footstep_map, "FootstepMap")
        check(limits is None or isinstance(limits, StepLimits), "limits", limits, "StepLimits")
        self.footstep_map = footstep_map
        """the map the footsteps are predicted with: the walker's, at this step's length"""
        self._walker_map = footstep_map
        self._previous_length = 0.0  # [m] of the last decision (standing: 0)
        self._turns: tuple[float, ...] = ()  # commanded dphi of the last steps, latest first
        self._steps = 0  # decisions since standing
        self.limits = limits
        self._horizon: HorizonPlanner | None = None
        self.set_path(path)
        self.obstacles = _checked_obstacles(obstacles)
        self.set_config(config)  # builds the solver and the barriers

    # --- state ---------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the progress along the path (the last step's length and the horizon
        planner's previous plan)."""
        self._tracker.reset()
        self._previous_length, self._turns, self._steps = 0.0, (), 0
        if self._horizon is not None:
            self._horizon.reset()

    def set_path(self, path: Path) -> None:
        check(
            isinstance(path, FunctionPath | PolylinePath),
            "path",
            path,
            "a FunctionPath or PolylinePath",
        )
        self.path = path
        self._tracker = path.tracker()
        if self._horizon is not None:
            self._horizon.set_path(path)

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        self.obstacles = _checked_obstacles(obstacles)
        self._rebuild()
        if self._horizon is not None:
            self._horizon.set_obstacles(self.obstacles)

    def set_config(self, config: PlannerConfig) -> None:
        check(isinstance(config, PlannerConfig), "config", config, "a PlannerConfig")
        if self.limits is not None:
            self.limits.admit(config)
            if config.mode == "horizon" and self._horizon is None:  # (before any change)
                self.limits.check_taken(self._previous_length, self._turns, "the previous step")
        self.config = config
        self._clf = PathClf(
            config.c3, heading_weight=config.heading_weight, lookahead=config.lookahead
        )
        self._solver = _make_solver(config.solver)
        self._plan_length()
        self._rebuild()
        if config.mode == "horizon":  # the receding-horizon planner (its own module)
            if self._horizon is None:
                self._horizon = HorizonPlanner(
                    config,
                    footstep_map=self._walker_map,  # it chooses the step lengths itself
                    limits=self.limits,
                    obstacles=self.obstacles,
                    path=self.path,
                )
                # from the paper mode mid-run: the walker's rules on the previous steps hold
                first = self.limits is None or self._steps < self.limits.first_side_step
                self._horizon.prime(
                    previous=None, length=self._previous_length, first=first, turns=self._turns
                )
            else:
                self._horizon.set_config(config)
        else:
            self._horizon = None

    def _plan_length(self) -> float | None:
        """Set :attr:`footstep_map` to the walker's map at this step's length and return it:
        ``config.step_length`` (``None``: the nominal step) approached within the walker's
        per-step length change (``StepLimits.reachable``), ``None`` once it is the nominal
        step. (The approach to the nominal step too: after a fixed 0.01 m step, or the horizon
        planner's, an edit back to the nominal step commanded 0.10 m at once, which the walker
        refuses.)"""
        target = self.config.step_length
        nominal = target is None
        length = target
        # (the horizon planner chooses its lengths itself: its map here stays the nominal one)
        if self.limits is not None and not (nominal and self.config.mode != "paper"):
            if nominal:
                target = self._walker_map.nominal_length
            length = self.limits.reachable(self._previous_length, target)
            # from a step back (the horizon planner's, before a switch to this mode) towards a
            # forward length: through 0 (a fixed-length step is never backward; the walker
            # takes 0 after any step back within restart_change), not -0.01 m (refused)
            if length < 0.0 and abs(self._previous_length) <= self.limits.restart_change:
                length = 0.0
            # a long step only once the turns before it are within its turn limit (never
            # below the previous length: that step met the same rule)
            length = min(length, self.limits.longest_after(self._turns))
            if nominal and length == target:
                length = None
        self._length = length
        self.footstep_map = self._walker_map.at_length(length)
        return length

    def _rebuild(self) -> None:
        inflation = self.inflation
        self.inflated_obstacles = tuple(
            replace(o, ellipse=o.ellipse.inflated(inflation.total)) for o in self.obstacles
        )
        if self.config.barrier == "distance":
            r, w = inflation.total, inflation.centre_offset
            gamma, point = self.config.gamma, self.config.barrier_point
            # a footstep must stay clear of where a moving obstacle goes from the step's start
            # to the next one's end: its pose at the touchdown grown by speed x step_time
            moved = self.footstep_map.step_time * np.array(
                [obstacle_speed(o) for o in self.obstacles]
            )
            self._barrier = DistanceBarrier(
                self.obstacles, radius=r + w + moved, gamma=gamma, point=point
            )
            self._footsteps = DistanceBarrier(self.obstacles, radius=r + moved, gamma=gamma)
            return
        if self.config.barrier_point == "centre":
            # the feet are within step_width / 2 of the centre point: contain that disc too
            w = inflation.centre_offset
            grown = tuple(
                replace(o, ellipse=o.ellipse.inflated(w)) for o in self.inflated_obstacles
            )
        else:
            grown = self.inflated_obstacles
        self._barrier = EllipseBarrier(
            grown, gamma=self.config.gamma, point=self.config.barrier_point
        )
        self._footsteps = EllipseBarrier(self.inflated_obstacles, gamma=self.config.gamma)

    @property
    def inflation(self) -> Inflation:
        """How much every obstacle is grown [m] (:class:`Inflation`): the radius ``total`` of
        the disc about each footstep that must stay clear, and the barriers' extra growth.

        With ``barrier="distance"`` the footsteps keep ``dist(p, E) >= total`` (exact), a
        moving obstacle's radius grown by its speed x ``step_time`` (``motion``: the largest
        such); with ``"containment"`` they stay out of the :attr:`inflated_obstacles`, ellipses
        containing ``E`` grown by ``total`` (also kept for drawing).
        """
        if self._horizon is not None:
            return self._horizon.inflation
        return Inflation.of(self.config, self.footstep_map, self.obstacles)

    @property
    def tracker(self):
        return self._tracker

    # --- the program -----------------------------------------------------------------------
    def build_problem(
        self,
        step: Footstep,
        time: float,
        dphi0: float = 0.0,
        *,
        centre: np.ndarray | None = None,
        now: np.ndarray | None = None,
    ) -> NavProblem:
        """Eq. 30 at stance ``step`` and time ``time`` [s], footstep linearized about ``dphi0``.

        Uses the tracker's current progress (``decide`` updates it first). ``centre``
        ((2,) ``fmap.centre(step)`` [m]) and ``now`` ((K,) ``B_i`` at the stance's barrier
        point at ``time``) may be passed when the caller has them already.
        """
        fmap, bar = self.footstep_map, self._barrier
        centre = fmap.centre(step) if centre is None else centre
        line = centre_affine(fmap, step)  # the CLF's, and a centre-point barrier's at dphi0 = 0
        shared = bar.point == "centre" and dphi0 == 0.0
        return NavProblem(
            clf=self._clf.rows(step, fmap, self._tracker, centre=centre, line=line),
            barrier=bar.rows(step, fmap, time, dphi0, affine=line if shared else None, now=now),
            dphi_max=self.config.dphi_max,
            p=self.config.p,
        )

    def barrier_values(self, step: Footstep, time: float) -> np.ndarray:
        """(K,) ``B_i`` of the barriers the planner enforces, at ``step``'s barrier point
        (its centre-line point or the foot, per ``barrier_point``) and time ``time`` [s]; in
        horizon mode the sole's barrier (:meth:`HorizonPlanner.barrier_values`)."""
        if self._horizon is not None:
            return self._horizon.barrier_values(step, time)
        return np.atleast_1d(
            self._barrier.values(self._barrier.where(step, self.footstep_map), time)
        )

    def true_margins(self, step: Footstep, time: float, dphi: float) -> np.ndarray:
        """(K,) D-CBF margins ``B_i(p_{k+1}) - (1 - gamma) B_i(p_k)`` on the footstep map."""
        fmap, bar = self.footstep_map, self._barrier
        nxt = bar.where(fmap.next(step, dphi), fmap)
        now = bar.values(bar.where(step, fmap), time)
        return bar.values(nxt, time + fmap.step_time) - (1.0 - bar.gamma) * now

    def decide(self, step: Footstep, time: float) -> Decision:
        """The heading change for the step starting at touchdown ``step``, time ``time`` [s]."""
        check(math.isfinite(time), "time", time, "must be finite")
        check(
            math.isfinite(step.x) and math.isfinite(step.y) and math.isfinite(step.heading),
            "step",
            step,
            "position and heading must be finite",
        )
        if self._horizon is not None:
            dec = self._horizon.decide(step, time, self._tracker)
            self._remember(dec.dphi, 0.0 if dec.stop or dec.length is None else dec.length)
            return dec
        self._plan_length()
        fmap, bar = self.footstep_map, self._barrier
        centre = fmap.centre(step)
        here = self._tracker.update(centre)
        common = {
            "V": self._clf.value(step, fmap, here),
            "error": here.error,
            "progress": here.progress,
        }
        if self._tracker.reached_end:  # stop, or slow down towards a stop the walker takes
            previous = self._previous_length
            dec = self._decision(
                fmap.next(step, 0.0, stop=True), time, stop=True, reached_end=True, **common
            )
            return self._slowed(dec, step, time, previous)
        now = bar.values(centre if bar.point == "centre" else step.position, time)
        problem = self.build_problem(step, time, centre=centre, now=now)
        paper = PaperStep(
            config=self.config,
            fmap=fmap,
            barrier=bar,
            footsteps=self._footsteps,
            clf=self._clf,
            tracker=self._tracker,
            obstacles=self.obstacles,
            solver=self._solver,
            decision=self._decision,
        )
        previous = self._previous_length
        if self.config.barrier == "distance" and self.config.solver == "exact":
            dec = paper.on_map(step, time, problem, common)
        else:
            dec = paper.linearized(step, time, problem, now, common)
        return self._slowed(dec, step, time, previous)

    def _slowed(self, dec: Decision, step: Footstep, time: float, previous: float) -> Decision:
        """``dec``, or, when it steps in place (a fallback, or the stop at the path's end)
        after a step of ``previous`` [m] too long for the walker to stop from
        (``restart_change``), the slower step the walker takes instead
        (``StepLimits.reachable`` towards 0, at the fallback's ``dphi``): at a fixed 0.145 m
        step the paper mode's stop was refused by the biped (a traceback-free error that ended
        the run) and taken silently by the step model. The trace shows the step's length; the
        status and fallback stay the fallback's."""
        lim = self.limits
        if not dec.stop or lim is None or abs(previous) <= lim.restart_change + 1e-9:
            return dec
        length = lim.reachable(previous, 0.0)
        dphi = float(np.clip(dec.dphi, -lim.turn_limit(length), lim.turn_limit(length)))
        nxt = self._walker_map.next(step, dphi, length=length)
        self._previous_length = length
        self._turns = (dphi, *self._turns[1:])
        barriers = self._footsteps.values(nxt.position, time + self.footstep_map.step_time)
        return replace(dec, dphi=dphi, stop=False, length=length, next_step=nxt, barriers=barriers)

    def turn_in_place(self, step: Footstep, time: float) -> float | None:
        """The ``"turn_in_place"`` fallback's heading change at stance ``step``, time ``time``
        [s] (:func:`controllers.navigation.fallback.best_turn_in_place`), or None if none passes."""
        return best_turn_in_place(
            self._barrier, self.footstep_map, step, time, dphi_max=self.config.dphi_max
        )

    def _decision(
        self,
        nxt: Footstep,
        time: float,
        *,
        dphi: float = 0.0,
        d: float = math.nan,
        active: np.ndarray | None = None,
        status: Status = Status.OPTIMAL,
        fallback: Fallback = Fallback.NONE,
        stop: bool = False,
        solve_time: float = 0.0,
        iterations: int = 0,
        reached_end: bool = False,
        **common: float,
    ) -> Decision:
        barriers = self._footsteps.values(nxt.position, time + self.footstep_map.step_time)
        length = None if self._length is None else self.footstep_map.nominal_length
        # the walker's step: the gait's nominal length when none is commanded
        self._remember(dphi, 0.0 if stop else self.footstep_map.nominal_length)
        return Decision(
            dphi=float(dphi),
            d=float(d),
            barriers=np.atleast_1d(barriers),
            active=np.zeros(len(self._barrier), bool) if active is None else active,
            status=status,
            fallback=fallback,
            stop=stop,
            solve_time=solve_time,
            reached_end=reached_end,
            next_step=nxt,
            iterations=iterations,
            length=length,
            **common,
        )

    def _remember(self, dphi: float, length: float) -> None:
        """Keep what the walker's rules on the previous steps read: the step's ``length``
        [m] and the commanded turns [rad] (``StepLimits.settle_steps``)."""
        keep = 0 if self.limits is None else self.limits.settle_steps
        self._previous_length = float(length)
        self._turns = (float(dphi), *self._turns)[:keep]
        self._steps += 1

    def preview(self, step: Footstep, time: float, n: int) -> list[Footstep]:
        """Up to ``n`` footsteps planned ahead on the footstep map (fewer if the path ends);
        the planner's own state (the tracker) is left as it was. In horizon mode: the
        committed plan after ``step`` (re-planned once if the scene was edited since)."""
        check(n >= 0, "preview n", n, "must be >= 0")
        if self._horizon is not None:
            return self._horizon.preview(step, time, n, copy.copy(self._tracker))
        # a tracker's state is its attributes, rebound (never mutated) on update: a shallow
        # copy saves it without copying the path's tables
        saved = copy.copy(self._tracker)
        saved_length, saved_map = self._previous_length, self.footstep_map
        saved_turns, saved_steps = self._turns, self._steps
        out: list[Footstep] = []
        try:
            for _ in range(n):
                dec = self.decide(step, time)
                if dec.reached_end:
                    break
                step, time = dec.next_step, time + self.footstep_map.step_time
                out.append(step)
        finally:
            self._tracker = saved
            self._previous_length, self.footstep_map = saved_length, saved_map
            self._turns, self._steps = saved_turns, saved_steps
        return out


def _checked_obstacles(obstacles: Sequence[Obstacle]) -> tuple[Obstacle, ...]:
    obstacles = tuple(obstacles)
    for i, o in enumerate(obstacles):
        check(isinstance(o, Obstacle), f"obstacles[{i}]", o, "an Obstacle")
    return obstacles


def _make_solver(name: str) -> Callable[[NavProblem], NavSolution]:
    if name == "exact":
        from controllers.navigation.exact import solve

        return solve
    if name == "cvxpy":
        from controllers.navigation.solver_cvxpy import CvxpySolver

        return CvxpySolver()
    from controllers.navigation.solver_clarabel import ClarabelSolver

    return ClarabelSolver()
