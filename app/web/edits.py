"""Edit requests the web GUI queues for the live session, and their validation.

GUI callbacks build one of these frozen dataclasses and hand it to
:meth:`app.web.live.LiveSession.submit`; the simulation thread validates it against the state it
owns (:func:`obstacle_after`, :func:`path_from_points`, :func:`config_after`) and applies it,
or refuses it with an :class:`EditError` whose message is shown in the UI. Nothing here
touches MuJoCo.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from controllers.errors import ParameterError, StepsafeError
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle, Static, Waypoints
from controllers.navigation.paths import PolylinePath
from controllers.navigation.planner import PlannerConfig


class EditError(StepsafeError):
    """An edit with a bad value; the message says which value and why."""


# --- requests -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class MoveObstacle:
    """Put obstacle ``index`` at ``(x, y)`` [m] now (its motion goes on from there), yawed by
    ``yaw`` [rad] (``None``: keep)."""

    index: int
    x: float
    y: float
    yaw: float | None = None


@dataclass(frozen=True)
class ShapeObstacle:
    """Set obstacle ``index``'s semi-axes ``a, b`` [m]."""

    index: int
    a: float
    b: float


@dataclass(frozen=True)
class SetVelocity:
    """Obstacle ``index`` moves at ``(vx, vy)`` [m/s] from where it is now ((0, 0): static)."""

    index: int
    vx: float
    vy: float


@dataclass(frozen=True)
class AddObstacle:
    """A new static obstacle at ``(x, y)`` [m] with semi-axes ``a, b`` [m]."""

    x: float
    y: float
    a: float = 0.25
    b: float = 0.25
    name: str = ""


@dataclass(frozen=True)
class DeleteObstacle:
    index: int


@dataclass(frozen=True)
class SetPath:
    """A drawn path through ``points`` (N, 2) [m]."""

    points: tuple[tuple[float, float], ...]
    closed: bool = False
    interpolation: str = "linear"


@dataclass(frozen=True)
class SetParameters:
    """Planner parameters of eq. 30 applied at the next touchdown (``None``: keep)."""

    gamma: float | None = None
    c3: float | None = None
    p: float | None = None
    dphi_max: float | None = None


@dataclass(frozen=True)
class Play:
    pass


@dataclass(frozen=True)
class Pause:
    pass


@dataclass(frozen=True)
class SingleStep:
    """Run to the next touchdown, then pause."""


@dataclass(frozen=True)
class Reset:
    """Back to the start of the (edited) scene; the trace starts again."""


@dataclass(frozen=True)
class SetSpeed:
    """Simulated seconds per wall-clock second [-]."""

    speed: float


@dataclass(frozen=True)
class SetPreview:
    """How many footsteps the preview plans ahead."""

    n: int


@dataclass(frozen=True)
class LoadScene:
    """Replace the session's scene (already loaded by the caller from an allowed place)."""

    scene: object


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

MAX_SPEED = 8.0
"""Fastest simulation speed the GUI offers [-]."""
MAX_PREVIEW = 40
"""Longest footstep preview [steps]."""


# --- validation ---------------------------------------------------------------------------------


def finite(name: str, *values: float) -> None:
    """Refuse NaN and infinities, naming the field."""
    for v in values:
        if not (isinstance(v, int | float) and math.isfinite(v)):
            raise EditError(f"{name} = {v!r}: must be a finite number")


def obstacle_index(obstacles: Sequence[Obstacle], index: int) -> None:
    if not (isinstance(index, int) and 0 <= index < len(obstacles)):
        raise EditError(f"obstacle {index!r}: no such obstacle (have {len(obstacles)})")


def _translated(motion: Static | ConstantVelocity | Waypoints, delta: np.ndarray):
    if isinstance(motion, Waypoints):
        pts = tuple((float(x + delta[0]), float(y + delta[1])) for x, y in motion.points)
        return replace(motion, points=pts)
    return motion


