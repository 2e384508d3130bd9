"""The scene file format: pydantic models describing every key (:data:`SCENE` is the root).

The validator (:func:`app.scenes.schema.validate`) and ``stepsafe scene schema`` (the JSON
Schema, :func:`app.scenes.schema.json_schema`) both read these models, so the documentation,
the checks and the schema agree. Units are in each field's description. The numeric ranges of
the planner, the footstep map, the obstacles and the paths are the library's own (``*_RANGES``,
``SEMI_AXIS``, ... declared next to each dataclass); so are the defaults, so a scene that omits
a key runs exactly what the library would. Coordinates are bounded (+-1e4 m) so that a typo
(1e300) fails here rather than as an overflow mid-run.

The models are strict (a string is never read as a number, nor a float as an integer; TOML
integers are accepted as floats), closed (unknown keys are errors) and refuse NaN and inf.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from controllers.navigation.config import HORIZON_GAMMA, PAPER_GAMMA, PLANNER_RANGES
from controllers.navigation.footstep_map import MAP_RANGES
from controllers.navigation.obstacles import SEMI_AXIS, SPEED, VELOCITY
from controllers.navigation.paths import FUNCTION_PATH_RANGES
from controllers.navigation.planner import PlannerConfig
from controllers.ranges import Range
from robot.identified import walker_map

_PC = PlannerConfig()
_FM = walker_map()  # the step model walks the biped's own map unless a scene says otherwise
_COORD = 1.0e4
SCENE_AXIS_MAX = _COORD
"""Largest semi-axis a scene may give [m] (the library has none: inflation grows ellipses)."""


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


def _num(doc: str, default: Any = ..., rng: Range | None = None, **bounds: float) -> Any:
    """A number field: description ``doc``, ``default`` (``...``: required), the bounds of
    ``rng`` and/or ``bounds``."""
    return Field(default, description=doc, **(rng.bounds() if rng else {}), **bounds)


def _pair(**bounds: float) -> Any:
    """The type of a pair ``[x, y]`` of numbers within ``bounds``."""
    return Annotated[list[Annotated[float, Field(**bounds)]], Field(min_length=2, max_length=2)]


XY = _pair(ge=-_COORD, le=_COORD)
MAX_POINTS = 10_000
"""Most points of a path or a waypoint motion (a drawn path in the web app too)."""
PointList = Annotated[list[XY], Field(min_length=2, max_length=MAX_POINTS)]
_FP, _P, _M = FUNCTION_PATH_RANGES, PLANNER_RANGES, MAP_RANGES


class Line(_Table):
    """zeta(x) = slope * x + offset (eq. 27)"""

    kind: Literal["line"] = Field(description="kind of this variant")
    slope: float = _num("slope of the line part of zeta [-]", 0.0, _FP["slope"])
    offset: float = _num("zeta(0) of the line part [m]", 0.0, ge=-_COORD, le=_COORD)
    x_start: float = _num("where the path starts along x [m]", 0.0, ge=-_COORD, le=_COORD)
    x_end: float = _num("where the path ends along x [m]", 10.0, ge=-_COORD, le=_COORD)


class Sine(Line):
    """zeta(x) = slope * x + offset + amplitude * sin(2 pi x / wavelength + phase)"""

    kind: Literal["sine"] = Field(description="kind of this variant")  # type: ignore[assignment]
    amplitude: float = _num("sine amplitude [m]", 0.5, _FP["amplitude"])
    wavelength: float = _num("sine wavelength [m]", 4.0, _FP["wavelength"])
    phase: float = _num("sine phase [rad]", 0.0, _FP["phase"])


class Points(_Table):
    """a path drawn as points, followed by arc length"""

    kind: Literal["points"] = Field(description="kind of this variant")
    points: PointList = Field(description="the path's points [[x, y], ...] [m]")
    closed: bool = Field(False, description="join the last point to the first")
    interpolation: Literal["linear", "spline"] = Field(
        "linear", description="how to join the points"
    )


class Static(_Table):
    """does not move"""

    kind: Literal["static"] = Field(description="kind of this variant")


class ConstantVelocity(_Table):
    """moves at a constant velocity from its centre at t = 0"""

    kind: Literal["constant_velocity"] = Field(description="kind of this variant")
    velocity: _pair(**VELOCITY.bounds()) = Field(description="velocity [vx, vy] [m/s]")


class Waypoints(_Table):
    """starts at points[0] and moves through the points at a constant speed"""

    kind: Literal["waypoints"] = Field(description="kind of this variant")
    points: PointList = Field(description="waypoints [[x, y], ...] [m]")
    # A waypoint motion must move (speed 0 would be a static obstacle).
    speed: float = _num("speed along the waypoints [m/s]", gt=0.0, le=SPEED.upper)
    loop: bool = Field(False, description="go round again from the last point to the first")


class Obstacle(_Table):
    """an ellipse obstacle (eq. 29, with a rotation)"""

    name: str = Field("", max_length=200, description="label shown in plots and traces")
    center: XY = Field(description="centre [x, y] at t = 0 [m]")
    semi_axes: _pair(**SEMI_AXIS.bounds(), le=SCENE_AXIS_MAX) = Field(
        description="semi-axes [a, b] [m]"
    )
    yaw: float = _num("rotation of the a axis from x [rad]", 0.0, ge=-1e3, le=1e3)
    motion: Annotated[Static | ConstantVelocity | Waypoints, Field(discriminator="kind")] = Field(
        default_factory=lambda: Static(kind="static"), description="how the obstacle moves"
    )


class Robot(_Table):
    """the start: stance foot position, walking heading and stance side"""

    x: float = _num("stance foot x [m]", 0.0, ge=-_COORD, le=_COORD)
    y: float = _num("stance foot y [m]", 0.0, ge=-_COORD, le=_COORD)
    heading: float = _num("walking heading [rad]", 0.0, ge=-1e3, le=1e3)
    side: Literal["left", "right"] = Field("left", description="stance foot")


class Planner(_Table):
    """D-CBF/D-CLF planner parameters (eq. 30)"""

    gamma: float | None = _num(
        f"barrier decay rate gamma (eq. 30) [-] (default: {PAPER_GAMMA} in the paper mode, "
        f"{HORIZON_GAMMA} in the horizon mode)",
        None,
        _P["gamma"],
    )
    c3: float = _num("CLF decay c3 (eq. 28) [-]", _PC.c3, _P["c3"])
    p: float = _num("weight p of the CLF slack d (eq. 30) [-]", _PC.p, _P["p"])
    dphi_max: float = _num("heading change bound [rad]", _PC.dphi_max, _P["dphi_max"])
    margin: float = _num("extra safety margin [m]", _PC.margin, _P["margin"])
    heading_weight: float = _num(
        "weight of the heading error in V = e^2 + w psi^2 (0: the paper's V = e^2) [m^2/rad^2]",
        _PC.heading_weight,
        _P["heading_weight"],
    )
    lookahead: float = _num(
        "line-of-sight distance of the heading term: psi is the heading error to path heading "
        "- atan(e / lookahead) [m]",
        _PC.lookahead,
        _P["lookahead"],
    )
    footprint: float = _num(
        "radius covering a foot about its footstep point [m]", _PC.footprint, _P["footprint"]
    )
    barrier_point: Literal["centre", "foot"] = Field(
        _PC.barrier_point,
        description='where the barriers are taken: "centre" (walking centre line, obstacles '
        'grown by half the step width) or "foot" (eq. 29 at the stance foot)',
    )
    solver: Literal["exact", "cvxpy", "clarabel"] = Field(_PC.solver, description="eq. 30 solver")
    fallback: Literal["turn_in_place", "stop"] = Field(
        _PC.fallback,
        description='what an infeasible step does: "turn_in_place" (step in place turning '
        'toward a feasible next step) or "stop" (step in place)',
    )
    barrier: Literal["distance", "containment"] = Field(
        _PC.barrier,
        description='the barrier: "distance" (exact signed distance of the footprint disc to '
        'the obstacle) or "containment" (eq. 29 on an ellipse containing the grown obstacle)',
    )
    step_length: float | None = _num(
        "step length commanded every step in the paper mode [m] (omitted: the walker's nominal "
        "step; within the walker's limits, see `stepsafe scene check`)",
        _PC.step_length,
        _P["step_length"],
    )
    mode: Literal["horizon", "paper"] = Field(
        _PC.mode,
        description='"horizon" (receding-horizon planner over heading, step length and side '
        'step) or "paper" (eq. 30: one step, heading only, as in the paper)',
    )
    horizon: int = _num("steps the horizon planner plans ahead [steps]", _PC.horizon, _P["horizon"])
    beam: int = _num(
        "partial sequences the horizon search keeps per step [-]", _PC.beam, _P["beam"]
    )
    speed_uncertainty: float = _num(
        "how fast a moving obstacle's predicted position may err [m/s]",
        _PC.speed_uncertainty,
        _P["speed_uncertainty"],
    )
    barrier_cap: float = _num(
        "the horizon planner's barrier is min(B, barrier_cap) [m]",
        _PC.barrier_cap,
        _P["barrier_cap"],
    )
    track_weight: float = _num(
        "weight of e^2 + heading_weight psi^2 per planned step [1/m]",
        _PC.track_weight,
        _P["track_weight"],
    )
    turn_weight: float = _num(
        "weight of |dphi| per planned step [m/rad]", _PC.turn_weight, _P["turn_weight"]
    )
    side_weight: float = _num(
        "weight of the side step squared per planned step [1/m]",
        _PC.side_weight,
        _P["side_weight"],
    )
    length_change_weight: float = _num(
        "weight of the step length change squared per planned step [1/m]",
        _PC.length_change_weight,
        _P["length_change_weight"],
    )
    progress_epsilon: float = _num(
        "a plan gaining less progress than this over the horizon is blocked [m]",
        _PC.progress_epsilon,
        _P["progress_epsilon"],
    )
    hold_steps: int = _num(
        "a plan's last stance must stay clear of moving obstacles this many steps more [steps]",
        _PC.hold_steps,
        _P["hold_steps"],
    )
    detour_weight: float = _num(
        "weight of the detour static obstacles impose beyond the horizon [-]",
        _PC.detour_weight,
        _P["detour_weight"],
    )


class Map(_Table):
    """footstep map of the step model; each key defaults to the biped's identified map
    (robot/identified_map.json), the one the MuJoCo model walks"""

    step_length: float = _num("advance per step [m]", _FM.step_length, _M["step_length"])
    step_width: float = _num("lateral foot spacing [m]", _FM.step_width, _M["step_width"])
    heading_gain: float = _num("realized/commanded dphi [-]", _FM.heading_gain, _M["heading_gain"])
    heading_bias: float = _num("heading drift [rad/step]", _FM.heading_bias, _M["heading_bias"])
    step_time: float = _num("time per step [s]", _FM.step_time, _M["step_time"])
    error_bound: float = _num("map error bound [m]", _FM.error_bound, _M["error_bound"])


ONE_OF = ("steps", "duration")
"""Exactly one of these keys must be given."""


class SceneFile(_Table):
    """a stepsafe scenario: start, path, obstacles, planner parameters and the model to run"""

    model_config = ConfigDict(
        json_schema_extra={"allOf": [{"oneOf": [{"required": [k]} for k in ONE_OF]}]}
    )

    name: str = Field("", max_length=200, description="short name")
    description: str = Field("", max_length=10_000, description="what the scene shows")
    model: Literal["step", "mujoco"] = Field(
        "step", description="what walks: the footstep map alone or the MuJoCo biped"
    )
    steps: int | None = Field(None, ge=1, le=100_000, description="number of footsteps to run")
    duration: float | None = _num("simulated time to run [s]", None, gt=0.0, le=36_000.0)
    seed: int = Field(0, ge=0, le=2**32 - 1, description="random seed (footstep noise)")
    footstep_noise: float = _num(
        "std of Gaussian noise added to each footstep on the step model [m]", 0.0, ge=0.0, le=1.0
    )
    robot: Robot = Field(default_factory=Robot, description=Robot.__doc__)
    path: Annotated[Line | Sine | Points, Field(discriminator="kind")] = Field(
        description="the desired path: the paper's p_y = zeta(p_x) (line, sine) or a list of points"
    )
    planner: Planner = Field(default_factory=Planner, description=Planner.__doc__)
    footstep_map: Map = Field(default_factory=Map, description=Map.__doc__)
    obstacles: Annotated[list[Obstacle], Field(max_length=1000)] = Field(
        default_factory=list, description="ellipse obstacles"
    )

    @model_validator(mode="before")
    @classmethod
    def _exactly_one_of(cls, value: Any) -> Any:
        # After the unknown keys (as a reader fixes those first): pydantic reports them then.
        if isinstance(value, dict) and set(value) <= set(cls.model_fields):
            present = [k for k in ONE_OF if k in value]
            if len(present) != 1:
                found = f"found {', '.join(present)}" if present else "found neither"
                raise ValueError(f"exactly one of {' or '.join(ONE_OF)} is required ({found})")
        return value


SCENE = SceneFile
"""The root of the scene format."""
