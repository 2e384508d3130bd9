"""Edit requests the web GUI queues for the live session; each validates and applies itself.

GUI callbacks build one of these frozen dataclasses and hand it to
:meth:`app.web.live.LiveSession.submit`; the simulation thread calls its ``apply(target)``
between ticks, against the small public API of the state it owns (:class:`EditTarget`,
:mod:`app.web.edit_target`). An edit with a bad value raises an :class:`EditError` whose
message is shown in the UI, and changes nothing. Nothing here touches MuJoCo.

This module has the path, planner and run edits and the :data:`Edit` union; the obstacle
edits live in :mod:`app.web.obstacle_edits` and are re-exported here (``edits.MoveObstacle``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from app.scenes.scene import Scene
from app.web import bounds
from app.web.edit_target import EditError, EditTarget, finite
from app.web.obstacle_edits import (
    AddObstacle,
    DeleteObstacle,
    MoveObstacle,
    SetVelocity,
    ShapeObstacle,
    obstacle_index,
    refuse_if_on_robot,
    semi_axes,
)
from app.web.planner_fields import planner_fields
from controllers.errors import ParameterError
from controllers.navigation.config import default_gamma
from controllers.navigation.limits import StepLimits
from controllers.navigation.paths import PolylinePath
from controllers.navigation.planner import PlannerConfig

MAX_SPEED = 8.0
"""Fastest simulation speed the GUI offers [-]."""
MAX_PREVIEW = 40
"""Longest footstep preview [steps]."""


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
        changes = dict(self.changes)
        if (
            "mode" in changes
            and "gamma" not in changes
            and config.gamma == default_gamma(config.mode)
        ):
            # a decay rate at its mode's default follows the mode (the paper's 0.3, the
            # horizon planner's 0.6); one the user set stays
            changes["gamma"] = default_gamma(str(changes["mode"]))
        try:
            new = replace(config, **changes)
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


__all__ = [
    "MAX_PREVIEW",
    "MAX_SPEED",
    "AddObstacle",
    "DeleteObstacle",
    "Edit",
    "EditError",
    "EditTarget",
    "LoadScene",
    "MoveObstacle",
    "Pause",
    "Play",
    "Reset",
    "SetParameters",
    "SetPath",
    "SetPreview",
    "SetSpeed",
    "SetVelocity",
    "ShapeObstacle",
    "SingleStep",
    "finite",
    "obstacle_index",
    "refuse_if_on_robot",
    "semi_axes",
]