def obstacle_after(obstacle: Obstacle, edit: Edit, t: float) -> Obstacle:
    """The obstacle as ``edit`` leaves it, at simulation time ``t`` [s].

    Obstacles are stored by their pose at ``t = 0`` plus a motion, so a move to ``(x, y)`` at
    time ``t`` shifts the ``t = 0`` pose (and any waypoints) by ``(x, y) - c(t)``; a new
    velocity keeps the obstacle where it is now: ``c0 = c(t) - v t``.
    """
    e = obstacle.ellipse
    now = obstacle.center_at(t)
    if isinstance(edit, MoveObstacle):
        finite("obstacle x, y", edit.x, edit.y)
        yaw = e.yaw if edit.yaw is None else edit.yaw
        finite("obstacle yaw", yaw)
        delta = np.array([edit.x, edit.y]) - now
        c0 = (float(e.center[0] + delta[0]), float(e.center[1] + delta[1]))
        return replace(
            obstacle,
            ellipse=Ellipse(c0, e.semi_axes, float(yaw)),
            motion=_translated(obstacle.motion, delta),
        )
    if isinstance(edit, ShapeObstacle):
        finite("semi-axes", edit.a, edit.b)
        if not (edit.a > 0.0 and edit.b > 0.0):
            raise EditError(f"semi-axes = ({edit.a!r}, {edit.b!r}): must both be > 0")
        return replace(obstacle, ellipse=Ellipse(e.center, (edit.a, edit.b), e.yaw))
    if isinstance(edit, SetVelocity):
        finite("velocity", edit.vx, edit.vy)
        if edit.vx == 0.0 and edit.vy == 0.0:
            c0 = (float(now[0]), float(now[1]))
            return replace(obstacle, ellipse=e.moved_to(c0), motion=Static())
        v = np.array([edit.vx, edit.vy])
        c0 = tuple(float(c) for c in now - v * t)
        return replace(
            obstacle, ellipse=e.moved_to(c0), motion=ConstantVelocity((edit.vx, edit.vy))
        )
    raise TypeError(f"not an obstacle edit: {edit!r}")


def new_obstacle(edit: AddObstacle, t: float, count: int) -> Obstacle:
    """A static obstacle at the edit's place at time ``t`` [s] (static: ``c0 = (x, y)``)."""
    finite("obstacle x, y", edit.x, edit.y)
    finite("semi-axes", edit.a, edit.b)
    if not (edit.a > 0.0 and edit.b > 0.0):
        raise EditError(f"semi-axes = ({edit.a!r}, {edit.b!r}): must both be > 0")
    name = edit.name or f"obstacle {count + 1}"
    return Obstacle(Ellipse((float(edit.x), float(edit.y)), (edit.a, edit.b)), name=name)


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


def path_from_points(edit: SetPath) -> PolylinePath:
    """The drawn path; refuses fewer than two distinct points or non-finite ones."""
    pts = np.asarray(edit.points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or not len(pts):
        raise EditError(f"path: {len(edit.points)} point(s): need at least 2 distinct points")
    if not np.all(np.isfinite(pts)):
        raise EditError("path: points must be finite numbers")
    try:
        return PolylinePath(
            points=tuple(map(tuple, pts.tolist())),
            closed=edit.closed,
            interpolation=edit.interpolation,  # type: ignore[arg-type]
        )
    except ParameterError as exc:
        raise EditError(f"path: {exc}") from None


def config_after(
    config: PlannerConfig, edit: SetParameters, limits: StepLimits | None = None
) -> PlannerConfig:
    """The planner parameters with ``edit`` applied, validated by :class:`PlannerConfig` and
    against the walker's ``limits``."""
    changes = {k: getattr(edit, k) for k in ("gamma", "c3", "p", "dphi_max")}
    changes = {k: v for k, v in changes.items() if v is not None}
    for k, v in changes.items():
        finite(k, v)
    try:
        new = replace(config, **changes)
        if limits is not None:
            limits.admit(new)
        return new
    except ParameterError as exc:
        raise EditError(str(exc)) from None


def speed_of(edit: SetSpeed) -> float:
    finite("speed", edit.speed)
    if not 0.0 < edit.speed <= MAX_SPEED:
        raise EditError(f"speed = {edit.speed!r}: must be in (0, {MAX_SPEED:g}]")
    return float(edit.speed)


def preview_of(edit: SetPreview) -> int:
    if not (isinstance(edit.n, int) and 0 <= edit.n <= MAX_PREVIEW):
        raise EditError(f"preview = {edit.n!r}: must be an integer in [0, {MAX_PREVIEW}]")
    return edit.n
