"""The receding-horizon footstep planner (``PlannerConfig.mode = "horizon"``).

At each touchdown :meth:`HorizonPlanner.decide` searches sequences of ``N = config.horizon``
step commands (heading change, step length, side step, in place; :mod:`~controllers.
navigation.lattice`) on the footstep map, each followed by a step in place, with the beam of
:mod:`~controllers.navigation.search`, and commits the first command of the best one. A step is
safe when its sole (a disc cover, :mod:`~controllers.navigation.cover`) and its swing stay
clear of every obstacle's predicted pose, exactly on the map; the discrete barrier condition
``B(x_{j+1}) >= (1 - gamma) B(x_{j-1})`` (per foot) holds on every step of a plan of tier 0.

Safe by construction: the committed first step always has a whole sequence behind it (the
plan) that is safe to the horizon's end and ends in a stance held by stepping in place. For
static obstacles the previous plan, shifted by one step and closed by another step in place,
is again such a sequence (the stance after two steps in place is the one before them, so the
terminal condition holds again), and it is always among the candidates: the planner never
runs out of safe plans unless the map's prediction misses the touchdown.

Then, in order: the first command is refined locally (continuous heading and length about the
lattice optimum, the rest of the plan fixed, re-verified on the map); a plan that makes no
progress (``progress_epsilon``) is reported ``blocked`` and the robot steps in place at its
heading if that is as safe; with no safe plan at all (a faster obstacle aimed at the robot) the
step that puts the first violation latest, then the least violation, is taken and reported
``unavoidable``; a plan safe but not decaying is ``Fallback.DECAY_RELAXED``. The choice among
the candidates and these fallback searches are :mod:`~controllers.navigation.horizon_choice`'s;
the search problem of a decision :mod:`~controllers.navigation.horizon_problem`'s, the
barriers' growth along a plan and the broad phase :mod:`~controllers.navigation.
horizon_growth`'s; the detour field's cache :class:`~controllers.navigation.route_cache.RouteCache`.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from controllers.navigation.body_cover import (
    BIPED_BODY,
    BIPED_MOTION,
    BodyCover,
    BodyGeometry,
    BodyMotion,
)
from controllers.navigation.candidates import escape_candidates, known_candidates, refinements
from controllers.navigation.clf import PathClf
from controllers.navigation.config import Decision, PlannerConfig
from controllers.navigation.cover import SoleCover
from controllers.navigation.foot import BIPED_FOOT, FootGeometry
from controllers.navigation.footprint import obstacle_speed
from controllers.navigation.footstep_map import Footstep, FootstepMap, other_side
from controllers.navigation.horizon_choice import Stall, choose
from controllers.navigation.horizon_growth import step_barrier
from controllers.navigation.horizon_problem import decision_problem
from controllers.navigation.horizon_steps import next_footstep, plan_footsteps, stop_command
from controllers.navigation.inflation import Inflation
from controllers.navigation.lattice import COARSE, FINE, Lattice, build_lattice
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacle_table import ObstacleArrays, ObstacleTable
from controllers.navigation.obstacles import Obstacle
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.route_cache import RouteCache
from controllers.navigation.search import Result, beam_search, evaluate_groups
from controllers.navigation.search_data import (
    SAFE,
    Problem,
    Stances,
    Weights,
    root,
)
from controllers.results import Fallback, PlannerState, Status

_OTHER_FOOT_RANGE = 1.0  # [m] a remembered previous footstep farther than this is stale


class HorizonPlanner:
    """The receding-horizon planner (see the module docstring); stateful: it remembers the
    previous stance, step length and plan.

    Args:
        config: parameters (``mode = "horizon"``).
        footstep_map: the map predicting touchdowns.
        limits: the walker's step limits (default: :class:`StepLimits`'s).
        obstacles: the obstacles.
        path: the path to follow.
        foot: the sole geometry.
        body: the trunk and legs (:mod:`~controllers.navigation.body_cover`; None: soles and
            swings only).
        motion: how the gait carries the trunk and the swing knee (``body_cover``).
    """

    def __init__(
        self,
        config: PlannerConfig,
        *,
        footstep_map: FootstepMap,
        limits: StepLimits | None,
        obstacles: Sequence[Obstacle],
        path: FunctionPath | PolylinePath,
        foot: FootGeometry = BIPED_FOOT,
        body: BodyGeometry | None = BIPED_BODY,
        motion: BodyMotion = BIPED_MOTION,
    ) -> None:
        self.footstep_map = footstep_map
        self.body = None if body is None else BodyCover.of(body, motion, footstep_map.step_width)
        self.limits = limits if limits is not None else StepLimits()
        self.cover = SoleCover.of(foot)
        self.obstacles = tuple(obstacles)
        self._kept: tuple[tuple[Obstacle, ...], ObstacleArrays] | None = None
        self.path = path
        self._routes = RouteCache()  # the detour field (route), kept between decisions
        self.set_config(config)
        self.reset()

    def reset(self) -> None:
        """Forget the previous stance, step and plan (the next step is the first)."""
        self._previous: Footstep | None = None
        self._length = 0.0
        self._turns: tuple[float, ...] = ()  # commanded dphi of the last steps, latest first
        self._decisions = 0
        self._plan: Lattice | None = None
        self._stance: Footstep | None = None
        self._edited = False
        self._stall = Stall()  # the path progress, for the detour search (horizon_choice)
        self.last: Decision | None = None

    def prime(
        self,
        *,
        previous: Footstep | None,
        length: float,
        first: bool,
        turns: tuple[float, ...] = (),
    ) -> None:
        """Resume as if the walker had just taken a step of ``length`` [m] from ``previous``
        (the other foot's footstep; ``first``: no step taken yet, else well after the start:
        side steps allowed, as ``StepLimits.check`` with ``step=None``) after the commanded
        ``turns`` [rad] (latest first)."""
        self.limits.check_taken(length, turns, "HorizonPlanner.prime")
        self._previous, self._length = previous, float(length)
        self._turns = tuple(float(t) for t in turns)
        self._decisions = 0 if first else max(self.limits.first_side_step, self._decisions)

    def recent_turns(self) -> np.ndarray:
        """(S,) the commanded ``dphi`` [rad] of the last ``settle_steps`` steps, latest first
        (0 for steps not taken: standing)."""
        out = np.zeros(self.limits.settle_steps)
        out[: len(self._turns)] = self._turns[: len(out)]
        return out

    def set_config(self, config: PlannerConfig) -> None:
        self.config = config
        turn = min(config.dphi_max, self.limits.max_turn)
        self._lattices = (
            build_lattice(self.limits, turn, FINE),
            build_lattice(self.limits, turn, COARSE),
        )
        self._clf = PathClf(
            config.c3, heading_weight=config.heading_weight, lookahead=config.lookahead
        )
        self._weights = Weights.of(config)
        self._routes.clear()
        self._edited = True

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        self.obstacles = tuple(obstacles)
        self._routes.clear()
        self._stall.peak = -math.inf  # "blocked" counts progress from here on again
        self._edited = True

    def set_path(self, path: FunctionPath | PolylinePath) -> None:
        self.path = path
        self._plan = None
        self._stall = Stall()
        self._routes.clear()
        self._edited = True

    def _arrays(self) -> ObstacleArrays:
        """The obstacles' fixed arrays, kept while ``self.obstacles`` is the same tuple."""
        if self._kept is None or self._kept[0] is not self.obstacles:
            self._kept = (self.obstacles, ObstacleArrays.of(self.obstacles))
        return self._kept[1]

    # --- the barrier --------------------------------------------------------------------------
    @property
    def inflation(self) -> Inflation:
        """The inflation's parts [m]: the sole cover's disc radius (each disc about a point
        of the sole's axis), map error, margin, no centre offset (the soles themselves are
        checked) and the fastest obstacle's motion over a step (velocity uncertainty not
        included: it grows with the prediction time)."""
        t = self.footstep_map.step_time
        motion = t * max((obstacle_speed(o) for o in self.obstacles), default=0.0)
        fmap, cfg = self.footstep_map, self.config
        return Inflation(self.cover.radius, fmap.error_bound, cfg.margin, 0.0, motion)

    def barrier_values(self, step: Footstep, time: float) -> np.ndarray:
        """(K,) the sole barrier [m] of ``step`` at time ``time`` [s] (as a step placed then
        is checked: disc cover, map error, margin, the obstacle's motion over a step)."""
        table = ObstacleTable.of(
            self.obstacles, time, self.footstep_map.step_time, 0, self._arrays()
        )
        return step_barrier(table, self.footstep_map, self.config, self.cover, step)

    # --- deciding -----------------------------------------------------------------------------
    def decide(self, step: Footstep, time: float, tracker) -> Decision:
        """The step command at touchdown ``step``, time ``time`` [s]; ``tracker`` is the
        planner's path tracker (updated here)."""
        t0 = _time.perf_counter()
        fmap, cfg = self.footstep_map, self.config
        centre = fmap.centre(step)
        here = tracker.update(centre)
        common = {
            "V": self._clf.value(step, fmap, here),
            "error": here.error,
            "progress": here.progress,
        }
        if tracker.reached_end:  # stop (or slow down towards a stop the walker accepts)
            cmd = stop_command(self.limits, self._length)
            out = self._commit(step, time, cmd, plan=(), common=common, reached_end=True)
            return self._finish(out, t0)
        n = cfg.horizon
        self._stall.update(here.progress)
        problem = self.build_problem(step, time, here.progress, error=here.error)
        start = self.start(problem, step)
        escapes = None
        if problem.table.moving.any():  # ways out of a mover's path (search_hold)
            escapes = escape_candidates(
                self.limits, n, self._length, cfg.dphi_max, other_side(step.side)
            )
        ride, names = known_candidates(self._plan, n, escapes)
        result, _ = beam_search(problem, start, step.side, self._lattices, cfg.beam)
        post, post_names = refinements(
            result.commands(), n, self._lattices[0], self.limits, cfg.dphi_max
        )
        known, checked = evaluate_groups(problem, start, step.side, [ride, post])
        pick = choose(
            problem,
            start,
            step.side,
            self._lattices,
            beam=cfg.beam,
            progress_epsilon=cfg.progress_epsilon,
            result=result,
            known=known,
            checked=checked,
            names=names,
            stall=self._stall,
            reroute=self._routes.shut,
        )
        cmds = pick.result.commands(pick.index)
        b = 1 + len(known.final) + post_names["backup"]
        backup = ()
        if pick.tiers[b] <= SAFE:
            backup = plan_footsteps(fmap, step, checked.commands(post_names["backup"]))
        out = self._commit(
            step,
            time,
            cmds,
            plan=plan_footsteps(fmap, step, cmds),
            backup=backup,
            status=pick.status,
            state=pick.state,
            fallback=pick.fallback,
            common=common,
        )
        return self._finish(out, t0)

    def build_problem(
        self, step: Footstep, time: float, progress: float, *, error: float = 0.0
    ) -> Problem:
        """The search of the decision at ``step``, time ``time`` [s], with the path's progress
        ``progress`` [m] and error ``error`` [m] (the tracker's)
        (:func:`~controllers.navigation.horizon_problem.decision_problem`)."""
        return decision_problem(
            step,
            time,
            progress,
            error,
            obstacles=self.obstacles,
            arrays=self._arrays(),
            fmap=self.footstep_map,
            config=self.config,
            limits=self.limits,
            cover=self.cover,
            body=self.body,
            weights=self._weights,
            path=self.path,
            routes=self._routes,
            step_index=self._decisions,
            half_width=self._half_width(),
        )

    def _half_width(self) -> float:
        """The robot's half width about its walking centre [m]: half the step width, half the
        sole, the map error and the margin."""
        fmap = self.footstep_map
        return 0.5 * fmap.step_width + self.cover.half_width + fmap.error_bound + self.config.margin

    def start(self, problem: Problem, step: Footstep) -> Stances:
        """The search's root: the stance ``step``, the other foot (:meth:`other_foot`) and the
        previous step length."""
        other = self.other_foot(step)
        here = (step.x, step.y, step.heading)
        return root(
            problem, here, (other.x, other.y, other.heading), self._length, self.recent_turns()
        )

    def other_foot(self, step: Footstep) -> Footstep:
        """Where the other foot stands: the previous stance if it is plausible, else beside."""
        p = self._previous
        if (
            p is not None
            and p.side != step.side
            and math.hypot(p.x - step.x, p.y - step.y) <= _OTHER_FOOT_RANGE
        ):
            return p
        return self.footstep_map.next(step, 0.0, stop=True)

    def _commit(
        self,
        step: Footstep,
        time: float,
        cmds: Lattice,
        *,
        plan: tuple[Footstep, ...],
        common: dict,
        backup: tuple[Footstep, ...] = (),
        status: Status = Status.OPTIMAL,
        state: PlannerState = PlannerState.TRACKING,
        fallback: Fallback = Fallback.NONE,
        reached_end: bool = False,
    ) -> Decision:
        """The decision for the first of ``cmds``, checked against the walker's limits."""
        in_place = bool(cmds.in_place[0])
        dphi = float(cmds.dphi[0])
        length = 0.0 if in_place else float(cmds.length[0])
        side = 0.0 if in_place else float(cmds.signed_side(other_side(step.side))[0])
        self.limits.check(
            dphi,
            length,
            side,
            other_side(step.side),
            self._length,
            step=self._decisions,
            turns=self._turns,
        )
        nxt = next_footstep(self.footstep_map, step, cmds, 0)
        barriers = self.barrier_values(nxt, time + self.footstep_map.step_time)
        self._previous, self._length = step, length
        self._turns = (dphi, *self._turns)[: self.limits.settle_steps]
        self._stance = step
        self._decisions += 1
        self._edited = False
        self._plan = cmds if len(plan) else None
        return Decision(
            dphi=dphi,
            d=math.nan,
            barriers=barriers,
            active=np.zeros(len(self.obstacles), bool),
            status=status,
            fallback=fallback,
            stop=in_place,
            solve_time=0.0,
            reached_end=reached_end,
            next_step=nxt,
            length=length,
            side=side,
            plan=plan,
            backup=backup,
            state=state,
            **common,
        )

    def _finish(self, out: Decision, t0: float) -> Decision:
        out = replace(out, solve_time=_time.perf_counter() - t0)
        self.last = out
        return out

    def lattices(self) -> tuple[Lattice, Lattice]:
        """The first step's lattice and the later steps' (:mod:`~controllers.navigation.
        lattice`)."""
        return self._lattices

    def committed(self) -> Lattice | None:
        """The commands of the plan committed last (its first step taken), or None."""
        return self._plan

    def preview(self, step: Footstep, time: float, n: int, tracker) -> list[Footstep]:
        """Up to ``n`` footsteps planned after ``step`` (the committed next footstep, reached
        at ``time`` [s]): the committed plan's, or, if the scene was edited since (obstacles,
        path, parameters), a plan made afresh from ``step`` with the planner's state left as
        it was (``tracker`` is a copy the caller may lose)."""
        last = self.last
        if not self._edited and last is not None and last.plan and last.next_step == step:
            return list(last.plan[1 : 1 + n])
        names = ("_previous", "_length", "_turns", "_decisions", "_plan", "last", "_stance")
        names += ("_edited",)
        names += ("_stall",)
        saved = [getattr(self, k) for k in names]
        self._stall = replace(self._stall)  # a copy: the preview's decision updates it
        shut = self._routes.shut_count  # (and it may shut a route channel)
        try:
            if last is not None:
                self._previous, self._decisions = self._stance, max(1, self._decisions)
            dec = self.decide(step, time, tracker)
        finally:
            for k, v in zip(names, saved, strict=True):
                setattr(self, k, v)
            self._routes.reopen(shut)
        return [dec.next_step, *dec.plan[1:]][:n] if dec.plan else []


__all__ = ["HorizonPlanner", "Result"]
