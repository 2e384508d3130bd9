"""Edit requests the web GUI queues for the live session; each validates and applies itself.

GUI callbacks build one of these frozen dataclasses and hand it to
:meth:`app.web.live.LiveSession.submit`; the simulation thread calls its ``apply(target)``
between ticks, against the small public API of the state it owns (:class:`EditTarget`). An
edit with a bad value raises an :class:`EditError` whose message is shown in the UI, and
changes nothing. Nothing here touches MuJoCo.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from app.scenes.scene import Scene
from app.web import bounds
from app.web.planner_fields import planner_fields
from controllers.errors import ParameterError, StepsafeError
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle, Static, Waypoints
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.planner import PlannerConfig

MAX_SPEED = 8.0
"""Fastest simulation speed the GUI offers [-]."""
MAX_PREVIEW = 40
"""Longest footstep preview [steps]."""


class EditError(StepsafeError):
    """An edit with a bad value; the message says which value and why."""


class EditTarget(Protocol):
    """What an edit acts on (:class:`app.web.live_run.LiveRun`), between ticks: ``time`` is
    the simulation time [s], ``robot_points()`` the (M, 2) robot points [m] checked for
    collisions now, ``next_sole()`` the (4, 2) sole corners [m] of the footstep committed at
    the last touchdown (None: none), ``check_body(obstacle)`` raises :class:`EditError` if the
    whole robot as it is now would overlap ``obstacle``, ``check_start(obstacles)`` raises it with
    ``stepsafe play``'s line if the robot standing at the scene's start would overlap one of
    ``obstacles`` (so a restart stays possible), ``restart()`` goes back to the start of the
    edited scene."""

    @property
    def time(self) -> float: ...

    @property
    def obstacles(self) -> tuple[Obstacle, ...]: ...

    @property
    def config(self) -> PlannerConfig: ...

    @property
    def limits(self) -> StepLimits: ...

    @property
    def fallen(self) -> bool: ...

    def robot_points(self) -> np.ndarray: ...

    def next_sole(self) -> np.ndarray | None: ...

    def check_body(self, obstacle: Obstacle) -> None: ...

    def check_start(self, obstacles: Sequence[Obstacle]) -> None: ...

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None: ...

    def set_path(self, path: FunctionPath | PolylinePath) -> None: ...

    def set_config(self, config: PlannerConfig) -> None: ...

    def play(self, *, single_step: bool) -> None: ...

    def pause(self) -> None: ...

    def restart(self) -> None: ...

    def set_speed(self, speed: float) -> None: ...

    def set_preview(self, n: int) -> None: ...

    def open(self, scene: Scene) -> None: ...


# --- obstacles ----------------------------------------------------------------------------------


class _ObstacleEdit(ABC):
    """An edit of obstacle ``index``: the obstacle as :meth:`after` leaves it replaces it,
    unless it would cover the robot."""

    index: int

    @abstractmethod
    def after(self, obstacle: Obstacle, t: float) -> Obstacle:
        """The obstacle as this edit leaves it, at simulation time ``t`` [s]."""

    def apply(self, target: EditTarget) -> None:
        obstacles, t = list(target.obstacles), target.time
        obstacle_index(obstacles, self.index)
        new = self.after(obstacles[self.index], t)
        bounds.check_obstacles([new])
        refuse_if_on_robot(new, t, target.robot_points(), target.next_sole())
        target.check_body(new)
        obstacles[self.index] = new
        target.check_start(obstacles)
        target.set_obstacles(obstacles)


@dataclass(frozen=True)
class MoveObstacle(_ObstacleEdit):
    """Put obstacle ``index`` at ``(x, y)`` [m] now (its motion goes on from there), yawed by
    ``yaw`` [rad] (``None``: keep)."""

    index: int
    x: float
    y: float
    yaw: float | None = None

    def after(self, obstacle: Obstacle, t: float) -> Obstacle:
        """Obstacles are stored by their pose at ``t = 0`` plus a motion, so a move to
        ``(x, y)`` at time ``t`` shifts the ``t = 0`` pose (and any waypoints) by
        ``(x, y) - c(t)``."""
        finite("obstacle x, y", self.x, self.y)
        e = obstacle.ellipse
        yaw = e.yaw if self.yaw is None else self.yaw
        finite("obstacle yaw", yaw)
        delta = np.array([self.x, self.y]) - obstacle.center_at(t)
        c0 = (float(e.center[0] + delta[0]), float(e.center[1] + delta[1]))
        return replace(
            obstacle,
            ellipse=Ellipse(c0, e.semi_axes, float(yaw)),
            motion=_translated(obstacle.motion, delta),
        )


@dataclass(frozen=True)
class ShapeObstacle(_ObstacleEdit):
    """Set obstacle ``index``'s semi-axes ``a, b`` [m]."""

    index: int
    a: float
    b: float

    def after(self, obstacle: Obstacle, t: float) -> Obstacle:
        semi_axes(self.a, self.b)
        e = obstacle.ellipse
        return replace(obstacle, ellipse=Ellipse(e.center, (self.a, self.b), e.yaw))


