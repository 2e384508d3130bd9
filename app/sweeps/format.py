"""The sweep file format: one schema tree (the scene schema's nodes) describing a scene family.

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
from dataclasses import replace

from app.scenes.format import SCENE
from app.scenes.schema import Arr, Int, Num, Str, Table, Vec2

ROBOT_SPEED = 0.24
"""Reference walking speed [m/s] for obstacle speed fractions: the MuJoCo biped's measured
speed (step 0.106 m every 0.45 s; the step model's default map walks 0.222 m/s)."""


def _range(doc: str, default: list[float], *, ge: float, le: float) -> Arr:
    return Vec2(f"{doc}: [low, high], drawn uniformly", default, ge=ge, le=le)


def _int_range(doc: str, default: list[int], *, ge: int, le: int) -> Arr:
    items = Int(ge=ge, le=le)
    return Arr(
        doc=f"{doc}: [low, high], drawn uniformly",
        default=default,
        items=items,
        min_items=2,
        max_items=2,
    )


def _weights(doc: str, names: tuple[str, ...], default: dict[str, float]) -> Table:
    fields = {n: Num(doc=f"relative weight of {n} [-]", default=0.0, ge=0.0, le=1e6) for n in names}
    return Table(doc=f"{doc} (relative weights; at least one > 0)", default=default, fields=fields)


PATH_KINDS = ("line", "sine", "points")
PLACEMENTS = ("on_path", "near_path", "clutter")
MOTIONS = ("static", "head_on", "crossing", "overtaking", "shuttle")

_PLANNER = SCENE.fields["planner"]
assert isinstance(_PLANNER, Table)

PLANNER_SETTING = Table(
    doc="one planner setting to compare: a name and any keys of a scene's [planner] table "
    "(the others keep the scene defaults)",
    fields={
        "name": Str(doc="label in rows and the report (letters, digits, - _ .)", max_length=40),
        **{k: replace(v, default=None) for k, v in _PLANNER.fields.items()},
    },
)

SWEEP = Table(
    doc="a stepsafe sweep: a family of generated scenes, the planner settings and models to run",
    fields={
        "name": Str(doc="family name (rows, report, generated scene names)", max_length=40),
        "description": Str(doc="what the family probes", default="", max_length=10_000),
        "seed": Int(
            doc="first seed; scene i is generated from seed + i", default=0, ge=0, le=2**32 - 1
        ),
        "count": Int(doc="scenes per run when --n is not given", default=100, ge=1, le=10_000_000),
        "models": Arr(
            doc="models to run every scene on",
            default=["step"],
            items=Str(choices=("step", "mujoco")),
            min_items=1,
            max_items=2,
        ),
        "robot_speed": Num(
            doc="reference walking speed for obstacle speed fractions [m/s]",
            default=ROBOT_SPEED,
            gt=0.0,
            le=10.0,
        ),
        "footstep_noise": Num(
            doc="std of Gaussian noise on each step-model footstep [m]", default=0.0, ge=0.0, le=1.0
        ),
        "run": Table(
            doc="run length and the stuck detector",
            default={},
            fields={
                "length_factor": Num(
                    doc="footsteps = ceil(length_factor * path length / step_length) [-]",
                    default=2.0,
                    gt=0.0,
                    le=100.0,
                ),
                "min_steps": Int(doc="at least this many footsteps", default=20, ge=1, le=100_000),
                "stuck_steps": Int(
                    doc="stuck: this many footsteps without stuck_progress of path progress",
                    default=30,
                    ge=1,
                    le=100_000,
                ),
                "stuck_progress": Num(
                    doc="path progress [m] that counts as progress for the stuck detector",
                    default=0.1,
                    gt=0.0,
                    le=100.0,
                ),
            },
        ),
        "path": Table(
            doc="the desired path: starts at the origin; the robot starts on it, heading along it",
            default={},
            fields={
                "kinds": _weights("path kinds", PATH_KINDS, {"line": 1.0}),
                "length": _range(
                    "path length along x (line, sine) or along the points [m]",
                    [5.0, 8.0],
                    ge=0.5,
                    le=1000.0,
                ),
                "heading": _range(
                    "direction of the path's start [rad]", [0.0, 0.0], ge=-math.pi, le=math.pi
                ),
                "amplitude": _range("sine amplitude [m]", [0.2, 0.6], ge=0.0, le=100.0),
                "wavelength": _range("sine wavelength [m]", [3.0, 6.0], ge=0.1, le=1000.0),
                "bends": _int_range("interior points of a points path", [1, 3], ge=0, le=50),
                "bend": _range(
                    "heading change at each interior point [rad]",
                    [-0.6, 0.6],
                    ge=-math.pi,
                    le=math.pi,
                ),
                "interpolation": Str(
                    doc="how a points path joins its points",
                    choices=("linear", "spline"),
                    default="spline",
                ),
            },
        ),
        "obstacles": Table(
            doc="the obstacles: ellipses placed along the path",
            default={},
            fields={
                "count": _int_range("number of obstacles", [2, 6], ge=0, le=1000),
                "semi_axis": _range("each semi-axis [m]", [0.15, 0.4], ge=0.01, le=100.0),
                "yaw": _range("rotation of the a axis [rad]", [0.0, math.pi], ge=-10.0, le=10.0),
                "along": _range(
                    "where along the path an obstacle sits or meets the robot, as a fraction "
                    "of the path length [-]",
                    [0.2, 0.85],
                    ge=0.0,
                    le=1.0,
                ),
                "placement": _weights(
                    "where a static obstacle sits: centred on the path, beside it "
                    "(near_offset), or anywhere in the clutter band",
                    PLACEMENTS,
                    {"on_path": 1.0, "near_path": 1.0},
                ),
                "near_offset": _range(
                    "lateral offset of near_path obstacles, either side [m]",
                    [0.3, 0.8],
                    ge=0.0,
                    le=100.0,
                ),
                "clutter_width": Num(
                    doc="half-width of the clutter band about the path [m]",
                    default=1.5,
                    gt=0.0,
                    le=100.0,
                ),
                "motion": _weights(
                    "how an obstacle moves: static; constant velocity head-on (along the path "
                    "toward the robot), crossing (across the path) or overtaking (along the "
                    "path ahead of the robot, slower or as fast); shuttle (waypoints back and "
                    "forth across the path)",
                    MOTIONS,
                    {"static": 1.0},
                ),
                "speed": _range(
                    "obstacle speed as a fraction of robot_speed [-]", [0.2, 1.0], ge=0.0, le=100.0
                ),
                "meet_offset": _range(
                    "lateral offset of a mover's line from the meeting point on the path [m]",
                    [-0.2, 0.2],
                    ge=-100.0,
                    le=100.0,
                ),
                "start_clearance": Num(
                    doc="an obstacle closer than this to either start foot at t = 0 is re-drawn "
                    "[m]",
                    default=0.3,
                    ge=0.0,
                    le=100.0,
                ),
            },
        ),
        "planners": Arr(
            doc="planner settings to compare (default: one setting, the scene defaults)",
            default=[{"name": "default"}],
            items=PLANNER_SETTING,
            min_items=1,
            max_items=100,
        ),
    },
)
