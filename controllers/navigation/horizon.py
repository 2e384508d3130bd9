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
``unavoidable``; a plan safe but not decaying is ``Fallback.DECAY_RELAXED``.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from controllers.navigation.candidates import known_candidates, refinements
from controllers.navigation.clf import PathClf
from controllers.navigation.config import Decision, PlannerConfig
from controllers.navigation.cover import ObstacleTable, SoleCover, sole_values
from controllers.navigation.foot import BIPED_FOOT, FootGeometry
from controllers.navigation.footprint import obstacle_speed
from controllers.navigation.footstep_map import Footstep, FootstepMap, other_side
from controllers.navigation.inflation import Inflation
from controllers.navigation.lattice import COARSE, FINE, STOP, Lattice, build_lattice
from controllers.navigation.limits import StepLimits
from controllers.navigation.local_path import LocalPath
from controllers.navigation.obstacles import Obstacle
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.route import RouteField
from controllers.navigation.search import Result, beam_search, evaluate
from controllers.navigation.search_data import (
    HELD_UNSAFE,
    SAFE,
    UNSAFE,
    Problem,
    Stances,
    Weights,
    root,
)
from controllers.results import Fallback, PlannerState, Status

_OTHER_FOOT_RANGE = 1.0  # [m] a remembered previous footstep farther than this is stale
_HYSTERESIS = 1e-3  # [m of cost] the shifted previous plan is kept unless beaten by this
_ROUTE_AHEAD = 1.5  # [m] the route field's goal: this far along the path past the horizon
_ROUTE_PAD = 1.5  # [m] the route field's box: this much around the robot and the goal
_ROUTE_MOVE = 0.3  # [m] the route field is rebuilt when its goal lags by this much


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
    ) -> None:
        self.footstep_map = footstep_map
        self.limits = limits if limits is not None else StepLimits()
        self.cover = SoleCover.of(foot)
        self.obstacles = tuple(obstacles)
        self.path = path
        self._route_cache: RouteField | None = None
        self.set_config(config)
        self.reset()

    def reset(self) -> None:
        """Forget the previous stance, step and plan (the next step is the first)."""
        self._previous: Footstep | None = None
        self._length = 0.0
        self._decisions = 0
        self._plan: Lattice | None = None
        self._stance: Footstep | None = None
        self._edited = False
        self.last: Decision | None = None

    def prime(self, *, previous: Footstep | None, length: float, first: bool) -> None:
        """Resume as if the walker had just taken a step of ``length`` [m] from ``previous``
        (the other foot's footstep; ``first``: no step taken yet, else well after the start:
        side steps allowed, as ``StepLimits.check`` with ``step=None``)."""
        self._previous, self._length = previous, float(length)
        self._decisions = 0 if first else max(self.limits.first_side_step, self._decisions)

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
        self._weights = Weights(
            track=config.track_weight,
            heading=config.heading_weight,
            lookahead=config.lookahead,
            turn=config.turn_weight,
            side=config.side_weight,
            length_change=config.length_change_weight,
            detour=config.detour_weight,
        )
        self._route_cache = None
        self._edited = True

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        self.obstacles = tuple(obstacles)
        self._route_cache = None
        self._edited = True

    def set_path(self, path: FunctionPath | PolylinePath) -> None:
        self.path = path
        self._plan = None
        self._route_cache = None
        self._edited = True

    # --- the barrier --------------------------------------------------------------------------
    def _grow(self, depth: int, frozen: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(depth + 2, K) what the sole and swing barriers subtract at each depth [m]; the
        velocity uncertainty stops growing after depth ``frozen`` (the held steps past the
        horizon only shape the plan: there the prediction is what it was at the horizon)."""
        fmap, cfg = self.footstep_map, self.config
        t = fmap.step_time
        speed = np.array([obstacle_speed(o) for o in self.obstacles])
        moving = np.array([o.moving for o in self.obstacles], bool)
        unc = np.where(moving, cfg.speed_uncertainty, 0.0)
        j = np.arange(depth + 2)[:, None]
        if frozen is not None:
            j = np.minimum(j, frozen)
        base = fmap.error_bound + cfg.margin
        sole = base + speed[None, :] * t + unc[None, :] * (j + 1) * t
        swing = base + 0.5 * speed[None, :] * t + unc[None, :] * np.maximum(j, 0) * t
        return sole.reshape(depth + 2, -1), swing.reshape(depth + 2, -1)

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
        table = ObstacleTable.of(self.obstacles, time, self.footstep_map.step_time, 0)
        grow = self._grow(0)[0][0]
        b = sole_values(
            np.array([step.x]),
            np.array([step.y]),
            np.array([step.heading]),
            table,
            table.centres[0],
            grow,
            self.cover,
            math.inf,
        )
        return b[0]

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
            lim = self.limits
            cmd = STOP
            if abs(self._length) > lim.restart_change:
                slower = math.copysign(
                    abs(self._length) - 0.95 * lim.max_length_change, self._length
                )
                cmd = Lattice.of([(0.0, slower, 0.0, False)])
            out = self._commit(step, time, cmd, plan=(), common=common, reached_end=True)
            return self._finish(out, t0)
        n = cfg.horizon
        problem = self.build_problem(step, time, here.progress)
        start = self.start(problem, step)
        ride, names = self._known_candidates(n)
        result, known = beam_search(problem, start, step.side, self._lattices, cfg.beam, ride)
        assert known is not None
        post, post_names = self._refinements(result.commands(), n)
        checked = evaluate(problem, start, step.side, post)
        # every candidate: (result, index in its last batch), ranked as the beam ranks
        cands = [(result, result.best)]
        cands += [(known, i) for i in range(len(known.final))]
        cands += [(checked, i) for i in range(len(checked.final))]
        if all(int(r.final.tier[i]) >= UNSAFE for r, i in cands):
            # the beam found no safe plan: try every first step followed by steps in place
            # (stop, back off, step aside) before saying unavoidable
            fine = self._lattices[0]
            rows = [fine] + [STOP.take(np.zeros(len(fine), int))] * n
            backups = evaluate(problem, start, step.side, rows)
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
        elif tier <= SAFE and gain <= cfg.progress_epsilon and result.constrained:
            # (unconstrained, little progress is the walker turning round a sharp corner)
            # no decaying plan progresses: blocked only if no safe one does either (the decay
            # B' >= (1 - gamma) B forbids entering a channel a few mm wider than the robot at
            # any useful speed); search again with the decay off (gamma = 1: B' >= 0)
            relaxed, _ = beam_search(
                replace(problem, gamma=1.0), start, step.side, self._lattices, cfg.beam
            )
            rf = relaxed.final
            r_gain = float(rf.progress[relaxed.best] - problem.progress0)
            if int(rf.tier[relaxed.best]) <= SAFE and r_gain > cfg.progress_epsilon:
                chosen, index = relaxed, relaxed.best
                state, fallback = PlannerState.EVADING, Fallback.DECAY_RELAXED
            else:
                status, state = Status.BLOCKED, PlannerState.BLOCKED
                hold = 1 + names["hold"]
                if tiers[hold] <= tier:
                    chosen, index = cands[hold]
                    fallback = Fallback.HOLD
        cmds = chosen.commands(index)
        b = 1 + len(known.final) + post_names["backup"]
        backup = ()
        if tiers[b] <= SAFE:
            backup = self._footsteps(step, checked.commands(post_names["backup"]))
        out = self._commit(
            step,
            time,
            cmds,
            plan=self._footsteps(step, cmds),
            backup=backup,
            status=status,
            state=state,
            fallback=fallback,
            common=common,
        )
        return self._finish(out, t0)

    def build_problem(self, step: Footstep, time: float, progress: float) -> Problem:
        """The search of the decision at ``step``, time ``time`` [s], with the path's progress
        ``progress`` [m] (the tracker's): the obstacles that can come within ``barrier_cap``
        of the horizon's reach (a broad phase), their predicted centres and growth, the local
        path."""
        fmap, cfg, lim = self.footstep_map, self.config, self.limits
        n = cfg.horizon
        table = ObstacleTable.of(self.obstacles, time, fmap.step_time, n + 1 + cfg.hold_steps)
        sole, swing = self._grow(n + cfg.hold_steps, frozen=n + 1)
        if len(table):  # broad phase: drop what stays a cap away from every reachable point
            hop = math.hypot(max(lim.max_length, -lim.min_length), fmap.step_width + lim.max_side)
            reach = (n + 1) * hop + 2.0 * self.cover.reach + lim.max_length  # every foot
            d = np.hypot(*(table.centres - step.position[None, None, :]).transpose(2, 0, 1))
            slack = d - 0.5 * table.speed[None, :] * fmap.step_time - table.reach[None, :]
            near = (slack - sole.max(axis=0)[None, :]).min(axis=0) - reach < cfg.barrier_cap
            table = table.subset(near)
            sole, swing = sole[:, near], swing[:, near]
        ahead = (n + 1) * lim.max_length + _ROUTE_AHEAD + 1.0
        local = LocalPath.around(self.path, progress, behind=0.5, ahead=ahead, spacing=0.1)
        s0 = float(local.project(fmap.centre(step)[None, :])[0][0])
        route = self._route(local, s0, fmap.centre(step), n) if cfg.detour_weight > 0 else None
        return Problem(
            fmap=fmap,
            limits=lim,
            table=table,
            cover=self.cover,
            path=local,
            progress0=s0,
            gamma=cfg.gamma,
            cap=cfg.barrier_cap,
            grow_sole=sole,
            grow_swing=swing,
            weights=self._weights,
            depth=n,
            step_index=self._decisions,
            route=route,
            hold=cfg.hold_steps,
            half_width=self._half_width(),
        )

    def _half_width(self) -> float:
        """The robot's half width about its walking centre [m]: half the step width, half the
        sole, the map error and the margin."""
        fmap = self.footstep_map
        return 0.5 * fmap.step_width + self.cover.half_width + fmap.error_bound + self.config.margin

    def _route(self, local: LocalPath, s0: float, centre: np.ndarray, n: int) -> RouteField | None:
        """The detour field to a path point beyond the horizon (:mod:`~controllers.navigation.
        route`), around the static obstacles; kept while its goal and box still fit."""
        static = tuple(o for o in self.obstacles if not o.moving)
        if not static:
            return None
        reach = (n + 1) * self.limits.max_length
        target = s0 + reach + _ROUTE_AHEAD
        field = self._route_cache
        if field is not None:
            goal = field.origin + field.spacing * field.goal_cell[::-1]
            inside = np.all(centre - field.origin > reach) and np.all(
                field.origin + field.spacing * (np.array(field.shape[::-1]) - 1) - centre > reach
            )
            if inside and np.hypot(*(goal - local.point_at([target])[0])) < _ROUTE_MOVE:
                return field
        goals = local.point_at(target + 0.1 * np.arange(20))
        lo = np.minimum(centre, goals.min(axis=0)) - reach - _ROUTE_PAD
        hi = np.maximum(centre, goals.max(axis=0)) + reach + _ROUTE_PAD
        self._route_cache = RouteField(static, goals, lo, hi, self._half_width())
        return self._route_cache

    def start(self, problem: Problem, step: Footstep) -> Stances:
        """The search's root: the stance ``step``, the other foot (:meth:`other_foot`) and the
        previous step length."""
        other = self.other_foot(step)
        here = (step.x, step.y, step.heading)
        return root(problem, here, (other.x, other.y, other.heading), self._length)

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

    def _known_candidates(self, n: int) -> tuple[list[Lattice], dict[str, int]]:
        return known_candidates(self._plan, n)

    def _refinements(self, best: Lattice, n: int) -> tuple[list[Lattice], dict[str, int]]:
        return refinements(best, n, self._lattices[0], self.limits, self.config.dphi_max)

    def _footsteps(self, step: Footstep, cmds: Lattice) -> tuple[Footstep, ...]:
        """The footsteps the map predicts for ``cmds`` from ``step``."""
        out = []
        for c in range(len(cmds)):
            step = self._next(step, cmds, c)
            out.append(step)
        return tuple(out)

    def _next(self, step: Footstep, cmds: Lattice, c: int) -> Footstep:
        fmap = self.footstep_map
        dphi = float(cmds.dphi[c])
        if cmds.in_place[c]:
            return fmap.turn_in_place(step, dphi)
        side = float(cmds.signed_side(other_side(step.side))[c])
        return fmap.next(step, dphi, length=float(cmds.length[c]), side=side)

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
            dphi, length, side, other_side(step.side), self._length, step=self._decisions
        )
        nxt = self._next(step, cmds, 0)
        barriers = self.barrier_values(nxt, time + self.footstep_map.step_time)
        self._previous, self._length = step, length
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
        names = ("_previous", "_length", "_decisions", "_plan", "last", "_stance", "_edited")
        saved = [getattr(self, k) for k in names]
        try:
            if last is not None:
                self._previous, self._decisions = self._stance, max(1, self._decisions)
            dec = self.decide(step, time, tracker)
        finally:
            for k, v in zip(names, saved, strict=True):
                setattr(self, k, v)
        return [dec.next_step, *dec.plan[1:]][:n] if dec.plan else []


__all__ = ["HorizonPlanner", "Result"]