@dataclass(frozen=True)
class SetVelocity(_ObstacleEdit):
    """Obstacle ``index`` moves at ``(vx, vy)`` [m/s] from where it is now ((0, 0): static)."""

    index: int
    vx: float
    vy: float

    def after(self, obstacle: Obstacle, t: float) -> Obstacle:
        """A new velocity keeps the obstacle where it is now: ``c0 = c(t) - v t``."""
        finite("velocity", self.vx, self.vy)
        e, now = obstacle.ellipse, obstacle.center_at(t)
        if self.vx == 0.0 and self.vy == 0.0:
            c0 = (float(now[0]), float(now[1]))
            return replace(obstacle, ellipse=e.moved_to(c0), motion=Static())
        c0 = tuple(float(c) for c in now - np.array([self.vx, self.vy]) * t)
        return replace(
            obstacle, ellipse=e.moved_to(c0), motion=ConstantVelocity((self.vx, self.vy))
        )


@dataclass(frozen=True)
class AddObstacle:
    """A new static obstacle at ``(x, y)`` [m] with semi-axes ``a, b`` [m]."""

    x: float
    y: float
    a: float = 0.25
    b: float = 0.25
    name: str = ""

    def obstacle(self, count: int) -> Obstacle:
        """The new obstacle, the ``count + 1``-th (static: ``c0 = (x, y)`` at any time)."""
        finite("obstacle x, y", self.x, self.y)
        semi_axes(self.a, self.b)
        name = self.name or f"obstacle {count + 1}"
        return Obstacle(Ellipse((float(self.x), float(self.y)), (self.a, self.b)), name=name)

    def apply(self, target: EditTarget) -> None:
        obstacles, t = target.obstacles, target.time
        new = self.obstacle(len(obstacles))
        bounds.check_obstacles([new])
        refuse_if_on_robot(new, t, target.robot_points(), target.next_sole())
        target.check_body(new)
        target.check_start([*obstacles, new])
        target.set_obstacles([*obstacles, new])


@dataclass(frozen=True)
class DeleteObstacle:
    index: int

    def apply(self, target: EditTarget) -> None:
        obstacles = list(target.obstacles)
        obstacle_index(obstacles, self.index)
        del obstacles[self.index]
        target.set_obstacles(obstacles)


# --- path and planner ---------------------------------------------------------------------------


@dataclass(frozen=True)
class SetPath:
    """A drawn path through ``points`` (N, 2) [m]."""

    points: tuple[tuple[float, float], ...]
    closed: bool = False
    interpolation: str = "linear"

    def path(self) -> PolylinePath:
        """The drawn path; refuses fewer than two distinct points, non-finite ones, and what
        the scene format would not hold (:func:`app.web.bounds.check_points`)."""
        n = len(self.points) if isinstance(self.points, tuple | list) else -1
        if n > bounds.MAX_POINTS:
            raise EditError(f"path: {n} points: at most {bounds.MAX_POINTS} allowed")
        try:
            pts = np.asarray(self.points, dtype=float)
        except (TypeError, ValueError, OverflowError):
            pts = np.zeros((0, 3))
        if pts.ndim != 2 or pts.shape[1] != 2 or not len(pts):
            raise EditError(f"path: {max(n, 0)} point(s): need at least 2 distinct points")
        if not np.all(np.isfinite(pts)):
            raise EditError("path: points must be finite numbers")
        bounds.check_points(pts.tolist(), self.closed, self.interpolation)
        try:
            return PolylinePath(
                points=tuple(map(tuple, pts.tolist())),
                closed=self.closed,
                interpolation=self.interpolation,  # type: ignore[arg-type]
            )
        except ParameterError as exc:
            raise EditError(f"path: {exc}") from None

    def apply(self, target: EditTarget) -> None:
        target.set_path(self.path())


@dataclass(frozen=True, init=False)
class SetParameters:
    """Planner parameters applied at the next decision, by :class:`PlannerConfig` field name:
    ``SetParameters(gamma=0.5, mode="paper")``; a fixed ``step_length`` [m] may be ``None``
    (the walker's nominal step)."""

    changes: tuple[tuple[str, object], ...]

    def __init__(self, **changes: object) -> None:
        object.__setattr__(self, "changes", tuple(changes.items()))

    def config(self, config: PlannerConfig, limits: StepLimits | None = None) -> PlannerConfig:
        """``config`` with these parameters, validated by :class:`PlannerConfig` and against
        the walker's ``limits`` (``StepLimits.admit``)."""
        known = {f.name: f for f in planner_fields(type(config))}
        for k, v in self.changes:
            if k not in known:
                raise EditError(f"planner: no parameter {bounds.short(k)}")
            problem = known[k].kind_problem(v)
            if problem is not None:
                raise EditError(f"{k} = {bounds.short(v)}: {problem}")
        try:
            new = replace(config, **dict(self.changes))
            if limits is not None:
                limits.admit(new)
            return new
        except ParameterError as exc:
            raise EditError(str(exc)) from None

    def apply(self, target: EditTarget) -> None:
        # The current step's decision is committed already, so this acts at the next one.
        target.set_config(self.config(target.config, target.limits))


