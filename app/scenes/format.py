"""The scene file format: one :class:`~app.scenes.schema.Table` describing every key.

The validator (:func:`app.scenes.schema.validate`) and ``stepsafe scene schema`` (the JSON
Schema) both read :data:`SCENE`, so the documentation, the checks and the schema agree.
Units are in each field's description.
"""

from __future__ import annotations

from typing import Any

from app.scenes.schema import MISSING, Arr, Bool, Int, Num, Str, Table, Tagged, Vec2
from controllers.navigation.config import PLANNER_RANGES
from controllers.navigation.footstep_map import MAP_RANGES, FootstepMap
from controllers.navigation.obstacles import SEMI_AXIS, SPEED, VELOCITY
from controllers.navigation.paths import FUNCTION_PATH_RANGES
from controllers.navigation.planner import PlannerConfig
from controllers.ranges import Range

# Defaults come from the planner's and the map's own, so a scene that omits a key runs exactly
# what the library would; so do the ranges (``*_RANGES``, declared next to each dataclass).
_PC = PlannerConfig()
_FM = FootstepMap()

# Coordinates are bounded so that a typo (1e300) fails here rather than as an overflow mid-run.
_COORD = 1.0e4
SCENE_AXIS_MAX = _COORD
"""Largest semi-axis a scene may give [m] (the library has none: inflation grows ellipses)."""


def _xy(doc: str, default: Any = MISSING) -> Arr:
    return Vec2(doc, default, ge=-_COORD, le=_COORD)


def _num(doc: str, default: float, rng: Range) -> Num:
    return Num(doc=doc, default=default, **rng.bounds())


def _ranged(ranges: dict[str, Range], defaults: object, **docs: str) -> dict[str, Num]:
    """Number fields ``docs`` (name -> description) with the dataclass's ranges and defaults."""
    return {k: _num(doc, getattr(defaults, k), ranges[k]) for k, doc in docs.items()}


def _point_list(doc: str, min_items: int) -> Arr:
    return Arr(doc=doc, items=_xy("a point [x, y] [m]"), min_items=min_items, max_items=10_000)


_FUNCTION_PATH = {
    "slope": _num("slope of the line part of zeta [-]", 0.0, FUNCTION_PATH_RANGES["slope"]),
    "offset": Num(doc="zeta(0) of the line part [m]", default=0.0, ge=-_COORD, le=_COORD),
    "x_start": Num(doc="where the path starts along x [m]", default=0.0, ge=-_COORD, le=_COORD),
    "x_end": Num(doc="where the path ends along x [m]", default=10.0, ge=-_COORD, le=_COORD),
}

PATH = Tagged(
    doc="the desired path: the paper's p_y = zeta(p_x) (line, sine) or a list of points",
    variants={
        "line": Table(doc="zeta(x) = slope * x + offset (eq. 27)", fields=dict(_FUNCTION_PATH)),
        "sine": Table(
            doc="zeta(x) = slope * x + offset + amplitude * sin(2 pi x / wavelength + phase)",
            fields={
                **_FUNCTION_PATH,
                "amplitude": _num("sine amplitude [m]", 0.5, FUNCTION_PATH_RANGES["amplitude"]),
                "wavelength": _num("sine wavelength [m]", 4.0, FUNCTION_PATH_RANGES["wavelength"]),
                "phase": _num("sine phase [rad]", 0.0, FUNCTION_PATH_RANGES["phase"]),
            },
        ),
        "points": Table(
            doc="a path drawn as points, followed by arc length",
            fields={
                "points": _point_list("the path's points [[x, y], ...] [m]", 2),
                "closed": Bool(doc="join the last point to the first", default=False),
                "interpolation": Str(
                    doc="how to join the points", choices=("linear", "spline"), default="linear"
                ),
            },
        ),
    },
)

MOTION = Tagged(
    doc="how the obstacle moves",
    default={"kind": "static"},
    variants={
        "static": Table(doc="does not move"),
        "constant_velocity": Table(
            doc="moves at a constant velocity from its centre at t = 0",
            fields={"velocity": Vec2("velocity [vx, vy] [m/s]", **VELOCITY.bounds())},
        ),
        "waypoints": Table(
            doc="starts at points[0] and moves through the points at a constant speed",
            fields={
                "points": _point_list("waypoints [[x, y], ...] [m]", 2),
                # A waypoint motion must move (speed 0 would be a static obstacle).
                "speed": Num(doc="speed along the waypoints [m/s]", gt=0.0, le=SPEED.upper),
                "loop": Bool(doc="go round again from the last point to the first", default=False),
            },
        ),
    },
)

