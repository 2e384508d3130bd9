"""Scenes: a start, a desired path, obstacles, planner parameters and the model to run.

A scene is read from TOML (:func:`load_scene`, :func:`loads_scene`; every file through
:func:`read_scene_text`), validated against :data:`app.scenes.format.SCENE` (pydantic models)
and turned into the planner's own objects (paths, obstacles,
:class:`~controllers.navigation.planner.PlannerConfig`). :func:`dump_scene` writes it back as
TOML text that loads to an equal :class:`Scene`. Shipped scenes live in ``static_scenes``.
"""

from __future__ import annotations

import errno
import math
import os
import stat
import tomllib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from app.scenes.format import SCENE
from app.scenes.schema import SceneError, format_value, toml_string, validate
from controllers.errors import StepsafeError
from controllers.navigation.footprint import first_overlap
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle, Static, Waypoints
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.planner import PlannerConfig
from robot.gait_config import GaitConfig
from robot.identified import walker_map

Model = Literal["step", "mujoco"]
Path_ = FunctionPath | PolylinePath

_MAP_FIELDS = ("step_length", "step_width", "heading_gain", "heading_bias", "step_time")


@dataclass(frozen=True)
class Scene:
    """A scenario, in the planner's own types.

    Attributes:
        start: initial stance touchdown (position [m], heading [rad], side).
        path: the desired path.
        obstacles: the (uninflated) obstacles.
        planner: planner parameters (eq. 30).
        footstep_map: the step model's footstep map (eq. 25); the MuJoCo model uses its own.
        model: what walks by default.
        steps, duration: run length in footsteps or simulated seconds [s] (exactly one set).
        seed: seed of the footstep noise.
        footstep_noise: std of Gaussian noise added to each footstep on the step model [m].
    """

    name: str
    description: str
    start: Footstep
    path: Path_
    obstacles: tuple[Obstacle, ...]
    planner: PlannerConfig
    footstep_map: FootstepMap
    model: Model = "step"
    steps: int | None = None
    duration: float | None = None
    seed: int = 0
    footstep_noise: float = 0.0

    def with_(self, **changes: Any) -> Scene:
        """A copy with some fields changed, e.g. ``scene.with_(model="mujoco", steps=20)``."""
        if "steps" in changes and changes["steps"] is not None:
            changes.setdefault("duration", None)
        if "duration" in changes and changes["duration"] is not None:
            changes.setdefault("steps", None)
        return replace(self, **changes)


# --- document (validated dict) <-> Scene -------------------------------------------------------


def _pair(v: list[float]) -> tuple[float, float]:
    return (float(v[0]), float(v[1]))


def _path_from(doc: dict[str, Any]) -> Path_:
    kind = doc["kind"]
    if kind == "points":
        return PolylinePath(
            points=tuple(_pair(p) for p in doc["points"]),
            closed=doc["closed"],
            interpolation=doc["interpolation"],
        )
    keys = ("slope", "offset", "x_start", "x_end")
    extra = ("amplitude", "wavelength", "phase") if kind == "sine" else ()
    return FunctionPath(kind=kind, **{k: doc[k] for k in keys + extra})


def _path_doc(path: Path_) -> dict[str, Any]:
    if isinstance(path, PolylinePath):
        return {
            "kind": "points",
            "points": [list(p) for p in path.points],
            "closed": path.closed,
            "interpolation": path.interpolation,
        }
    doc: dict[str, Any] = {"kind": path.kind}
    names = ["slope", "offset", "x_start", "x_end"]
    if path.kind == "sine":
        names += ["amplitude", "wavelength", "phase"]
    doc.update({k: float(getattr(path, k)) for k in names})
    return doc


def _motion_from(doc: dict[str, Any]) -> Static | ConstantVelocity | Waypoints:
    if doc["kind"] == "constant_velocity":
        return ConstantVelocity(velocity=_pair(doc["velocity"]))
    if doc["kind"] == "waypoints":
        return Waypoints(
            points=tuple(_pair(p) for p in doc["points"]), speed=doc["speed"], loop=doc["loop"]
        )
    return Static()


def _motion_doc(motion: Static | ConstantVelocity | Waypoints) -> dict[str, Any]:
    if isinstance(motion, ConstantVelocity):
        return {"kind": "constant_velocity", "velocity": list(motion.velocity)}
    if isinstance(motion, Waypoints):
        return {
            "kind": "waypoints",
            "points": [list(p) for p in motion.points],
            "speed": float(motion.speed),
            "loop": motion.loop,
        }
    return {"kind": "static"}


@contextmanager
def _field(source: str, where: str) -> Iterator[None]:
    """Re-raise a domain object's validation error as a SceneError naming file and field."""
    try:
        yield
    except StepsafeError as exc:
        raise SceneError(f"{source}: {where}: {exc}") from None


