"""What walks the planner's decisions, tick by tick: the footstep map or the MuJoCo biped.

Two walkers serve the same planner code through one :class:`Walker` interface,
``command(dphi)`` once per touchdown then ``tick(monitor)`` until it returns the next
:class:`Landing`:

- :class:`StepWalker`: the footstep map itself is the plant (fast; sweeps and previews), with
  optional Gaussian footstep noise from the scene's seed; a step takes one tick;
- :class:`BipedWalker`: the MuJoCo biped through its stride controller (``Biped.command`` +
  ``tick``), one control tick per tick, checked for collisions at every one (with the scene's
  obstacles: every robot geom at every physics tick, :mod:`robot.clearance`). A fall (or a
  swing that never ends) is reported here, once, as a fallen :class:`Landing`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from app.runs.monitor import CollisionMonitor
from app.scenes.scene import Scene
from app.scenes.schema import SceneError, toml_string
from controllers.errors import ParameterError, check
from controllers.navigation.footstep_map import Footstep, FootstepMap, other_side
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacles import Obstacle
from robot.gait_config import GaitConfig

if TYPE_CHECKING:  # mujoco is imported only when a biped is made
    from robot.biped import Biped, Touchdown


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
    """What walks the planner's decisions: the footstep map or the MuJoCo biped.

    After :meth:`reset`, each touchdown's decision is given to :meth:`command`, then
    :meth:`tick` is called until it returns the next touchdown.
    """

    name: str
    """model name recorded in the trace (``"step"``, ``"mujoco"``)"""
    checks_every_tick: bool
    """whether the robot is checked between touchdowns too (then the monitor's
    ``max_motion`` says how far a point can move unseen, and the trace records it)"""

    @property
    def footstep_map(self) -> FootstepMap:
        """The map the planner should plan with (eq. 25)."""
        ...

    @property
    def limits(self) -> StepLimits:
        """What the walker takes in one step (the planner's ``dphi_max`` stays within)."""
        ...

    def reset(self, start: Footstep, monitor: CollisionMonitor) -> Landing:
        """Stand at ``start``; return the initial stance touchdown at t = 0."""
        ...

    def command(
        self,
        dphi: float | None,
        *,
        length: float | None = None,
        side: float = 0.0,
        in_place: bool = False,
    ) -> None:
        """The next step: heading change ``dphi`` [rad] (``None``: step in place), step
        ``length`` [m] (``None``: nominal) and ``side`` offset [m] of the landing foot (left
        positive, see :class:`controllers.navigation.limits.StepLimits`); with
        ``in_place=True``, a step in place turning by ``dphi`` (the planner's stop and
        ``"turn_in_place"`` fallbacks)."""
        ...

    def tick(self, monitor: CollisionMonitor) -> Landing | None:
        """Advance one tick, reporting robot points to ``monitor``; the touchdown that ended
        the commanded step in this tick (fallen if the robot fell), else ``None``."""
        ...

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        """The obstacles changed (a walker that measures them itself follows)."""
        ...


class StepWalker:
    """The footstep map as the plant: ``p_{k+1} = P~(p_k, dphi)`` (eq. 25) plus optional noise.

    Each :meth:`tick` completes the commanded step.

    Args:
        footstep_map: the plant's map (also the one the planner plans with).
        noise: std of isotropic Gaussian noise added to each footstep [m].
        seed: seed of that noise.
        creep: forward drift of every in-place step along the heading [m] (the MuJoCo biped
            creeps ~3 mm per in-place step); the planner's map does not predict it.
    """

    name = "step"
    checks_every_tick = False  # footsteps are checked at their touchdowns only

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
        self._swing_from: Footstep | None = None  # where the swing foot lifts off
        self.time = 0.0
        self._command: tuple[float | None, float | None, float, bool] | None = None

    @property
    def footstep_map(self) -> FootstepMap:
        return self._map

    @property
    def limits(self) -> StepLimits:
        # It stands in for the biped, so it answers to the biped's step limits.
        return GaitConfig().limits

    def reset(self, start: Footstep, monitor: CollisionMonitor) -> Landing:
        self.step, self.time, self._command = start, 0.0, None
        other = self._map.next(start, 0.0, stop=True)  # the other foot stands beside it
        self._swing_from = other
        monitor.observe_step(start, 0.0)
        monitor.observe_step(other, 0.0)
        return Landing(start, start.heading, 0.0)

    def command(
        self,
        dphi: float | None,
        *,
        length: float | None = None,
        side: float = 0.0,
        in_place: bool = False,
    ) -> None:
        check(self.step is not None, "StepWalker.command", dphi, "reset() first")
        self._command = (dphi, length, side, in_place)

    def tick(self, monitor: CollisionMonitor) -> Landing:
        check(self._command is not None, "StepWalker.tick", None, "command() first")
        assert self.step is not None and self._command is not None
        (dphi, length, side, in_place), self._command = self._command, None
        if in_place or dphi is None:
            nxt = self._map.turn_in_place(self.step, 0.0 if dphi is None else dphi)
            if self.creep:
                c, s = math.cos(nxt.heading), math.sin(nxt.heading)
                nxt = Footstep(
                    nxt.x + self.creep * c, nxt.y + self.creep * s, nxt.heading, nxt.side
                )
        else:
            nxt = self._map.next(self.step, dphi, length=length, side=side)
        if self.noise > 0.0:
            dx, dy = self.rng.normal(0.0, self.noise, 2)
            nxt = Footstep(nxt.x + float(dx), nxt.y + float(dy), nxt.heading, nxt.side)
        swing_from, self._swing_from = self._swing_from, self.step
        self.step = nxt
        t0, self.time = self.time, self.time + self._map.step_time
        monitor.observe_step(nxt, self.time, swing_from, t0)
        return Landing(nxt, nxt.heading, self.time)

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        pass  # the monitor holds them


class BipedWalker:
    """The MuJoCo biped through its stride controller, checked at every control tick.

    Args:
        biped: a :class:`robot.biped.Biped`; one with default options (and ``obstacles``) is
            made when omitted.
        max_step_time: give up a swing (and report a fall) after this long [s].
        obstacles: the scene's obstacles, for the made biped's whole-body clearance (a given
            biped measures the obstacles it was made with).
    """

    name = "mujoco"
    checks_every_tick = True

    def __init__(
        self,
        biped: Biped | None = None,
        *,
        max_step_time: float = 5.0,
        obstacles: Sequence[Obstacle] = (),
    ) -> None:
        if biped is None:
            from robot.biped import Biped

            biped = Biped(obstacles=obstacles)  # with obstacles: whole-body clearance
        self.biped = biped
        self.max_step_time = max_step_time
        self._swing_start = 0.0  # [s] time of the last command

    @property
    def footstep_map(self) -> FootstepMap:
        return self.biped.footstep_map

    @property
    def limits(self) -> StepLimits:
        return self.biped.limits

    def reset(self, start: Footstep, monitor: CollisionMonitor) -> Landing:
        # The biped stands with its feet either side of a centre point and always starts on
        # the left foot: keep the scene's walking centre and heading.
        x, y = self.biped.footstep_map.centre(start)
        first = self.biped.reset(x=float(x), y=float(y), heading=start.heading)
        b = self.biped
        self._swing_start = float(b.time)
        if b.clearance is None:
            monitor.observe(b.collision_points(), float(b.time))
        else:  # the whole body must start clear (the scene checked the soles only)
            distance, part, i = b.clearance.measure_all(b.data.qpos, float(b.time))
            refused = start_overlap(start, monitor.obstacles, (distance, part, i))
            if refused:
                raise ParameterError(refused)
            monitor.observe_distance(distance, part)
        return Landing(first, first.heading, float(b.time))

    def command(
        self,
        dphi: float | None,
        *,
        length: float | None = None,
        side: float = 0.0,
        in_place: bool = False,
    ) -> None:
        b = self.biped
        self._swing_start = float(b.time)
        b.command(dphi, length=length, side=side, in_place=in_place)
        if b.clearance is not None:  # whole-body distances at every physics tick of the swing
            b.clearance.start_swing()

    def tick(self, monitor: CollisionMonitor) -> Landing | None:
        b = self.biped
        td = b.tick()
        body = b.clearance
        if body is None:
            monitor.observe(b.collision_points(), float(b.time))
        else:
            dt = float(b.model.opt.timestep)
            monitor.max_motion = max(monitor.max_motion, body.motion_bound(dt))
            monitor.observe_distance(body.clearance, body.part)
        if td is not None:
            return self._landing(td)
        if b.fallen or float(b.time) - self._swing_start > self.max_step_time:
            x, y = (float(v) for v in b.collision_points()[-1])  # the pelvis
            last = b.last_touchdown.footstep
            where = Footstep(x, y, last.heading, other_side(last.side))
            return Landing(where, float("nan"), float(b.time), True)
        return None

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        self.biped.set_obstacles(obstacles)

    def _landing(self, td: Touchdown) -> Landing:
        return Landing(td.footstep, float(td.yaw), float(td.time), bool(self.biped.fallen))


def start_overlap(
    start: Footstep, obstacles: Sequence[Obstacle], hit: tuple[float, str, int]
) -> str | None:
    """The one-line refusal of a start whose robot reaches into an obstacle, given the
    whole-body ``(distance [m], part, obstacle index)`` of its standing pose (None: clear).
    ``stepsafe play``, ``stepsafe scene check`` and the web's edits say the same."""
    distance, part, i = hit
    if not distance < 0.0:
        return None
    name = obstacles[i].name
    label = f" ({toml_string(name)})" if name else ""  # escaped: one line
    return (
        f"robot = [{start.x!r}, {start.y!r}]: the {part} must not start inside "
        f"obstacles[{i}]{label} (MuJoCo: {-distance:.3f} m into it)"
    )


def check_start(
    scene: Scene,
    *,
    model: str | None = None,
    obstacles: Sequence[Obstacle] | None = None,
    source: str | None = None,
) -> None:
    """On the MuJoCo model (``model``, default the scene's), refuse a start whose standing
    biped overlaps one of ``obstacles`` (default: the scene's) at t = 0
    (:func:`robot.standing.standing_clearance`) with :func:`start_overlap`'s line, after
    ``"{source}: "`` if given (a :class:`SceneError`). The step model's robot is its soles,
    which the scene loader checks already."""
    if (model or scene.model) != "mujoco":
        return
    from robot.standing import standing_clearance

    obstacles = scene.obstacles if obstacles is None else tuple(obstacles)
    refused = start_overlap(scene.start, obstacles, standing_clearance(scene.start, obstacles))
    if refused:
        raise SceneError(f"{source}: {refused}" if source else refused)


def make_walker(scene: Scene, model: str | None = None) -> Walker:
    """The walker for ``model`` (default: the scene's)."""
    model = model or scene.model
    if model == "mujoco":
        return BipedWalker(obstacles=scene.obstacles)
    check(model == "step", "model", model, 'must be "step" or "mujoco"')
    return StepWalker(scene.footstep_map, noise=scene.footstep_noise, seed=scene.seed)