OBSTACLE = Table(
    doc="an ellipse obstacle (eq. 29, with a rotation)",
    fields={
        "name": Str(doc="label shown in plots and traces", default="", max_length=200),
        "center": _xy("centre [x, y] at t = 0 [m]"),
        "semi_axes": Vec2("semi-axes [a, b] [m]", **SEMI_AXIS.bounds(), le=SCENE_AXIS_MAX),
        "yaw": Num(doc="rotation of the a axis from x [rad]", default=0.0, ge=-1e3, le=1e3),
        "motion": MOTION,
    },
)

SCENE = Table(
    doc="a stepsafe scenario: start, path, obstacles, planner parameters and the model to run",
    one_of=(("steps", "duration"),),
    fields={
        "name": Str(doc="short name", default="", max_length=200),
        "description": Str(doc="what the scene shows", default="", max_length=10_000),
        "model": Str(
            doc="what walks: the footstep map alone or the MuJoCo biped",
            choices=("step", "mujoco"),
            default="step",
        ),
        "steps": Int(doc="number of footsteps to run", ge=1, le=100_000),
        "duration": Num(doc="simulated time to run [s]", gt=0.0, le=36_000.0),
        "seed": Int(doc="random seed (footstep noise)", default=0, ge=0, le=2**32 - 1),
        "footstep_noise": Num(
            doc="std of Gaussian noise added to each footstep on the step model [m]",
            default=0.0,
            ge=0.0,
            le=1.0,
        ),
        "robot": Table(
            doc="the start: stance foot position, walking heading and stance side",
            default={},
            fields={
                "x": Num(doc="stance foot x [m]", default=0.0, ge=-_COORD, le=_COORD),
                "y": Num(doc="stance foot y [m]", default=0.0, ge=-_COORD, le=_COORD),
                "heading": Num(doc="walking heading [rad]", default=0.0, ge=-1e3, le=1e3),
                "side": Str(doc="stance foot", choices=("left", "right"), default="left"),
            },
        ),
        "path": PATH,
        "planner": Table(
            doc="D-CBF/D-CLF planner parameters (eq. 30)",
            default={},
            fields={
                **_ranged(
                    PLANNER_RANGES,
                    _PC,
                    gamma="barrier decay rate gamma (eq. 30) [-]",
                    c3="CLF decay c3 (eq. 28) [-]",
                    p="weight p of the CLF slack d (eq. 30) [-]",
                    dphi_max="heading change bound [rad]",
                    margin="extra safety margin [m]",
                    heading_weight="weight of the heading error in V = e^2 + w psi^2 "
                    "(0: the paper's V = e^2) [m^2/rad^2]",
                    lookahead="line-of-sight distance of the heading term: psi is the heading "
                    "error to path heading - atan(e / lookahead) [m]",
                    footprint="radius covering a foot about its footstep point [m]",
                ),
                "barrier_point": Str(
                    doc='where the barriers are taken: "centre" (walking centre line, obstacles '
                    'grown by half the step width) or "foot" (eq. 29 at the stance foot)',
                    choices=("centre", "foot"),
                    default=_PC.barrier_point,
                ),
                "solver": Str(
                    doc="eq. 30 solver", choices=("exact", "cvxpy", "clarabel"), default=_PC.solver
                ),
                "fallback": Str(
                    doc='what an infeasible step does: "turn_in_place" (step in place turning '
                    'toward a feasible next step) or "stop" (step in place)',
                    choices=("turn_in_place", "stop"),
                    default=_PC.fallback,
                ),
            },
        ),
        "footstep_map": Table(
            doc="footstep map of the step model (the MuJoCo model identifies its own)",
            default={},
            fields=_ranged(
                MAP_RANGES,
                _FM,
                step_length="advance per step [m]",
                step_width="lateral foot spacing [m]",
                heading_gain="realized/commanded dphi [-]",
                heading_bias="heading drift [rad/step]",
                step_time="time per step [s]",
                error_bound="map error bound [m]",
            ),
        ),
        "obstacles": Arr(doc="ellipse obstacles", default=[], items=OBSTACLE, max_items=1000),
    },
)