def scene_from_document(doc: dict[str, Any], *, source: str) -> Scene:
    """Build a :class:`Scene` from a parsed TOML document; errors are :class:`SceneError`."""
    doc = validate(doc, SCENE, source=source)
    path_doc = doc["path"]
    if path_doc["kind"] != "points" and not path_doc["x_end"] > path_doc["x_start"]:
        raise SceneError(
            f"{source}: path.x_end = {format_value(path_doc['x_end'])}: "
            f"must be > path.x_start ({format_value(path_doc['x_start'])})"
        )
    robot = doc["robot"]
    with _field(source, "robot"):
        start = Footstep(robot["x"], robot["y"], robot["heading"], robot["side"])
    with _field(source, "path"):
        path = _path_from(path_doc)
    obstacles = []
    for i, o in enumerate(doc["obstacles"]):
        motion = o["motion"]
        if motion["kind"] == "waypoints" and o["center"] != motion["points"][0]:
            raise SceneError(
                f"{source}: obstacles[{i}].center = {format_value(o['center'])}: must equal "
                f"motion.points[0] = {format_value(motion['points'][0])} (the motion starts there)"
            )
        with _field(source, f"obstacles[{i}]"):
            ellipse = Ellipse(
                center=_pair(o["center"]), semi_axes=_pair(o["semi_axes"]), yaw=o["yaw"]
            )
            obstacles.append(Obstacle(ellipse=ellipse, motion=_motion_from(motion), name=o["name"]))
    with _field(source, "planner"):
        planner = PlannerConfig(**doc["planner"])
    try:  # the MuJoCo biped's limits: the step model stands in for it
        GaitConfig().limits.admit(planner, name="planner")
    except StepsafeError as exc:
        raise SceneError(f"{source}: {exc}") from None
    with _field(source, "footstep_map"):
        footstep_map = _scene_map(doc["footstep_map"])
    # Both feet stand at t = 0: the stance foot and, beside it, the other one.
    # Their soles (rectangles), not only their centres, must be clear.
    other = footstep_map.next(start, 0.0, stop=True)
    hit = first_overlap(obstacles, (start, other))
    if hit is not None:
        i, j, depth = hit
        name = obstacles[i].name
        label = f" ({toml_string(name)})" if name else ""  # escaped: one line
        foot = "" if j == 0 else f"the {other.side} foot beside it "
        raise SceneError(
            f"{source}: robot = [{start.x!r}, {start.y!r}]: "
            f"{foot}must not start inside obstacles[{i}]{label} "
            f"(its sole reaches {depth:.3f} m into it)"
        )
    return Scene(
        name=doc["name"],
        description=doc["description"],
        start=start,
        path=path,
        obstacles=tuple(obstacles),
        planner=planner,
        footstep_map=footstep_map,
        model=doc["model"],
        steps=doc.get("steps"),
        duration=doc.get("duration"),
        seed=doc["seed"],
        footstep_noise=doc["footstep_noise"],
    )


def _scene_map(given: dict[str, float]) -> FootstepMap:
    """The step model's map: the biped's (:func:`robot.identified.walker_map`, with its
    step-length and side-step terms) with the scene's keys; ``source`` says which."""
    biped = walker_map()
    if all(getattr(biped, k) == v for k, v in given.items()):
        return biped
    return biped.with_(**given, source="scene")


def scene_to_document(scene: Scene) -> dict[str, Any]:
    """The scene as a TOML-shaped dict (the inverse of :func:`scene_from_document`)."""
    doc: dict[str, Any] = {"name": scene.name, "description": scene.description}
    doc["model"] = scene.model
    if scene.steps is not None:
        doc["steps"] = scene.steps
    if scene.duration is not None:
        doc["duration"] = float(scene.duration)
    doc["seed"] = scene.seed
    doc["footstep_noise"] = float(scene.footstep_noise)
    s = scene.start
    doc["robot"] = {"x": float(s.x), "y": float(s.y), "heading": float(s.heading), "side": s.side}
    doc["path"] = _path_doc(scene.path)
    c = scene.planner
    doc["planner"] = {
        "gamma": float(c.gamma),
        "c3": float(c.c3),
        "p": float(c.p),
        "dphi_max": float(c.dphi_max),
        "margin": float(c.margin),
        "heading_weight": float(c.heading_weight),
        "lookahead": float(c.lookahead),
        "footprint": float(c.footprint),
        "barrier_point": c.barrier_point,
        "solver": c.solver,
        "fallback": c.fallback,
        "barrier": c.barrier,
        "mode": c.mode,
        "horizon": int(c.horizon),
        "beam": int(c.beam),
        "speed_uncertainty": float(c.speed_uncertainty),
        "barrier_cap": float(c.barrier_cap),
        "track_weight": float(c.track_weight),
        "turn_weight": float(c.turn_weight),
        "side_weight": float(c.side_weight),
        "length_change_weight": float(c.length_change_weight),
        "progress_epsilon": float(c.progress_epsilon),
        "detour_weight": float(c.detour_weight),
        "hold_steps": int(c.hold_steps),
    }
    if c.step_length is not None:  # TOML has no null: omitted is the nominal step
        doc["planner"]["step_length"] = float(c.step_length)
    m = scene.footstep_map
    doc["footstep_map"] = {k: float(getattr(m, k)) for k in (*_MAP_FIELDS, "error_bound")}
    doc["obstacles"] = [
        {
            "name": o.name,
            "center": list(o.ellipse.center),
            "semi_axes": list(o.ellipse.semi_axes),
            "yaw": float(o.ellipse.yaw),
            "motion": _motion_doc(o.motion),
        }
        for o in scene.obstacles
    ]
    return doc


