"""Run a scene: the planner decides at each touchdown, a :class:`Walker` walks it, a trace
records it.

:class:`Session` is the one step driver, of ``stepsafe play``, the sweeps and the web app alike:
:meth:`Session.tick` advances the walker by one tick and, when that ended a step, records the
touchdown and the planner's decision at it (eq. 30) as a :class:`~app.runs.trace.TraceRow` and
commands the walker with it; :meth:`Session.step` ticks to the next touchdown. Between ticks the
scene may be edited (:meth:`Session.set_obstacles`, :meth:`~Session.set_path`,
:meth:`~Session.set_config`): obstacles change at once, the rest at the next decision (the
current step's is committed). :func:`run_scenario` drives a session to its end, keeping the
partial trace on Ctrl-C.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from app.runs.monitor import CollisionMonitor
from app.runs.trace import Trace, TraceRow, touchdown_row
from app.runs.walkers import BipedWalker, Landing, StepWalker, Walker, make_walker
from app.scenes.scene import Scene, scene_to_document
from controllers.errors import check
from controllers.navigation.obstacles import Obstacle
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.planner import Decision, NavigationPlanner, PlannerConfig

__all__ = [
    "BipedWalker",
    "CollisionMonitor",
    "Landing",
    "Session",
    "StepWalker",
    "Walker",
    "make_walker",
    "run_scenario",
]


class Session:
    """One run of a scene, advanced one tick (:meth:`tick`) or one touchdown (:meth:`step`) at
    a time.

    Row ``k`` of :attr:`trace` is touchdown ``k`` and the planner's decision taken at it, with
    the clearance of the swing that ended there. The run is :attr:`done` when the step count or
    duration is reached, the path's end is reached, or the robot fell; an ``open_ended`` run
    (the web app's) has no length and goes on past the path's end (:attr:`reached_end` says it
    is there), so only a fall ends it.

    Args:
        scene: what to run.
        model: ``"step"`` or ``"mujoco"`` (default: the scene's).
        walker: a ready walker (overrides ``model``'s default one).
        steps: run this many touchdowns instead of the scene's length.
        open_ended: ignore the scene's length and the path's end (not with ``steps``).
    """

    def __init__(
        self,
        scene: Scene,
        *,
        model: str | None = None,
        walker: Walker | None = None,
        steps: int | None = None,
        open_ended: bool = False,
    ) -> None:
        check(steps is None or steps >= 1, "steps", steps, "must be >= 1")
        check(steps is None or not open_ended, "steps", steps, "an open-ended run has no length")
        self.scene = scene
        if walker is not None:
            model = model or getattr(walker, "name", scene.model)
        self.model = model or scene.model
        self.walker = walker if walker is not None else make_walker(scene, self.model)
        self.open_ended = open_ended
        self.max_steps = None if open_ended else steps if steps is not None else scene.steps
        self.duration = None if open_ended or steps is not None else scene.duration
        self.planner = NavigationPlanner(
            scene.planner,
            footstep_map=self.walker.footstep_map,
            path=scene.path,
            obstacles=scene.obstacles,
            limits=self.walker.limits,
        )
        self.tracker = scene.path.tracker()
        self.monitor = CollisionMonitor(scene.obstacles)
        self.trace = Trace(
            scene=scene_to_document(scene),
            model=self.model,
            obstacle_names=tuple(o.name for o in scene.obstacles),
            inflation=self.planner.inflation.parts(),
        )
        self.landing: Landing = self.walker.reset(scene.start, self.monitor)
        """the last touchdown (recorded, or the start, recorded at the first tick)"""
        self.decision: Decision | None = None
        """the decision taken at the last recorded touchdown (None before one, or fallen)"""
        self.reached_end = False
        self.done = False
        self._unrecorded = True  # the start stance is row 0, recorded by the first tick

    @property
    def total_steps(self) -> int | None:
        """Planned number of rows, when known in advance (for progress bars)."""
        if self.max_steps is not None:
            return self.max_steps
        if self.duration is not None:
            return int(self.duration / self.walker.footstep_map.step_time) + 1
        return None

    @property
    def fallen(self) -> bool:
        return self.landing.fallen

    # --- driving ----------------------------------------------------------------------------
    def tick(self) -> TraceRow | None:
        """Advance the walker one tick (the first tick records the start stance instead);
        if a touchdown happened, record it and the decision taken at it, command the walker
        with that decision unless the run is over, and return the row."""
        check(not self.done, "Session.done", True, "the run is over")
        if self._unrecorded:
            self._unrecorded = False
        else:
            landing = self.walker.tick(self.monitor)
            if landing is None:
                return None
            self.landing = landing
        return self._touchdown(self.landing)

    def step(self) -> TraceRow:
        """Tick to the next touchdown; return its row."""
        while (row := self.tick()) is None:
            pass
        return row

    def _touchdown(self, land: Landing) -> TraceRow:
        """Row ``k``: touchdown ``k``, the decision at it, the barriers, the swing's clearance."""
        k, step = len(self.trace.rows), land.footstep
        decision = None if land.fallen else self.planner.decide(step, land.time)
        centre = step.position if land.fallen else self.walker.footstep_map.centre(step)
        cross = float(self.tracker.update(centre).error)
        # The barriers the planner enforces (eq. 29 on its inflated obstacles, at its barrier
        # point), at the obstacles' pose at this touchdown.
        barriers = np.zeros(0) if land.fallen else self.planner.barrier_values(step, land.time)
        row = touchdown_row(
            step=k,
            time=land.time,
            footstep=step,
            yaw=land.yaw,
            cross_track=cross,
            decision=decision,
            barriers=barriers,
            clearance=self.monitor.clearance,
            collision=self.monitor.collision,
            fallen=land.fallen,
            clearance_part=self.monitor.part,
        )
        self.trace.append(row)
        self.decision = decision
        if self.walker.checks_every_tick:
            self.trace.max_motion_between_checks = self.monitor.max_motion
        reached = bool(decision is not None and decision.reached_end) or self.tracker.reached_end
        self.trace.reached_end = self.reached_end = reached
        self.done = land.fallen or (
            not self.open_ended
            and (
                reached
                or (self.max_steps is not None and k + 1 >= self.max_steps)
                or (self.duration is not None and land.time >= self.duration)
            )
        )
        if not self.done:
            assert decision is not None
            self.monitor.start_swing()
            self.walker.command(
                decision.dphi, length=decision.length, side=decision.side, in_place=decision.stop
            )
        return row

    # --- edits between ticks ------------------------------------------------------------------
    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        """Replace the obstacles (planned around and checked from the next tick on)."""
        self.planner.set_obstacles(obstacles)
        self.monitor.obstacles = self.planner.obstacles
        self.walker.set_obstacles(self.planner.obstacles)
        self.trace.obstacle_names = tuple(o.name for o in self.planner.obstacles)
        self.trace.inflation = self.planner.inflation.parts()  # a moving one grows it

    def set_path(self, path: FunctionPath | PolylinePath) -> None:
        """Follow ``path`` from the next decision on; its end is not reached yet."""
        self.planner.set_path(path)
        self.tracker = self.planner.path.tracker()
        self.reached_end = False

    def set_config(self, config: PlannerConfig) -> None:
        """Planner parameters for the next decision (this step's is committed)."""
        self.planner.set_config(config)
        self.trace.inflation = self.planner.inflation.parts()

    def current_scene(self) -> Scene:
        """The scene as edited so far."""
        return self.scene.with_(
            obstacles=tuple(self.planner.obstacles),
            path=self.planner.path,
            planner=self.planner.config,
        )


def run_scenario(
    scene: Scene,
    *,
    model: str | None = None,
    steps: int | None = None,
    walker: Walker | None = None,
    on_step: Callable[[TraceRow], None] | None = None,
) -> Trace:
    """Run ``scene`` to its end and return the trace.

    On Ctrl-C the trace so far is returned with ``interrupted = True`` (every row in it is
    complete), so the caller can still write it.
    """
    session = Session(scene, model=model, walker=walker, steps=steps)
    try:
        while not session.done:
            row = session.step()
            if on_step is not None:
                on_step(row)
    except KeyboardInterrupt:
        session.trace.interrupted = True
    return session.trace
