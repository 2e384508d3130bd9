"""Scene families: read a sweep file and generate its scenes, deterministically per seed.

:func:`generate` draws scene ``seed`` of a :class:`Sweep` from a random stream seeded by
``(seed, a hash of the family name)``, using only uniform doubles (``Generator.random``) so the
stream, and with it every generated scene, stays the same across NumPy versions. Every drawn
value is rounded (1 mm, 1 mrad, 0.1 mm/s) so the TOML of a scene is short and reads back to
the same scene. An obstacle closer than ``obstacles.start_clearance`` to either start foot at
t = 0 is re-drawn. The scene returned has gone through :func:`dump_scene` and
:func:`loads_scene`, so it is a valid scene and exactly what its TOML file holds.

The parts are drawn by :mod:`app.sweeps.draw` (movers aimed at the robot, pincers).
"""

from __future__ import annotations

import hashlib
import math
import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from app.scenes.format import Planner
from app.scenes.scene import Scene, dump_scene, loads_scene
from app.scenes.schema import SceneError, format_value, validate
from app.sweeps.draw import Arc, Draw, draw_obstacles, draw_path, near_start, start_footstep
from app.sweeps.format import SWEEP
from controllers.errors import StepsafeError
from controllers.navigation.obstacles import ConstantVelocity, Obstacle, Waypoints
from controllers.navigation.planner import PlannerConfig
from robot.identified import walker_map

SAFE_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")
_MAX_REDRAWS = 1000
_FUNCTION_HEADING = 1.2  # [rad] line and sine paths must advance along +x


