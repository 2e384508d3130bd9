"""The web's obstacle edits: move, shape, set the velocity of, add and delete an obstacle.

Each is a frozen dataclass the GUI queues (:mod:`app.web.edits` has the others and the
:data:`~app.web.edits.Edit` union); ``apply(target)`` validates it against the live run
(:class:`~app.web.edit_target.EditTarget`) and refuses, with an
:class:`~app.web.edit_target.EditError`, an obstacle that would cover the robot as it stands,
its committed next footstep, its whole body, or its start.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from app.web import bounds
from app.web.edit_target import EditError, EditTarget, finite
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle, Static, Waypoints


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


# --- validation ---------------------------------------------------------------------------------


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
