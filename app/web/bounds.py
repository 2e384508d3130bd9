"""The bounds every live edit passes, whatever sent it (a GUI field, a raw websocket message, a
gizmo drag, a click): the scene file format's, plus physical limits of an editor.

:class:`~app.web.live_run.LiveRun` calls :func:`check_obstacles`, :func:`check_path` and
:func:`check_config` before it changes its run, so no edit reaches the planner with a value a
scene file could not hold; the edits check the obstacle they make here too, before they test it
against the robot (a 1e308 semi-axis would overflow there). Refusals are
:class:`~app.scenes.schema.SceneError` or :class:`~controllers.errors.ParameterError`.
The changed part is written as a scene document
(:func:`app.scenes.scene.scene_to_document`) and validated against the format's own nodes
(:class:`app.scenes.format.Obstacle`, the path variants, :class:`~app.scenes.format.Planner`): the
same ranges and messages as a TOML file (coordinates within +-1e4 m, at most 10,000 points, the
planner's parameter ranges). A scene loaded from a file is validated by the format already.

On top of the format, values typed into the live editor are held to what a walking biped can
meet (the biped walks ~0.24 m/s on 0.1 m steps; the drawn ground is 20 m wide); a scene file
may hold larger ones:

- :data:`MAX_OBSTACLE_SPEED`: an obstacle's speed, 10 m/s (a sprinting person; the biped
  cannot step away from anything faster within one 0.45 s step anyway);
- :data:`MAX_SEMI_AXIS`: an obstacle's semi-axes, 10 m (an obstacle as wide as the ground);
- :data:`MAX_PATH_LENGTH`: a drawn path's length, 1 km (over an hour of walking).

The planner's parameters are held to their declared ranges
(:data:`controllers.navigation.config.PLANNER_RANGES`) and to the walker's limits
(:meth:`StepLimits.admit`: the turn bound, a fixed step length).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from app.scenes import format as scene_format
from app.scenes.scene import Scene, scene_to_document
from app.scenes.schema import validate
from controllers.errors import ParameterError
from controllers.navigation.footstep_map import Footstep
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacles import ConstantVelocity, Obstacle, Waypoints
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.planner import PlannerConfig
from robot.identified import walker_map

MAX_OBSTACLE_SPEED = 10.0
"""Fastest obstacle a live edit may set [m/s] (see the module docstring)."""
MAX_SEMI_AXIS = 10.0
"""Largest obstacle semi-axis a live edit may set [m]."""
MAX_PATH_LENGTH = 1000.0
"""Longest path a live edit may draw [m]."""
MAX_POINTS: int = scene_format.MAX_POINTS
"""Most points of a drawn path (the scene format's limit)."""
MAX_TEXT = 40 * MAX_POINTS
"""Longest text a GUI field may hold [characters]: the points field at ~40 per point."""

_PATHS = {"line": scene_format.Line, "sine": scene_format.Sine, "points": scene_format.Points}


def short(value: object, limit: int = 60) -> str:
    """``value`` as a refusal message quotes it: its ``repr`` cut to ``limit`` characters, or
    ``<list of N items>`` for a longer container or string (a refused value may be huge)."""
    if isinstance(value, list | tuple | dict | str | bytes) and len(value) > limit:
        return f"<{type(value).__name__} of {len(value)} items>"
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


_TEMPLATE = Scene(
    name="",
    description="",
    start=Footstep(0.0, 0.0, 0.0, "left"),
    path=PolylinePath(points=((0.0, 0.0), (1.0, 0.0))),
    obstacles=(),
    planner=PlannerConfig(),
    footstep_map=walker_map(),
    steps=1,
)


def check_obstacles(obstacles: Sequence[Obstacle]) -> None:
    """Refuse obstacles a scene file could not hold or that exceed the editor's limits."""
    if not obstacles:
        return
    doc = scene_to_document(_TEMPLATE.with_(obstacles=tuple(obstacles)))
    for o, item in zip(obstacles, doc["obstacles"], strict=True):
        label = f'obstacle "{o.name}"' if o.name else "obstacle"
        validate(item, scene_format.Obstacle, source=label)
        a, b = o.ellipse.semi_axes
        if max(a, b) > MAX_SEMI_AXIS:
            raise ParameterError(
                f"{label}: semi-axes = ({a!r}, {b!r}): must be <= {MAX_SEMI_AXIS:g} m"
            )
        speed = _speed(o)
        if speed > MAX_OBSTACLE_SPEED:
            raise ParameterError(
                f"{label}: speed = {speed:.6g}: must be <= {MAX_OBSTACLE_SPEED:g} m/s"
            )


def _speed(o: Obstacle) -> float:
    if isinstance(o.motion, ConstantVelocity):
        return math.hypot(*o.motion.velocity)
    if isinstance(o.motion, Waypoints):
        return float(o.motion.speed)
    return 0.0


def check_points(points: list[list[float]], closed: bool, interpolation: str) -> None:
    """Refuse drawn points [[x, y], ...] [m] a scene file could not hold (before a path is
    built from them: a path through 1e308 would overflow). Fewer than two are left to
    :class:`~controllers.navigation.paths.PolylinePath`'s own message."""
    if len(points) < 2:
        return
    doc = {"kind": "points", "points": points, "closed": closed, "interpolation": interpolation}
    validate(doc, scene_format.Points, source="path")


def check_path(path: FunctionPath | PolylinePath, *, drawn: bool = True) -> None:
    """Refuse a path a scene file could not hold; a ``drawn`` one also longer than
    :data:`MAX_PATH_LENGTH`."""
    doc = scene_to_document(_TEMPLATE.with_(path=path))["path"]
    validate(doc, _PATHS[doc["kind"]], source="path")
    if drawn and not path.length <= MAX_PATH_LENGTH:
        raise ParameterError(f"path: length = {path.length:.6g}: must be <= {MAX_PATH_LENGTH:g} m")


def check_config(config: PlannerConfig, limits: StepLimits | None = None) -> None:
    """Refuse planner parameters a scene file could not hold, and (given the walker's
    ``limits``) ones the walker cannot follow (its own :meth:`StepLimits.admit`, so the web
    and a scene file give the same message)."""
    doc = scene_to_document(_TEMPLATE.with_(planner=config))["planner"]
    validate(doc, scene_format.Planner, source="planner")
    if limits is not None:
        limits.admit(config)