# --- TOML text ---------------------------------------------------------------------------------


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        # repr is the shortest string that reads back to the same double.
        text = repr(value)
        return text if math.isfinite(value) else ("nan" if math.isnan(value) else text)
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"cannot write {type(value).__name__} as TOML")


def dump_scene(scene: Scene) -> str:
    """The scene as TOML text; ``loads_scene(dump_scene(s)) == s``."""
    doc = scene_to_document(scene)
    lines: list[str] = []
    tables = [k for k, v in doc.items() if isinstance(v, dict)]
    arrays = [k for k, v in doc.items() if isinstance(v, list) and v and isinstance(v[0], dict)]
    for key, value in doc.items():
        if key not in tables and key not in arrays and value != []:
            lines.append(f"{key} = {_toml_value(value)}")
    for key in tables:
        lines += ["", f"[{key}]"] + [f"{k} = {_toml_value(v)}" for k, v in doc[key].items()]
    for key in arrays:
        for item in doc[key]:
            lines += ["", f"[[{key}]]"] + [f"{k} = {_toml_value(v)}" for k, v in item.items()]
    return "\n".join(lines) + "\n"


MAX_SCENE_BYTES = 4 * 1024 * 1024
"""Largest scene file read [bytes]: 10,000 path points and 1,000 obstacles fit many times over."""


def loads_scene(text: str, *, source: str = "<string>") -> Scene:
    """Parse and validate TOML ``text``; ``source`` names it in errors."""
    if len(text) > MAX_SCENE_BYTES:
        raise SceneError(f"{source}: too large ({len(text)} characters, at most {MAX_SCENE_BYTES})")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{source}: invalid TOML: {exc}") from None
    except RecursionError:  # tomllib recurses once per nested array or inline table
        raise SceneError(f"{source}: invalid TOML: arrays or tables nested too deeply") from None
    return scene_from_document(doc, source=source)


def read_scene_text(path: str | Path) -> str:
    """The text of a scene file: a regular file (not a FIFO or device, which may never end) of
    at most :data:`MAX_SCENE_BYTES`, in UTF-8. Every scene file is read through here."""
    try:
        with open(path, "rb", opener=_open_regular) as f:
            data = f.read(MAX_SCENE_BYTES + 1)
    except FileNotFoundError:
        raise SceneError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise SceneError(f"{path}: is a directory, not a scene file") from None
    except OSError as exc:
        raise SceneError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if len(data) > MAX_SCENE_BYTES:
        raise SceneError(f"{path}: too large (more than {MAX_SCENE_BYTES} bytes)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(f"{path}: invalid TOML: not UTF-8 (byte {exc.start})") from None


def _open_regular(path: str, flags: int) -> int:
    """``os.open`` that refuses anything but a regular file (checked on the opened descriptor,
    so a file swapped after a check cannot slip through; O_NONBLOCK so a FIFO does not hang)."""
    fd = os.open(path, flags | os.O_NONBLOCK)
    try:
        mode = os.fstat(fd).st_mode
        if stat.S_ISDIR(mode):
            raise IsADirectoryError(errno.EISDIR, "is a directory", path)
        if not stat.S_ISREG(mode):
            raise OSError(errno.EINVAL, "not a regular file", path)
    except BaseException:
        os.close(fd)
        raise
    return fd


def load_scene(path: str | Path) -> Scene:
    """Load a scene file; a name like ``fig5`` that is not a file loads the shipped scene."""
    p = Path(path)
    if not p.exists() and str(path).removesuffix(".toml") in shipped_scenes():
        return load_shipped(str(path))
    return loads_scene(read_scene_text(p), source=str(path))


def shipped_scenes() -> list[str]:
    """Names of the scenes shipped in ``static_scenes`` (without ``.toml``), sorted."""
    root = resources.files("static_scenes")
    return sorted(f.name.removesuffix(".toml") for f in root.iterdir() if f.name.endswith(".toml"))


def load_shipped(name: str) -> Scene:
    """Load a shipped scene by name (``"fig5"`` or ``"fig5.toml"``)."""
    stem = name.removesuffix(".toml")
    if stem not in shipped_scenes():
        raise SceneError(f"{name}: no such shipped scene (have: {', '.join(shipped_scenes())})")
    text = resources.files("static_scenes").joinpath(f"{stem}.toml").read_text("utf-8")
    return loads_scene(text, source=f"{stem}.toml")
