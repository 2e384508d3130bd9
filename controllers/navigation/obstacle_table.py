"""The obstacles of one decision as arrays: their fixed shapes (:class:`ObstacleArrays`) and
their predicted centres at every step of the horizon (:class:`ObstacleTable`), what the disc
covers (:mod:`~controllers.navigation.cover`) and the body cover measure against."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.navigation.footprint import obstacle_speed
from controllers.navigation.obstacles import ConstantVelocity, Obstacle


@dataclass(frozen=True)
class ObstacleArrays:
    """What :class:`ObstacleTable` needs of K obstacles that does not change with time (kept
    by the planner between decisions: the obstacles change only when they are set).

    Attributes:
        centres: (K, 2) centres at time 0 [m]; axes (K, 2) semi-axes [m]; yaw (K,) [rad].
        circle, moving (K,) bool; reach (K,) the larger semi-axis [m]; speed (K,) [m/s].
        linear: (K,) bool, moving at a constant ``velocity`` (K, 2) [m/s] (0 elsewhere).
    """

    centres: np.ndarray
    axes: np.ndarray
    yaw: np.ndarray
    circle: np.ndarray
    reach: np.ndarray
    speed: np.ndarray
    moving: np.ndarray
    linear: np.ndarray
    velocity: np.ndarray

    @staticmethod
    def of(obstacles: Sequence[Obstacle]) -> ObstacleArrays:
        k = len(obstacles)
        axes = np.array([o.ellipse.semi_axes for o in obstacles], float).reshape(k, 2)
        linear = np.array([isinstance(o.motion, ConstantVelocity) for o in obstacles], bool)
        velocity = np.zeros((k, 2))
        for i in np.flatnonzero(linear):
            velocity[i] = np.asarray(obstacles[i].motion.velocity, dtype=float)
        return ObstacleArrays(
            centres=np.array([o.ellipse.center for o in obstacles], float).reshape(k, 2),
            axes=axes,
            yaw=np.array([o.ellipse.yaw for o in obstacles], float),
            circle=axes[:, 0] == axes[:, 1],
            reach=axes.max(axis=1) if k else np.zeros(0),
            speed=np.array([obstacle_speed(o) for o in obstacles], float),
            moving=np.array([o.moving for o in obstacles], bool),
            linear=linear,
            velocity=velocity,
        )


@dataclass(frozen=True)
class ObstacleTable:
    """The obstacles of one decision as arrays (K obstacles), and their predicted centres.

    Attributes:
        centres: (T, K, 2) centres at the horizon's touchdown times ``now + j T`` [m].
        mids: (T, K, 2) centres at the middle of the step ending there, ``now + (j - 1/2) T``.
        axes: (K, 2) semi-axes [m]; yaw (K,) [rad]; circle (K,) bool.
        reach: (K,) the larger semi-axis [m].
        speed: (K,) speed bounds [m/s]; moving (K,) bool.
        index: (K,) the obstacles' indices in the planner's list (after the broad phase).
    """

    centres: np.ndarray
    mids: np.ndarray
    axes: np.ndarray
    yaw: np.ndarray
    circle: np.ndarray
    reach: np.ndarray
    speed: np.ndarray
    moving: np.ndarray
    index: np.ndarray

    @staticmethod
    def of(
        obstacles: Sequence[Obstacle],
        now: float,
        step_time: float,
        depth: int,
        arrays: ObstacleArrays | None = None,
    ) -> ObstacleTable:
        """The table for touchdowns ``j = 0..depth`` after ``now`` [s]; ``arrays``: the
        obstacles' fixed arrays if kept (:meth:`ObstacleArrays.of` of ``obstacles``)."""
        fixed = ObstacleArrays.of(obstacles) if arrays is None else arrays
        k = len(obstacles)
        times = now + step_time * np.arange(depth + 1)
        centres = np.broadcast_to(fixed.centres, (depth + 1, k, 2)).copy()
        mids = centres.copy()
        if fixed.linear.any():  # constant velocity: the centre plus velocity x time
            i = np.flatnonzero(fixed.linear)
            v = fixed.velocity[None, i, :]
            centres[:, i] = fixed.centres[None, i] + v * times[:, None, None]
            mids[:, i] = fixed.centres[None, i] + v * (times - 0.5 * step_time)[:, None, None]
        for i in np.flatnonzero(fixed.moving & ~fixed.linear):
            o = obstacles[i]
            centres[:, i] = [o.center_at(float(t)) for t in times]
            mids[:, i] = [o.center_at(float(t) - 0.5 * step_time) for t in times]
        return ObstacleTable(
            centres=centres,
            mids=mids,
            axes=fixed.axes,
            yaw=fixed.yaw,
            circle=fixed.circle,
            reach=fixed.reach,
            speed=fixed.speed,
            moving=fixed.moving,
            index=np.arange(k),
        )

    def __len__(self) -> int:
        return len(self.index)

    def subset(self, keep: np.ndarray) -> ObstacleTable:
        """The obstacles where ``keep`` (K,) bool is set."""
        return ObstacleTable(
            self.centres[:, keep],
            self.mids[:, keep],
            self.axes[keep],
            self.yaw[keep],
            self.circle[keep],
            self.reach[keep],
            self.speed[keep],
            self.moving[keep],
            self.index[keep],
        )