# --- the run ------------------------------------------------------------------------------------


def _refuse_if_fallen(target: EditTarget) -> None:
    if target.fallen:
        raise EditError("the robot fell: reset first")


@dataclass(frozen=True)
class Play:
    def apply(self, target: EditTarget) -> None:
        _refuse_if_fallen(target)
        target.play(single_step=False)


@dataclass(frozen=True)
class Pause:
    def apply(self, target: EditTarget) -> None:
        target.pause()


@dataclass(frozen=True)
class SingleStep:
    """Run to the next touchdown, then pause."""

    def apply(self, target: EditTarget) -> None:
        _refuse_if_fallen(target)
        target.play(single_step=True)


@dataclass(frozen=True)
class Reset:
    """Back to the start of the (edited) scene; the trace starts again."""

    def apply(self, target: EditTarget) -> None:
        target.restart()


@dataclass(frozen=True)
class SetSpeed:
    """Simulated seconds per wall-clock second [-]."""

    speed: float

    def value(self) -> float:
        finite("speed", self.speed)
        if not 0.0 < self.speed <= MAX_SPEED:
            raise EditError(f"speed = {self.speed!r}: must be in (0, {MAX_SPEED:g}]")
        return float(self.speed)

    def apply(self, target: EditTarget) -> None:
        target.set_speed(self.value())


@dataclass(frozen=True)
class SetPreview:
    """How many footsteps the preview plans ahead."""

    n: int

    def value(self) -> int:
        ok = isinstance(self.n, int) and not isinstance(self.n, bool)
        if not (ok and 0 <= self.n <= MAX_PREVIEW):
            raise EditError(
                f"preview = {bounds.short(self.n)}: must be an integer in [0, {MAX_PREVIEW}]"
            )
        return self.n

    def apply(self, target: EditTarget) -> None:
        target.set_preview(self.value())


@dataclass(frozen=True)
class LoadScene:
    """Replace the session's scene (already loaded by the caller from an allowed place)."""

    scene: object

    def apply(self, target: EditTarget) -> None:
        if not isinstance(self.scene, Scene):
            raise EditError(f"scene {self.scene!r}: not a scene")
        target.open(self.scene)


Edit = (
    MoveObstacle
    | ShapeObstacle
    | SetVelocity
    | AddObstacle
    | DeleteObstacle
    | SetPath
    | SetParameters
    | Play
    | Pause
    | SingleStep
    | Reset
    | SetSpeed
    | SetPreview
    | LoadScene
)


# --- validation ---------------------------------------------------------------------------------


def finite(name: str, *values: float) -> None:
    """Refuse anything but finite real numbers (NaN, infinities, booleans, strings, an int
    too large for a float), naming the field."""
    for v in values:
        ok = isinstance(v, int | float) and not isinstance(v, bool)
        try:
            ok = ok and math.isfinite(float(v))
        except OverflowError:
            ok = False
        if not ok:
            raise EditError(f"{name} = {bounds.short(v)}: must be a finite number")


def semi_axes(a: float, b: float) -> None:
    """Refuse semi-axes [m] that are not finite and positive."""
    finite("semi-axes", a, b)
    if not (a > 0.0 and b > 0.0):
        raise EditError(f"semi-axes = ({a!r}, {b!r}): must both be > 0")


def obstacle_index(obstacles: Sequence[Obstacle], index: int) -> None:
    ok = isinstance(index, int) and not isinstance(index, bool)
    if not (ok and 0 <= index < len(obstacles)):
        raise EditError(f"obstacle {bounds.short(index)}: no such obstacle (have {len(obstacles)})")


def _translated(motion: Static | ConstantVelocity | Waypoints, delta: np.ndarray):
    if isinstance(motion, Waypoints):
        pts = tuple((float(x + delta[0]), float(y + delta[1])) for x, y in motion.points)
        return replace(motion, points=pts)
    return motion


def refuse_if_on_robot(
    obstacle: Obstacle, t: float, robot_points: np.ndarray, next_sole: np.ndarray | None = None
) -> None:
    """Refuse an obstacle whose ellipse at time ``t`` [s] covers any robot point (M, 2) [m],
    or a corner (4, 2) [m] of the committed next footstep's sole: no decision can step away
    from either any more (the D-CBF needs the robot in the safe set when it decides)."""
    e = obstacle.ellipse_at(t)
    label = f' "{obstacle.name}"' if obstacle.name else ""
    if bool(e.contains(np.atleast_2d(robot_points)).any()):
        raise EditError(f"obstacle{label}: would be dropped onto the robot")
    if next_sole is not None and bool(e.contains(next_sole).any()):
        raise EditError(f"obstacle{label}: would be dropped onto the robot's next footstep")
