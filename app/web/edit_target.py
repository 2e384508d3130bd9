"""What the web's edits act on and how they refuse: :class:`EditTarget` (the live run's public
API between ticks), :class:`EditError` (a refused value, its message shown in the UI) and
:func:`finite`, the number check every edit uses. The edits themselves: :mod:`app.web.edits`
(path, planner, run) and :mod:`app.web.obstacle_edits`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np

from app.scenes.scene import Scene
from app.web import bounds
from controllers.errors import StepsafeError
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacles import Obstacle
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.planner import PlannerConfig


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