@dataclass(frozen=True)
class PlannerSetting:
    """One planner setting of a sweep: its ``name``, the keys it sets and the full config."""

    name: str
    overrides: dict[str, Any]
    config: PlannerConfig


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file (see :mod:`app.sweeps.format`); ``doc`` has the defaults filled."""

    doc: dict[str, Any]
    source: str
    planners: tuple[PlannerSetting, ...]

    @property
    def name(self) -> str:
        return self.doc["name"]

    @property
    def models(self) -> tuple[str, ...]:
        return tuple(self.doc["models"])

    @property
    def robot_speed(self) -> float:
        return self.doc["robot_speed"]

    @property
    def run(self) -> dict[str, Any]:
        return self.doc["run"]

    def seeds(self, n: int | None = None) -> range:
        """The seeds of the first ``n`` scenes (default: the file's ``count``)."""
        return range(self.doc["seed"], self.doc["seed"] + (self.doc["count"] if n is None else n))


def _check_ranges(doc: dict[str, Any], source: str) -> None:
    """Every ``[low, high]`` pair of ``path`` and ``obstacles`` must have ``low <= high``;
    the weights of a choice must not all be 0."""
    for table in ("path", "obstacles"):
        for key, value in doc[table].items():
            where = f"{table}.{key}"
            if key in ("kinds", "placement", "motion") and not any(w > 0 for w in value.values()):
                raise SceneError(f"{source}: {where} = {format_value(value)}: a weight must be > 0")
            is_range = isinstance(value, list) and len(value) == 2
            if is_range and value[0] > value[1]:
                raise SceneError(f"{source}: {where} = {format_value(value)}: low must be <= high")


def sweep_from_document(doc: dict[str, Any], *, source: str) -> Sweep:
    """Validate a parsed sweep file; errors are :class:`SceneError` naming file and field."""
    doc = validate(doc, SWEEP, source=source)
    _check_ranges(doc, source)
    if not SAFE_NAME.match(doc["name"]):
        raise SceneError(
            f"{source}: name = {format_value(doc['name'])}: use letters, digits, - _ . only"
        )
    kinds = doc["path"]["kinds"]
    heading = doc["path"]["heading"]
    if (kinds["line"] > 0 or kinds["sine"] > 0) and max(map(abs, heading)) >= _FUNCTION_HEADING:
        raise SceneError(
            f"{source}: path.heading = {format_value(heading)}: line and sine paths need "
            f"|heading| < {_FUNCTION_HEADING} (they advance along +x); use points paths"
        )
    if len(set(doc["models"])) != len(doc["models"]):
        raise SceneError(f"{source}: models = {format_value(doc['models'])}: listed twice")
    planners, names = [], set()
    for i, p in enumerate(doc["planners"]):
        where = f"planners[{i}]"
        name = p["name"]
        if not SAFE_NAME.match(name):
            raise SceneError(
                f"{source}: {where}.name = {format_value(name)}: use letters, digits, - _ . only"
            )
        if name in names:
            raise SceneError(f"{source}: {where}.name = {format_value(name)}: used twice")
        names.add(name)
        overrides = {k: v for k, v in p.items() if k != "name"}
        full = validate(dict(overrides), Planner, source=f"{source}: {where}")
        try:
            config = PlannerConfig(**full)
        except StepsafeError as exc:
            raise SceneError(f"{source}: {where}: {exc}") from None
        planners.append(PlannerSetting(name, overrides, config))
    return Sweep(doc=doc, source=source, planners=tuple(planners))


def loads_sweep(text: str, *, source: str = "<string>") -> Sweep:
    """Parse and validate sweep TOML ``text``."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{source}: invalid TOML: {exc}") from None
    return sweep_from_document(doc, source=source)


def shipped_sweeps() -> list[str]:
    """Names of the sweep files shipped in ``static_scenes/sweeps`` (without ``.toml``)."""
    root = resources.files("static_scenes.sweeps")
    return sorted(f.name.removesuffix(".toml") for f in root.iterdir() if f.name.endswith(".toml"))


def load_sweep(path: str | Path) -> Sweep:
    """Load a sweep file; a name like ``static_clutter`` that is not a file loads the shipped
    one. A missing or unreadable file is a one-line :class:`SceneError`."""
    p = Path(path)
    stem = str(path).removesuffix(".toml")
    if not p.exists() and stem in shipped_sweeps():
        text = resources.files("static_scenes.sweeps").joinpath(f"{stem}.toml").read_text("utf-8")
        return loads_sweep(text, source=f"{stem}.toml")
    try:
        text = p.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise SceneError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise SceneError(f"{path}: is a directory, not a sweep file") from None
    except UnicodeDecodeError as exc:
        raise SceneError(f"{path}: invalid TOML: not UTF-8 (byte {exc.start})") from None
    except OSError as exc:
        raise SceneError(f"{path}: cannot read: {exc.strerror}") from None
    return loads_sweep(text, source=str(path))


def generate(sweep: Sweep, seed: int) -> Scene:
    """Scene ``seed`` of ``sweep``, with the first planner setting and model (a valid scene:
    what its TOML file, :func:`dump_scene`, reads back as)."""
    doc = sweep.doc
    draw = Draw(seed, sweep.name)
    fmap = walker_map()
    path = draw_path(draw, doc["path"])
    arc = Arc(path)
    start = start_footstep(arc, fmap)
    feet = np.array([start.position, fmap.next(start, 0.0, stop=True).position])
    spec = doc["obstacles"]
    grow = spec["start_clearance"]
    obstacles: list[Obstacle] = []
    count = draw.integer(spec["count"])
    i = 0
    while len(obstacles) < count:
        for _ in range(_MAX_REDRAWS):
            drawn = draw_obstacles(draw, spec, arc, sweep.robot_speed, i, count - len(obstacles))
            if not any(near_start(o.ellipse, feet, grow) for o in drawn):
                obstacles.extend(drawn)
                i += 1
                break
        else:
            raise SceneError(
                f"{sweep.source}: obstacles: seed {seed}: could not place obstacle {i} away "
                f"from the start in {_MAX_REDRAWS} draws (lower start_clearance or semi_axis)"
            )
    run = doc["run"]
    steps = max(run["min_steps"], math.ceil(run["length_factor"] * arc.length / fmap.step_length))
    scene = Scene(
        name=f"{sweep.name}-{seed}",
        description=f"sweep {sweep.name}, seed {seed} (stepsafe sweep generate)",
        start=start,
        path=path,
        obstacles=tuple(obstacles),
        planner=sweep.planners[0].config,
        footstep_map=fmap,
        model=sweep.models[0],  # type: ignore[arg-type]
        steps=steps,
        seed=seed,
        footstep_noise=doc["footstep_noise"],
    )
    return loads_scene(dump_scene(scene), source=f"{sweep.source}: seed {seed}")


def scene_hash(scene: Scene) -> str:
    """16 hex digits of the SHA-256 of the scene's TOML: equal hashes, equal runs."""
    return hashlib.sha256(dump_scene(scene).encode()).hexdigest()[:16]


def _speeds(scene: Scene) -> list[float]:
    speeds = []
    for o in scene.obstacles:
        if isinstance(o.motion, ConstantVelocity):
            speeds.append(math.hypot(*o.motion.velocity))
        elif isinstance(o.motion, Waypoints):
            speeds.append(float(o.motion.speed))
    return speeds


def max_obstacle_speed(scene: Scene) -> float:
    """The fastest obstacle's speed [m/s] (0 when every obstacle is static)."""
    return max(_speeds(scene), default=0.0)


def scene_features(scene: Scene, robot_speed: float) -> dict[str, Any]:
    """What the report groups by: path length [m], obstacle count, clutter density
    [obstacles/m of path], the fastest obstacle's speed as a fraction of ``robot_speed``."""
    length = float(scene.path.length)
    speeds = _speeds(scene)
    return {
        "path_length_m": round(length, 4),
        "obstacles": len(scene.obstacles),
        "moving": len(speeds),
        "density_per_m": round(len(scene.obstacles) / length, 4) if length > 0 else None,
        "max_speed_ratio": round(max(speeds, default=0.0) / robot_speed, 4),
    }
