"""Drawing a sweep scene's parts from one random stream: the path, the obstacles, the start.

:class:`Draw` uses only uniform doubles (``Generator.random``), so the stream, and with it every
generated scene, stays the same across NumPy versions; every drawn value is rounded
(:func:`rounded`: 1 mm, 1 mrad, 0.1 mm/s) so a scene's TOML is short and reads back to the same
scene. :func:`app.sweeps.family.generate` puts the parts together.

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
from typing import Any

import numpy as np

from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle, Static, Waypoints
from controllers.navigation.paths import FunctionPath, PolylinePath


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


def rounded(x: float, digits: int = 3) -> float:
    return float(round(x, digits)) + 0.0  # + 0.0 turns -0.0 into 0.0


class Arc:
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


def draw_path(draw: Draw, spec: dict[str, Any]) -> FunctionPath | PolylinePath:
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
            pts.append((rounded(p[0]), rounded(p[1])))
        return PolylinePath(points=tuple(pts), interpolation=spec["interpolation"])
    slope = rounded(math.tan(heading), 4)
    x_end = rounded(length * math.cos(heading))
    if kind == "sine":
        return FunctionPath(
            kind="sine",
            slope=slope,
            x_end=x_end,
            amplitude=rounded(draw.uniform(spec["amplitude"])),
            wavelength=rounded(draw.uniform(spec["wavelength"])),
        )
    return FunctionPath(kind="line", slope=slope, x_end=x_end)


def _mover(ellipse: Ellipse, c: np.ndarray, vel: np.ndarray, name: str) -> Obstacle:
    moved = Ellipse(
        center=(rounded(c[0]), rounded(c[1])), semi_axes=ellipse.semi_axes, yaw=ellipse.yaw
    )
    return Obstacle(moved, ConstantVelocity((rounded(vel[0], 4), rounded(vel[1], 4))), name=name)


def draw_obstacles(
    draw: Draw, spec: dict[str, Any], arc: Arc, speed_ref: float, i: int, room: int
) -> tuple[Obstacle, ...]:
    """Obstacle ``i``'s draw: one obstacle, or a pincer's two when ``room >= 2``."""
    motion = draw.pick(spec["motion"])
    if motion != "pincer":
        return (_obstacle(draw, spec, arc, speed_ref, i, motion),)
    s = draw.uniform(spec["along"]) * arc.length
    p, t = arc.point(s), arc.tangent(s)
    n = np.array([-t[1], t[0]])
    axes = (rounded(draw.uniform(spec["semi_axis"])), rounded(draw.uniform(spec["semi_axis"])))
    shape = Ellipse(center=(0.0, 0.0), semi_axes=axes, yaw=rounded(draw.uniform(spec["yaw"])))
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
    draw: Draw, spec: dict[str, Any], arc: Arc, speed_ref: float, i: int, motion: str
) -> Obstacle:
    s = draw.uniform(spec["along"]) * arc.length
    p, t = arc.point(s), arc.tangent(s)
    n = np.array([-t[1], t[0]])
    axes = (rounded(draw.uniform(spec["semi_axis"])), rounded(draw.uniform(spec["semi_axis"])))
    yaw = rounded(draw.uniform(spec["yaw"]))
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
        kind = ConstantVelocity((rounded(vel[0], 4), rounded(vel[1], 4)))
    elif motion == "crossing":
        side = draw.sign()
        c, vel = meet + side * n * v * t_meet, -side * n * v
        kind = ConstantVelocity((rounded(vel[0], 4), rounded(vel[1], 4)))
    elif motion == "overtaking":
        c, vel = meet, t * v
        kind = ConstantVelocity((rounded(vel[0], 4), rounded(vel[1], 4)))
    else:  # shuttle: across the path through the meeting point, there at about t_meet
        side = draw.sign()
        reach = min(max(v * t_meet, 0.5), 3.0)
        a, b = meet + side * n * reach, meet - side * n * reach
        c = a
        if v > 0:
            pts = ((rounded(a[0]), rounded(a[1])), (rounded(b[0]), rounded(b[1])))
            kind = Waypoints(points=pts, speed=rounded(v, 4), loop=True)
    center = (rounded(c[0]), rounded(c[1]))
    return Obstacle(Ellipse(center=center, semi_axes=axes, yaw=yaw), motion=kind, name=name)


def near_start(e: Ellipse, feet: np.ndarray, grow: float) -> bool:
    """Whether ellipse ``e`` grown by ``grow`` [m] covers one of the (2, 2) start ``feet``."""
    grown = Ellipse(e.center, (e.semi_axes[0] + grow, e.semi_axes[1] + grow), e.yaw)
    return bool(grown.contains(feet).any())


def start_footstep(arc: Arc, fmap: FootstepMap) -> Footstep:
    """The left stance foot half a step width left of the path's start, heading along it, so
    the walking centre starts on the path."""
    p, t = arc.point(0.0), arc.tangent(0.0)
    n = np.array([-t[1], t[0]])
    foot = p + n * fmap.step_width / 2
    return Footstep(rounded(foot[0]), rounded(foot[1]), rounded(math.atan2(t[1], t[0])), "left")
