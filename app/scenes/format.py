"""The scene file format: one :class:`~app.scenes.schema.Table` describing every key.

The validator (:func:`app.scenes.schema.validate`) and ``stepsafe scene schema`` (the JSON
Schema) both read :data:`SCENE`, so the documentation, the checks and the schema agree.
Units are in each field's description.
"""

from __future__ import annotations

from typing import Any

from app.scenes.schema import MISSING, Arr, Bool, Int, Num, Str, Table, Tagged, Vec2
from controllers.navigation.footstep_map import FootstepMap
from controllers.navigation.planner import PlannerConfig

# Defaults come from the planner's and the map's own, so a scene that omits a key runs exactly
# what the library would.
_PC = PlannerConfig()
_FM = FootstepMap()

# Coordinates are bounded so that a typo (1e300) fails here rather than as an overflow mid-run.
_COORD = 1.0e4


def _xy(doc: str, default: Any = MISSING) -> Arr:
    return Vec2(doc, default, ge=-_COORD, le=_COORD)


def _point_list(doc: str, min_items: int) -> Arr:
    return Arr(doc=doc, items=_xy("a point [x, y] [m]"), min_items=min_items, max_items=10_000)


_FUNCTION_PATH = {
    "slope": Num(doc="slope of the line part of zeta [-]", default=0.0, ge=-1e3, le=1e3),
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
                "amplitude": Num(doc="sine amplitude [m]", default=0.5, ge=-1e3, le=1e3),
                "wavelength": Num(doc="sine wavelength [m]", default=4.0, gt=0.0, le=_COORD),
                "phase": Num(doc="sine phase [rad]", default=0.0, ge=-1e3, le=1e3),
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
            fields={"velocity": Vec2("velocity [vx, vy] [m/s]", ge=-100.0, le=100.0)},
        ),
        "waypoints": Table(
            doc="starts at points[0] and moves through the points at a constant speed",
            fields={
                "points": _point_list("waypoints [[x, y], ...] [m]", 2),
                "speed": Num(doc="speed along the waypoints [m/s]", gt=0.0, le=100.0),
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
        "semi_axes": Vec2("semi-axes [a, b] [m]", gt=0.0, le=_COORD),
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
                "gamma": Num(
                    doc="barrier decay rate gamma (eq. 30) [-]", default=_PC.gamma, gt=0, le=1
                ),
                "c3": Num(doc="CLF decay c3 (eq. 28) [-]", default=_PC.c3, ge=0.0, le=1.0),
                "p": Num(doc="weight p of the CLF slack d (eq. 30) [-]", default=_PC.p, gt=0.0),
                "dphi_max": Num(
                    doc="heading change bound [rad]", default=_PC.dphi_max, gt=0.0, le=3.2
                ),
                "margin": Num(doc="extra safety margin [m]", default=_PC.margin, ge=0.0, le=100.0),
                "heading_weight": Num(
                    doc="weight of the heading error in V = e^2 + w psi^2 (0: the paper's V = e^2) "
                    "[m^2/rad^2]",
                    default=_PC.heading_weight,
                    ge=0.0,
                    le=1e3,
                ),
                "lookahead": Num(
                    doc="line-of-sight distance of the heading term: psi is the heading error "
                    "to path heading - atan(e / lookahead) [m]",
                    default=_PC.lookahead,
                    gt=0.0,
                    le=1e6,
                ),
                "footprint": Num(
                    doc="radius covering a foot about its footstep point [m]",
                    default=_PC.footprint,
                    ge=0.0,
                    le=10.0,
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
            fields={
                "step_length": Num(
                    doc="advance per step [m]", default=_FM.step_length, ge=0.0, le=10.0
                ),
                "step_width": Num(
                    doc="lateral foot spacing [m]", default=_FM.step_width, ge=0.0, le=10.0
                ),
                "heading_gain": Num(
                    doc="realized/commanded dphi [-]", default=_FM.heading_gain, gt=0, le=10
                ),
                "heading_bias": Num(
                    doc="heading drift [rad/step]", default=_FM.heading_bias, ge=-1, le=1
                ),
                "step_time": Num(doc="time per step [s]", default=_FM.step_time, gt=0.0, le=100.0),
                "error_bound": Num(
                    doc="map error bound [m]", default=_FM.error_bound, ge=0.0, le=10.0
                ),
            },
        ),
        "obstacles": Arr(doc="ellipse obstacles", default=[], items=OBSTACLE, max_items=1000),
    },
)
