"""Scene families: read a sweep file and generate its scenes, deterministically per seed.

:func:`generate` draws scene ``seed`` of a :class:`Sweep` from a random stream seeded by
``(seed, a hash of the family name)``, using only uniform doubles (``Generator.random``) so the
stream, and with it every generated scene, stays the same across NumPy versions. Every drawn
value is rounded (1 mm, 1 mrad, 0.1 mm/s) so the TOML of a scene is short and reads back to
the same scene. An obstacle closer than ``obstacles.start_clearance`` to either start foot at
t = 0 is re-drawn. The scene returned has gone through :func:`dump_scene` and
:func:`loads_scene`, so it is a valid scene and exactly what its TOML file holds.

Movers are aimed at the robot: a mover meets the path at arc length ``s`` (``along`` times the
path length) when a robot walking ``robot_speed`` would be there, ``t = s / robot_speed``:
head-on movers come down the path's tangent at ``s``, crossing movers across it, shuttles go
back and forth across it on waypoints; overtaking movers start at ``s`` walking away along the
tangent (the robot catches up when they are slower); a pincer is two crossing movers, one from
each side, at the same speed and meeting point (two obstacles of ``count``; the last draw of
a scene may leave room for one only, which then crosses alone).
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
from app.sweeps.format import HAS_MODE, SWEEP
from controllers.errors import StepsafeError
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle, Static, Waypoints
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.planner import PlannerConfig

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
        scene_keys = dict(overrides)
        if not HAS_MODE and scene_keys.pop("mode", None) == "horizon":
            raise SceneError(
                f'{source}: {where}.mode = "horizon": this planner has no horizon mode yet '
                '(PlannerConfig.mode); today\'s planner is mode = "paper"'
            )
        full = validate(scene_keys, Planner, source=f"{source}: {where}")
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


# --- drawing -----------------------------------------------------------------------------------


class Draw:
    """Uniform draws from one stream, built from ``Generator.random`` only (stable)."""

    def __init__(self, seed: int, salt: str) -> None:
        key = int.from_bytes(hashlib.sha256(salt.encode()).digest()[:8], "little")
        self.rng = np.random.default_rng([seed, key])

    def uniform(self, bounds: list[float]) -> float:
        lo, hi = bounds
        return lo + (hi - lo) * float(self.rng.random())

    def integer(self, bounds: list[int]) -> int:
        """An integer in ``[low, high]``, both included."""
        lo, hi = bounds
        return min(hi, lo + math.floor((hi - lo + 1) * float(self.rng.random())))

    def sign(self) -> float:
        return 1.0 if self.rng.random() < 0.5 else -1.0

    def pick(self, weights: dict[str, float]) -> str:
        total = sum(weights.values())
        u = float(self.rng.random()) * total
        last = ""
        for name, w in weights.items():
            if w <= 0:
                continue
            last = name
            if u < w:
                return name
            u -= w
        return last


def _r(x: float, digits: int = 3) -> float:
    return float(round(x, digits)) + 0.0  # + 0.0 turns -0.0 into 0.0


class _Arc:
    """A path sampled densely, by arc length: points and unit tangents at ``s`` [m]."""

    def __init__(self, path: FunctionPath | PolylinePath) -> None:
        self.points = path.sample(2001)
        seg = np.hypot(*np.diff(self.points, axis=0).T)
        self.s = np.concatenate(([0.0], np.cumsum(seg)))
        self.length = float(self.s[-1])

    def point(self, s: float) -> np.ndarray:
        return np.array([np.interp(s, self.s, self.points[:, i]) for i in (0, 1)])

    def tangent(self, s: float) -> np.ndarray:
        i = int(np.clip(np.searchsorted(self.s, s), 1, len(self.s) - 1))
        d = self.points[i] - self.points[i - 1]
        return d / np.hypot(*d)


def _path(draw: Draw, spec: dict[str, Any]) -> FunctionPath | PolylinePath:
    kind = draw.pick(spec["kinds"])
    length = draw.uniform(spec["length"])
    heading = draw.uniform(spec["heading"])
    if kind == "points":
        n = draw.integer(spec["bends"])
        seg = length / (n + 1)
        pts, h, p = [(0.0, 0.0)], heading, np.zeros(2)
        for i in range(n + 1):
            if i:
                h += draw.uniform(spec["bend"])
            p = p + seg * np.array([math.cos(h), math.sin(h)])
            pts.append((_r(p[0]), _r(p[1])))
        return PolylinePath(points=tuple(pts), interpolation=spec["interpolation"])
    slope = _r(math.tan(heading), 4)
    x_end = _r(length * math.cos(heading))
    if kind == "sine":
        return FunctionPath(
            kind="sine",
            slope=slope,
            x_end=x_end,
            amplitude=_r(draw.uniform(spec["amplitude"])),
            wavelength=_r(draw.uniform(spec["wavelength"])),
        )
    return FunctionPath(kind="line", slope=slope, x_end=x_end)


def _mover(ellipse: Ellipse, c: np.ndarray, vel: np.ndarray, name: str) -> Obstacle:
    moved = Ellipse(center=(_r(c[0]), _r(c[1])), semi_axes=ellipse.semi_axes, yaw=ellipse.yaw)
    return Obstacle(moved, ConstantVelocity((_r(vel[0], 4), _r(vel[1], 4))), name=name)


def _obstacles(
    draw: Draw, spec: dict[str, Any], arc: _Arc, speed_ref: float, i: int, room: int
) -> tuple[Obstacle, ...]:
    """Obstacle ``i``'s draw: one obstacle, or a pincer's two when ``room >= 2``."""
    motion = draw.pick(spec["motion"])
    if motion != "pincer":
        return (_obstacle(draw, spec, arc, speed_ref, i, motion),)
    s = draw.uniform(spec["along"]) * arc.length
    p, t = arc.point(s), arc.tangent(s)
    n = np.array([-t[1], t[0]])
    axes = (_r(draw.uniform(spec["semi_axis"])), _r(draw.uniform(spec["semi_axis"])))
    shape = Ellipse(center=(0.0, 0.0), semi_axes=axes, yaw=_r(draw.uniform(spec["yaw"])))
    v = draw.uniform(spec["speed"]) * speed_ref
    meet = p + n * draw.uniform(spec["meet_offset"])
    reach = v * s / speed_ref  # each arrives at the meeting point when the robot would
    side = draw.sign()
    pair = [(meet + side * n * reach, -side * n * v), (meet - side * n * reach, side * n * v)]
    return tuple(
        _mover(shape, c, vel, f"pincer {i}{tag}")
        for (c, vel), tag in zip(pair[: min(room, 2)], "ab", strict=False)
    )


def _obstacle(
    draw: Draw, spec: dict[str, Any], arc: _Arc, speed_ref: float, i: int, motion: str
) -> Obstacle:
    s = draw.uniform(spec["along"]) * arc.length
    p, t = arc.point(s), arc.tangent(s)
    n = np.array([-t[1], t[0]])
    axes = (_r(draw.uniform(spec["semi_axis"])), _r(draw.uniform(spec["semi_axis"])))
    yaw = _r(draw.uniform(spec["yaw"]))
    v = draw.uniform(spec["speed"]) * speed_ref
    meet = p + n * draw.uniform(spec["meet_offset"])
    t_meet = s / speed_ref
    name = f"{motion} {i}"
    kind: Static | ConstantVelocity | Waypoints = Static()
    if motion == "static":
        placement = draw.pick(spec["placement"])
        name = f"{placement} {i}"
        if placement == "on_path":
            c = p
        elif placement == "near_path":
            c = p + n * draw.sign() * draw.uniform(spec["near_offset"])
        else:
            w = spec["clutter_width"]
            c = p + n * draw.uniform([-w, w])
    elif motion == "head_on":
        c, vel = meet + t * v * t_meet, -t * v
        kind = ConstantVelocity((_r(vel[0], 4), _r(vel[1], 4)))
    elif motion == "crossing":
        side = draw.sign()
        c, vel = meet + side * n * v * t_meet, -side * n * v
        kind = ConstantVelocity((_r(vel[0], 4), _r(vel[1], 4)))
    elif motion == "overtaking":
        c, vel = meet, t * v
        kind = ConstantVelocity((_r(vel[0], 4), _r(vel[1], 4)))
    else:  # shuttle: across the path through the meeting point, there at about t_meet
        side = draw.sign()
        reach = min(max(v * t_meet, 0.5), 3.0)
        a, b = meet + side * n * reach, meet - side * n * reach
        c = a
        if v > 0:
            pts = ((_r(a[0]), _r(a[1])), (_r(b[0]), _r(b[1])))
            kind = Waypoints(points=pts, speed=_r(v, 4), loop=True)
    center = (_r(c[0]), _r(c[1]))
    return Obstacle(Ellipse(center=center, semi_axes=axes, yaw=yaw), motion=kind, name=name)


def _near_start(e: Ellipse, feet: np.ndarray, grow: float) -> bool:
    """Whether ellipse ``e`` grown by ``grow`` [m] covers one of the (2, 2) start ``feet``."""
    grown = Ellipse(e.center, (e.semi_axes[0] + grow, e.semi_axes[1] + grow), e.yaw)
    return bool(grown.contains(feet).any())


def _start(arc: _Arc, fmap: FootstepMap) -> Footstep:
    """The left stance foot half a step width left of the path's start, heading along it, so
    the walking centre starts on the path."""
    p, t = arc.point(0.0), arc.tangent(0.0)
    n = np.array([-t[1], t[0]])
    foot = p + n * fmap.step_width / 2
    return Footstep(_r(foot[0]), _r(foot[1]), _r(math.atan2(t[1], t[0])), "left")


def generate(sweep: Sweep, seed: int) -> Scene:
    """Scene ``seed`` of ``sweep``, with the first planner setting and model (a valid scene:
    what its TOML file, :func:`dump_scene`, reads back as)."""
    doc = sweep.doc
    draw = Draw(seed, sweep.name)
    fmap = FootstepMap()
    path = _path(draw, doc["path"])
    arc = _Arc(path)
    start = _start(arc, fmap)
    feet = np.array([start.position, fmap.next(start, 0.0, stop=True).position])
    spec = doc["obstacles"]
    grow = spec["start_clearance"]
    obstacles: list[Obstacle] = []
    count = draw.integer(spec["count"])
    i = 0
    while len(obstacles) < count:
        for _ in range(_MAX_REDRAWS):
            drawn = _obstacles(draw, spec, arc, sweep.robot_speed, i, count - len(obstacles))
            if not any(_near_start(o.ellipse, feet, grow) for o in drawn):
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
