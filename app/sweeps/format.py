"""The sweep file format: pydantic models (validated like scenes) describing a scene family.

A sweep file is TOML with the same conventions as scenes (units in every field's description,
unknown keys are errors, each error names the file, the field and the value). It describes
*distributions*: ``[path]`` (kinds and their weights, lengths, bends), ``[obstacles]`` (count,
size, yaw, placement on/near the path or as clutter, motion: static, head-on, crossing,
overtaking or a waypoint shuttle, at a speed that is a fraction of the robot's walking speed),
``[[planners]]`` (the planner settings to compare; each key as in a scene's ``[planner]``),
``models``, the run length (``[run]``, from the path length) and the seeds.

Ranges are ``[low, high]`` and drawn uniformly; a range with ``low == high`` is a constant.
Weights are relative (``{ line = 1, sine = 2 }``: a sine path twice as often as a line).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, create_model

from app.scenes.format import Planner

ROBOT_SPEED = 0.24
"""Reference walking speed [m/s] for obstacle speed fractions: the MuJoCo biped's measured
speed (step 0.106 m every 0.45 s; the step model's default map walks 0.222 m/s)."""


class _Table(BaseModel):
    # As the scene format: strict, closed, no NaN or inf.
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


def _range(doc: str, default: list[float], *, ge: float, le: float) -> Any:
    """A ``[low, high]`` field of numbers within ``[ge, le]`` (the type and its Field)."""
    kind = Annotated[list[Annotated[float, Field(ge=ge, le=le)]], Field(min_length=2, max_length=2)]
    field = Field(
        default_factory=lambda: list(default), description=f"{doc}: [low, high], drawn uniformly"
    )
    return kind, field


def _int_range(doc: str, default: list[int], *, ge: int, le: int) -> Any:
    kind = Annotated[list[Annotated[int, Field(ge=ge, le=le)]], Field(min_length=2, max_length=2)]
    field = Field(
        default_factory=lambda: list(default), description=f"{doc}: [low, high], drawn uniformly"
    )
    return kind, field


def _weights(name: str, doc: str, names: tuple[str, ...], default: dict[str, float]) -> Any:
    """A table of relative weights, one per name (the model type and its Field)."""
    fields: dict[str, Any] = {
        n: (float, Field(0.0, ge=0.0, le=1e6, description=f"relative weight of {n} [-]"))
        for n in names
    }
    model = create_model(name, __base__=_Table, __doc__=f"{doc} (relative weights)", **fields)
    return model, Field(default_factory=lambda: model(**default), description=model.__doc__)


PATH_KINDS = ("line", "sine", "points")
PLACEMENTS = ("on_path", "near_path", "clutter")
MOTIONS = ("static", "head_on", "crossing", "overtaking", "shuttle", "pincer")


def _optional(field: Any) -> Any:
    """A scene [planner] field's type, its bounds kept, and ``None`` allowed (unset)."""
    kind = Annotated[field.annotation, *field.metadata] if field.metadata else field.annotation
    return (kind | None, Field(None, description=field.description))


# Every key of a scene's [planner], optional here (unset keys keep the scene defaults).
PlannerSetting = create_model(
    "PlannerSetting",
    __base__=_Table,
    __doc__="one planner setting to compare: a name and any keys of a scene's [planner] table",
    name=(
        str,
        Field(max_length=40, description="label in rows and the report (letters, digits, - _ .)"),
    ),
    **{k: _optional(f) for k, f in Planner.model_fields.items()},
)


class Run(_Table):
    """run length and the stuck detector"""

    length_factor: float = Field(
        2.0,
        gt=0.0,
        le=100.0,
        description="footsteps = ceil(length_factor * path length / step_length) [-]",
    )
    min_steps: int = Field(20, ge=1, le=100_000, description="at least this many footsteps")
    stuck_steps: int = Field(
        30,
        ge=1,
        le=100_000,
        description="stuck: this many footsteps without stuck_progress of path progress",
    )
    stuck_progress: float = Field(
        0.1,
        gt=0.0,
        le=100.0,
        description="path progress [m] that counts as progress for the stuck detector",
    )
    route_corridor: float = Field(
        2.0,
        gt=0.0,
        le=100.0,
        description="route_exists: the route keeps the walking centre within this distance "
        "of the path [m]",
    )


_KindsT, _kinds = _weights("PathKinds", "path kinds", PATH_KINDS, {"line": 1.0})
_LengthT, _length = _range(
    "path length along x (line, sine) or along the points [m]", [5.0, 8.0], ge=0.5, le=1000.0
)
_HeadingT, _heading = _range(
    "direction of the path's start [rad]", [0.0, 0.0], ge=-math.pi, le=math.pi
)
_AmpT, _amp = _range("sine amplitude [m]", [0.2, 0.6], ge=0.0, le=100.0)
_WaveT, _wave = _range("sine wavelength [m]", [3.0, 6.0], ge=0.1, le=1000.0)
_BendsT, _bends = _int_range("interior points of a points path", [1, 3], ge=0, le=50)
_BendT, _bend = _range(
    "heading change at each interior point [rad]", [-0.6, 0.6], ge=-math.pi, le=math.pi
)


class PathSpec(_Table):
    """the desired path: starts at the origin; the robot starts on it, heading along it"""

    kinds: _KindsT = _kinds
    length: _LengthT = _length
    heading: _HeadingT = _heading
    amplitude: _AmpT = _amp
    wavelength: _WaveT = _wave
    bends: _BendsT = _bends
    bend: _BendT = _bend
    interpolation: Literal["linear", "spline"] = Field(
        "spline", description="how a points path joins its points"
    )


_CountT, _count = _int_range("number of obstacles", [2, 6], ge=0, le=1000)
_AxisT, _axis = _range("each semi-axis [m]", [0.15, 0.4], ge=0.01, le=100.0)
_YawT, _yaw = _range("rotation of the a axis [rad]", [0.0, math.pi], ge=-10.0, le=10.0)
_AlongT, _along = _range(
    "where along the path an obstacle sits or meets the robot, as a fraction of the path "
    "length [-]",
    [0.2, 0.85],
    ge=0.0,
    le=1.0,
)
_PlaceT, _place = _weights(
    "Placement",
    "where a static obstacle sits: centred on the path, beside it (near_offset), or anywhere "
    "in the clutter band",
    PLACEMENTS,
    {"on_path": 1.0, "near_path": 1.0},
)
_NearT, _near = _range(
    "lateral offset of near_path obstacles, either side [m]", [0.3, 0.8], ge=0.0, le=100.0
)
_MotionT, _motion = _weights(
    "Motion",
    "how an obstacle moves: static; constant velocity head-on (along the path toward the "
    "robot), crossing (across the path) or overtaking (along the path ahead of the robot, "
    "slower or as fast); shuttle (waypoints back and forth across the path); pincer (two "
    "movers crossing from both sides at once, one obstacle of the count each)",
    MOTIONS,
    {"static": 1.0},
)
_SpeedT, _speed = _range(
    "obstacle speed as a fraction of robot_speed [-]", [0.2, 1.0], ge=0.0, le=100.0
)
_MeetT, _meet = _range(
    "lateral offset of a mover's line from the meeting point on the path [m]",
    [-0.2, 0.2],
    ge=-100.0,
    le=100.0,
)


class ObstacleSpec(_Table):
    """the obstacles: ellipses placed along the path"""

    count: _CountT = _count
    semi_axis: _AxisT = _axis
    yaw: _YawT = _yaw
    along: _AlongT = _along
    placement: _PlaceT = _place
    near_offset: _NearT = _near
    clutter_width: float = Field(
        1.5, gt=0.0, le=100.0, description="half-width of the clutter band about the path [m]"
    )
    motion: _MotionT = _motion
    speed: _SpeedT = _speed
    meet_offset: _MeetT = _meet
    start_clearance: float = Field(
        0.3,
        ge=0.0,
        le=100.0,
        description="an obstacle closer than this to either start foot at t = 0 is re-drawn [m]",
    )


class SweepFile(_Table):
    """a stepsafe sweep: a family of generated scenes, the planner settings and models to run"""

    name: str = Field(
        max_length=40, description="family name (rows, report, generated scene names)"
    )
    description: str = Field("", max_length=10_000, description="what the family probes")
    seed: int = Field(
        0, ge=0, le=2**32 - 1, description="first seed; scene i is generated from seed + i"
    )
    count: int = Field(100, ge=1, le=10_000_000, description="scenes per run when --n is not given")
    models: Annotated[list[Literal["step", "mujoco"]], Field(min_length=1, max_length=2)] = Field(
        default_factory=lambda: ["step"], description="models to run every scene on"
    )
    robot_speed: float = Field(
        ROBOT_SPEED,
        gt=0.0,
        le=10.0,
        description="reference walking speed for obstacle speed fractions [m/s]",
    )
    footstep_noise: float = Field(
        0.0, ge=0.0, le=1.0, description="std of Gaussian noise on each step-model footstep [m]"
    )
    run: Run = Field(default_factory=Run, description=Run.__doc__)
    path: PathSpec = Field(default_factory=PathSpec, description=PathSpec.__doc__)
    obstacles: ObstacleSpec = Field(default_factory=ObstacleSpec, description=ObstacleSpec.__doc__)
    planners: Annotated[list[PlannerSetting], Field(min_length=1, max_length=100)] = Field(  # type: ignore[valid-type]
        default_factory=lambda: [PlannerSetting(name="default")],
        description="planner settings to compare (default: one setting, the scene defaults)",
    )


SWEEP = SweepFile
"""The root of the sweep file format."""
