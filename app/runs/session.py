"""Run a scene: the planner decides each step, a :class:`Walker` walks it, a trace records it.

Two walkers serve the same planner code:

- :class:`StepWalker`: the footstep map itself is the plant (fast; sweeps and previews), with
  optional Gaussian footstep noise from the scene's seed;
- :class:`BipedWalker`: the MuJoCo biped through its stride controller (``Biped.command`` +
  ``tick``), checked for collisions at every simulation tick.

Collisions are judged against the *uninflated* obstacles at their pose at the time of the check:
on the step model each footstep at its touchdown; on the biped every foot corner and the pelvis
(``Biped.collision_points()``) at every tick of every swing. So the paper's Remark 14 ("the
robot does not strike any obstacles during the swing phase") is measured, not assumed.

:class:`Session` is steppable (one touchdown per :meth:`Session.step`) for the web app;
:func:`run_scenario` drives it to the end, keeping the partial trace on Ctrl-C.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from app.runs.clearance import distance_lower_bound, ellipse_signed_distance
from app.runs.trace import Trace, TraceRow, touchdown_row
from app.scenes.scene import Scene, scene_to_document
from controllers.errors import check
from controllers.navigation.footprint import sole_distance, swing_distance
from controllers.navigation.footstep_map import Footstep, FootstepMap, other_side
from controllers.navigation.obstacles import Obstacle
from controllers.navigation.planner import NavigationPlanner

if TYPE_CHECKING:  # mujoco is imported only when a biped is made
    from robot.biped import Biped, Touchdown


class CollisionMonitor:
    """Tracks, over one swing, the smallest signed distance of any robot point to any
    uninflated obstacle at its pose at the time of each check, and whether one was inside."""

    def __init__(self, obstacles: tuple[Obstacle, ...]) -> None:
        self.obstacles = obstacles
        self.max_motion = 0.0
        """largest displacement [m] of any robot point between two consecutive checks: a
        penetration shallower than about half of it could fall between checks"""
        self._last: np.ndarray | None = None
        self.start_swing()

    def start_swing(self) -> None:
        self.clearance = math.inf
        self.collision = False
        self.part = ""

    def observe_step(
        self,
        step: Footstep,
        t: float,
        swing_from: np.ndarray | None = None,
        t0: float | None = None,
    ) -> None:
        """The step model: ``step``'s sole rectangle at its touchdown time ``t`` [s] and, with
        ``swing_from`` ((2,) [m], the swing foot's previous foothold) and ``t0`` [s], the
        swing foot's straight path during ``[t0, t]``
        (:mod:`controllers.navigation.footprint`), against every obstacle."""
        for obstacle in self.obstacles:
            self.observe_distance(sole_distance(obstacle, step, t), "sole")
            if swing_from is not None:
                d = swing_distance(obstacle, swing_from, step, t0, t)
                self.observe_distance(d, "swing")

    def observe_distance(self, distance: float, part: str) -> None:
        """A signed distance [m] of robot ``part`` to the nearest obstacle measured elsewhere
        (the whole body on MuJoCo, :class:`robot.clearance.WholeBodyClearance`)."""
        if distance < self.clearance:
            self.clearance, self.part = float(distance), part
        if distance < 0.0:
            self.collision = True

    def observe(self, points: np.ndarray, t: float) -> None:
        """Check (M, 2) robot points [m] against every obstacle at time ``t`` [s]."""
        pts = np.atleast_2d(points)
        if self._last is not None and self._last.shape == pts.shape:
            moved = float(np.linalg.norm(pts - self._last, axis=1).max())
            self.max_motion = max(self.max_motion, moved)
        self._last = pts.copy()
        for obstacle in self.obstacles:
            e = obstacle.ellipse_at(t)
            if bool(e.contains(pts).any()):
                self.collision = True
            # Exact distances cost a root solve; skip points that cannot beat the minimum.
            near = distance_lower_bound(pts, e.center, e.semi_axes) < self.clearance
            if near.any():
                d = ellipse_signed_distance(pts[near], e.center, e.semi_axes, e.yaw)
                if float(d.min()) < self.clearance:
                    self.clearance, self.part = float(d.min()), "points"


@dataclass(frozen=True)
class Landing:
    """Where and when a swing ended, and what happened during it."""

    footstep: Footstep
    yaw: float
    """foot yaw [rad]"""
    time: float
    """touchdown time [s]"""
    fallen: bool = False


class Walker(Protocol):
    """What walks the planner's decisions: the footstep map or the MuJoCo biped."""

    name: str
    """model name recorded in the trace (``"step"``, ``"mujoco"``)"""

    @property
    def footstep_map(self) -> FootstepMap:
        """The map the planner should plan with (eq. 25)."""
        ...

    def reset(self, start: Footstep, monitor: CollisionMonitor) -> Landing:
        """Stand at ``start``; return the initial stance touchdown at t = 0."""
        ...

    def walk(
        self, dphi: float | None, monitor: CollisionMonitor, *, in_place: bool = False
    ) -> Landing:
        """Take one step with heading change ``dphi`` [rad] (``None``: step in place), reporting
        robot points to ``monitor`` during the swing; return the next touchdown.

        With ``in_place=True``, ``dphi`` is the heading change of a step in place (the
        planner's stop and ``"turn_in_place"`` fallbacks).
        """
        ...


class StepWalker:
    """The footstep map as the plant: ``p_{k+1} = P~(p_k, dphi)`` (eq. 25) plus optional noise.

    Args:
        footstep_map: the plant's map (also the one the planner plans with).
        noise: std of isotropic Gaussian noise added to each footstep [m].
        seed: seed of that noise.
        creep: forward drift of every in-place step along the heading [m] (the MuJoCo biped
            creeps ~3 mm per in-place step); the planner's map does not predict it.
    """

    name = "step"

    def __init__(
        self, footstep_map: FootstepMap, *, noise: float = 0.0, seed: int = 0, creep: float = 0.0
    ) -> None:
        check(math.isfinite(noise) and noise >= 0.0, "StepWalker noise", noise, "must be >= 0")
        check(math.isfinite(creep), "StepWalker creep", creep, "must be finite")
        self._map = footstep_map
        self.noise = noise
        self.creep = creep
        self.rng = np.random.default_rng(seed)
        self.step: Footstep | None = None
        self.time = 0.0

    @property
    def footstep_map(self) -> FootstepMap:
        return self._map

    def reset(self, start: Footstep, monitor: CollisionMonitor) -> Landing:
        self.step, self.time = start, 0.0
        other = self._map.next(start, 0.0, stop=True)  # the other foot stands beside it
        self._swing_from = other
        monitor.observe_step(start, 0.0)
        monitor.observe_step(other, 0.0)
        return Landing(start, start.heading, 0.0)

    def walk(
        self, dphi: float | None, monitor: CollisionMonitor, *, in_place: bool = False
    ) -> Landing:
        assert self.step is not None, "reset() first"
        if in_place or dphi is None:
            nxt = self._map.turn_in_place(self.step, 0.0 if dphi is None else dphi)
            if self.creep:
                c, s = math.cos(nxt.heading), math.sin(nxt.heading)
                nxt = Footstep(
                    nxt.x + self.creep * c, nxt.y + self.creep * s, nxt.heading, nxt.side
                )
        else:
            nxt = self._map.next(self.step, dphi)
        if self.noise > 0.0:
            dx, dy = self.rng.normal(0.0, self.noise, 2)
            nxt = Footstep(nxt.x + float(dx), nxt.y + float(dy), nxt.heading, nxt.side)
        swing_from, self._swing_from = self._swing_from, self.step
        self.step = nxt
        t0, self.time = self.time, self.time + self._map.step_time
        monitor.observe_step(nxt, self.time, swing_from, t0)
        return Landing(nxt, nxt.heading, self.time)


class BipedWalker:
    """The MuJoCo biped through its stride controller, checked at every tick.

    Args:
        biped: a :class:`robot.biped.Biped`; one with default options is made when omitted.
        max_step_time: give up a swing (and report a fall) after this long [s].
    """

    name = "mujoco"

    def __init__(
        self,
        biped: Biped | None = None,
        *,
        max_step_time: float = 5.0,
        obstacles: tuple[Obstacle, ...] = (),
    ) -> None:
        if biped is None:
            from robot.biped import Biped

            biped = Biped(obstacles=obstacles)  # with obstacles: whole-body clearance
        self.biped = biped
        self.max_step_time = max_step_time

    @property
    def footstep_map(self) -> FootstepMap:
        return self.biped.footstep_map

    def _landing(self, td: Touchdown) -> Landing:
        return Landing(td.footstep, float(td.yaw), float(td.time), bool(self.biped.fallen))

    def reset(self, start: Footstep, monitor: CollisionMonitor) -> Landing:
        # The biped stands with its feet either side of a centre point and always starts on
        # the left foot: keep the scene's walking centre and heading.
        x, y = self.biped.footstep_map.centre(start)
        first = self.biped.reset(x=float(x), y=float(y), heading=start.heading)
        b = self.biped
        if b.clearance is None:
            monitor.observe(b.collision_points(), float(b.time))
        else:  # the whole body must start clear (the scene checked the soles only)
            distance, part, i = b.clearance.measure_all(b.data.qpos, float(b.time))
            name = monitor.obstacles[i].name if i >= 0 else ""
            label = f' ("{name}")' if name else ""
            check(
                distance >= 0.0,
                "robot",
                (start.x, start.y),
                f"the {part} must not start inside obstacles[{i}]{label} "
                f"(MuJoCo: {-distance:.3f} m into it)",
            )
            monitor.observe_distance(distance, part)
        return Landing(first, first.heading, float(self.biped.time))

    def walk(
        self, dphi: float | None, monitor: CollisionMonitor, *, in_place: bool = False
    ) -> Landing:
        b = self.biped
        t0 = float(b.time)
        b.command(dphi, in_place=in_place)
        body = b.clearance  # whole-body distances at every physics tick, if the biped has them
        if body is not None:
            body.start_swing()
            dt = float(b.model.opt.timestep)
            monitor.max_motion = max(monitor.max_motion, body.motion_bound(dt))
        while True:
            td = b.tick()
            if body is None:
                monitor.observe(b.collision_points(), float(b.time))
            else:
                monitor.observe_distance(body.clearance, body.part)
            if td is not None:
                return self._landing(td)
            if b.fallen or float(b.time) - t0 > self.max_step_time:
                x, y = (float(v) for v in b.collision_points()[-1])  # the pelvis
                last = b.last_touchdown.footstep
                where = Footstep(x, y, last.heading, other_side(last.side))
                return Landing(where, float("nan"), float(b.time), True)


def make_walker(scene: Scene, model: str | None = None) -> Walker:
    """The walker for ``model`` (default: the scene's)."""
    model = model or scene.model
    if model == "mujoco":
        return BipedWalker(obstacles=scene.obstacles)
    check(model == "step", "model", model, 'must be "step" or "mujoco"')
    return StepWalker(scene.footstep_map, noise=scene.footstep_noise, seed=scene.seed)


class Session:
    """One run of a scene, advanced one touchdown at a time (:meth:`step`).

    Row ``k`` of :attr:`trace` is touchdown ``k`` and the planner's decision taken at it. The
    run is :attr:`done` when the step count or duration is reached, the path's end is reached,
    or the biped fell.

    Args:
        scene: what to run.
        model: ``"step"`` or ``"mujoco"`` (default: the scene's).
        walker: a ready walker (overrides ``model``'s default one).
        steps: run this many touchdowns instead of the scene's length.
    """

    def __init__(
        self,
        scene: Scene,
        *,
        model: str | None = None,
        walker: Walker | None = None,
        steps: int | None = None,
    ) -> None:
        check(steps is None or steps >= 1, "steps", steps, "must be >= 1")
        self.scene = scene
        if walker is not None:
            model = model or getattr(walker, "name", scene.model)
        self.model = model or scene.model
        self.walker = walker if walker is not None else make_walker(scene, self.model)
        self.max_steps = steps if steps is not None else scene.steps
        self.duration = None if steps is not None else scene.duration
        self.planner = NavigationPlanner(
            scene.planner,
            footstep_map=self.walker.footstep_map,
            path=scene.path,
            obstacles=scene.obstacles,
        )
        self.tracker = scene.path.tracker()
        self.monitor = CollisionMonitor(scene.obstacles)
        self.trace = Trace(
            scene=scene_to_document(scene),
            model=self.model,
            obstacle_names=tuple(o.name for o in scene.obstacles),
            inflation=dict(self.planner.inflation),
        )
        self.landing = self.walker.reset(scene.start, self.monitor)
        self.done = False

    @property
    def total_steps(self) -> int | None:
        """Planned number of rows, when known in advance (for progress bars)."""
        if self.max_steps is not None:
            return self.max_steps
        if self.duration is not None:
            return int(self.duration / self.walker.footstep_map.step_time) + 1
        return None

    def step(self) -> TraceRow:
        """Record the current touchdown and the decision taken at it; walk it unless done."""
        check(not self.done, "Session.step", "done", "the run is over")
        land, k = self.landing, len(self.trace.rows)
        step = land.footstep
        decision = None
        if not land.fallen:
            decision = self.planner.decide(step, land.time)
        centre = self.walker.footstep_map.centre(step) if not land.fallen else step.position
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
        if isinstance(self.walker, BipedWalker):  # the step model checks touchdowns only
            self.trace.max_motion_between_checks = self.monitor.max_motion
        reached = bool(decision is not None and decision.reached_end) or self.tracker.reached_end
        self.trace.reached_end = reached
        self.done = (
            land.fallen
            or reached
            or (self.max_steps is not None and k + 1 >= self.max_steps)
            or (self.duration is not None and land.time >= self.duration)
        )
        if not self.done:
            self.monitor.start_swing()
            assert decision is not None
            self.landing = self.walker.walk(decision.dphi, self.monitor, in_place=decision.stop)
        return row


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
