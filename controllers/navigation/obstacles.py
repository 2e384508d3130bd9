"""Elliptic obstacles and how they move (paper eq. 29, generalized to rotated ellipses).

An :class:`Ellipse` is the region ``B(p) < 0`` of the barrier

    B(p) = (p - c)^T M (p - c) - 1,     M = R(yaw) diag(1/a^2, 1/b^2) R(yaw)^T,

which for ``yaw = 0`` is the paper's eq. 29. An :class:`Obstacle` is an ellipse plus a motion
(:class:`Static`, :class:`ConstantVelocity` or :class:`Waypoints`); ``ellipse_at(t)`` is its
pose at time ``t`` [s]. The yaw and semi-axes never change; only the centre moves.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from controllers.errors import check
from controllers.ranges import Range

SEMI_AXIS = Range(ge=0.01)
"""Allowed ellipse semi-axes [m]: a centimetre at least, below that ``M = diag(1/a^2, 1/b^2)``
is no obstacle a foot could meet, and at ~1e-162 ``1/a^2`` overflows."""
VELOCITY = Range(ge=-100.0, le=100.0)
"""Allowed components of a :class:`ConstantVelocity` [m/s]."""
SPEED = Range(ge=0.0, le=100.0)
"""Allowed :class:`Waypoints` speed [m/s]."""


def _pair(value: object, name: str) -> tuple[float, float]:
    try:
        out = tuple(float(v) for v in value)  # type: ignore[union-attr]
    except TypeError:
        out = ()
    check(len(out) == 2, name, value, "must be a pair of numbers")
    check(all(math.isfinite(v) for v in out), name, value, "must be finite")
    return out  # type: ignore[return-value]


@dataclass(frozen=True)
class Ellipse:
    """An ellipse with centre ``(x0, y0)`` [m], semi-axes ``(a, b)`` [m] and rotation ``yaw`` [rad].

    ``a`` lies along the direction ``yaw``, ``b`` perpendicular to it.
    """

    center: tuple[float, float]
    semi_axes: tuple[float, float]
    yaw: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _pair(self.center, "Ellipse.center"))
        axes = _pair(self.semi_axes, "Ellipse.semi_axes")
        for i, a in enumerate(axes):
            SEMI_AXIS.check(f"Ellipse.semi_axes[{i}]", a)
        object.__setattr__(self, "semi_axes", axes)
        check(math.isfinite(self.yaw), "Ellipse.yaw", self.yaw, "must be finite")
        object.__setattr__(self, "yaw", float(self.yaw))

    @cached_property
    def matrix(self) -> np.ndarray:
        """(2, 2) shape matrix ``M`` [1/m^2] of the barrier."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        r = np.array([[c, -s], [s, c]])
        a, b = self.semi_axes
        return r @ np.diag([1.0 / a**2, 1.0 / b**2]) @ r.T

    def barrier(self, points: np.ndarray) -> np.ndarray:
        """Barrier ``B(p) = (p - c)^T M (p - c) - 1`` (eq. 29) of (N, 2) points [m] -> (N,) [-].

        A single (2,) point gives a 0-d array.
        """
        q = np.asarray(points, dtype=float) - np.asarray(self.center)
        return np.einsum("...i,ij,...j->...", q, self.matrix, q) - 1.0

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: whether each of the (N, 2) points [m] lies strictly inside (``B < 0``)."""
        return self.barrier(points) < 0.0

    def inflated(self, margin: float) -> Ellipse:
        """An ellipse containing the Minkowski sum of this one and a disc of radius ``margin`` [m].

        Growing the semi-axes to ``(a + r, b + r)`` is *not* enough for a non-circular ellipse.
        With support functions, the sum has ``h(u) + r`` and the ellipse with shape
        ``S' = (1 + eps) S + (1 + 1/eps) r^2 I`` (``S = M^-1``) has
        ``h'(u)^2 = (1 + eps) h(u)^2 + (1 + 1/eps) r^2 >= (h(u) + r)^2`` for any ``eps > 0``.
        Both shapes share the axes, so ``a'^2 = (1 + eps) a^2 + (1 + 1/eps) r^2`` (same for b).
        ``eps`` is chosen to minimize the area ``a' b'`` (:func:`inflation_eps`); for a circle
        that is ``eps = r / a`` and the result is exact.
        """
        check(
            math.isfinite(margin) and margin >= 0.0,
            "Ellipse.inflated margin",
            margin,
            "must be finite and >= 0",
        )
        if margin == 0.0:
            return self
        a, b = self.semi_axes
        eps = inflation_eps(a, b, margin)
        grow = (1.0 + 1.0 / eps) * margin**2
        axes = (math.sqrt((1.0 + eps) * a**2 + grow), math.sqrt((1.0 + eps) * b**2 + grow))
        return Ellipse(self.center, axes, self.yaw)

    def moved_to(self, center: tuple[float, float]) -> Ellipse:
        """The same ellipse with its centre at ``center`` [m]."""
        return Ellipse(center, self.semi_axes, self.yaw)

    def sample(self, n: int = 64) -> np.ndarray:
        """(n, 2) points on the boundary [m], for drawing."""
        check(n >= 3, "Ellipse.sample n", n, "must be >= 3")
        t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
        a, b = self.semi_axes
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        x, y = a * np.cos(t), b * np.sin(t)
        return np.column_stack((c * x - s * y, s * x + c * y)) + np.asarray(self.center)


@functools.lru_cache(maxsize=4096)
def inflation_eps(a: float, b: float, r: float) -> float:
    """The ``eps > 0`` minimizing the area of the inflated ellipse of :meth:`Ellipse.inflated`.

    Kept per ``(a, b, r)``: moving an obstacle (an edit in the web app) changes only its
    centre, and the planner inflates every obstacle again on each edit.

    With ``t = log eps`` each factor ``(1 + eps) s^2 + (1 + 1/eps) r^2`` is a sum of
    exponentials of ``t``, hence log-convex, so the area is unimodal in ``t``: golden section.
    The minimizer lies between ``r / max(a, b)`` and ``r / min(a, b)``.
    """
    if a == b:
        return r / a

    def log_area(t: float) -> float:
        e = math.exp(t)
        grow = (1.0 + 1.0 / e) * r * r
        return math.log((1.0 + e) * a * a + grow) + math.log((1.0 + e) * b * b + grow)

    lo, hi = math.log(r / max(a, b)), math.log(r / min(a, b))
    g = (math.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = log_area(x1), log_area(x2)
    for _ in range(40):
        if f1 < f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - g * (hi - lo)
            f1 = log_area(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + g * (hi - lo)
            f2 = log_area(x2)
    return math.exp(0.5 * (lo + hi))


@dataclass(frozen=True)
class Static:
    """The obstacle does not move."""

    def offset(self, t: float) -> np.ndarray:
        """(2,) displacement from the pose at ``t = 0`` [m]."""
        return np.zeros(2)


@dataclass(frozen=True)
class ConstantVelocity:
    """The centre moves at ``velocity`` [m/s] forever (also backwards for ``t < 0``)."""

    velocity: tuple[float, float]

    def __post_init__(self) -> None:
        velocity = _pair(self.velocity, "ConstantVelocity.velocity")
        for i, v in enumerate(velocity):
            VELOCITY.check(f"ConstantVelocity.velocity[{i}]", v)
        object.__setattr__(self, "velocity", velocity)

    def offset(self, t: float) -> np.ndarray:
        """(2,) displacement from the pose at ``t = 0`` [m]."""
        return np.asarray(self.velocity) * t


@dataclass(frozen=True)
class Waypoints:
    """The centre visits ``points`` [m] in order at ``speed`` [m/s], starting at ``points[0]``.

    With ``loop=False`` it stops at the last point; with ``loop=True`` it returns to the first
    point and goes round again. Before ``t = 0`` it waits at ``points[0]`` (or, looping, it is
    where the periodic motion puts it).
    """

    points: tuple[tuple[float, float], ...]
    speed: float
    loop: bool = False

    def __post_init__(self) -> None:
        pts = tuple(_pair(p, f"Waypoints.points[{i}]") for i, p in enumerate(self.points))
        check(len(pts) >= 2, "Waypoints.points", self.points, "must hold at least 2 points")
        object.__setattr__(self, "points", pts)
        SPEED.check("Waypoints.speed", self.speed)

    @cached_property
    def _table(self) -> tuple[np.ndarray, np.ndarray]:
        route = np.array((*self.points, self.points[0]) if self.loop else self.points)
        lengths = np.linalg.norm(np.diff(route, axis=0), axis=1)
        return route, np.concatenate(([0.0], np.cumsum(lengths)))

    @property
    def route_length(self) -> float:
        """Length of one pass (one lap when looping) [m]."""
        return float(self._table[1][-1])

    def position(self, t: float) -> np.ndarray:
        """(2,) centre at time ``t`` [s] [m]."""
        route, s_at = self._table
        total = s_at[-1]
        s = self.speed * t
        if total == 0.0:
            return route[0].copy()
        s = s % total if self.loop else min(max(s, 0.0), total)
        i = int(np.clip(np.searchsorted(s_at, s, side="right") - 1, 0, len(route) - 2))
        seg = s_at[i + 1] - s_at[i]
        w = 0.0 if seg == 0.0 else (s - s_at[i]) / seg
        return route[i] + w * (route[i + 1] - route[i])

    def offset(self, t: float) -> np.ndarray:
        """(2,) displacement from the pose at ``t = 0`` [m]."""
        return self.position(t) - self.position(0.0)


Motion = Static | ConstantVelocity | Waypoints


@dataclass(frozen=True)
class Obstacle:
    """An elliptic obstacle and its motion; ``ellipse`` is its pose at ``t = 0``.

    With :class:`Waypoints` the ellipse's centre must be ``points[0]`` (where the motion starts),
    so that the pose at ``t = 0`` is the ellipse as given.
    """

    ellipse: Ellipse
    motion: Motion = Static()
    name: str = ""

    def __post_init__(self) -> None:
        check(isinstance(self.ellipse, Ellipse), "Obstacle.ellipse", self.ellipse, "an Ellipse")
        check(
            isinstance(self.motion, Static | ConstantVelocity | Waypoints),
            "Obstacle.motion",
            self.motion,
            "must be Static(), ConstantVelocity(...) or Waypoints(...)",
        )
        if isinstance(self.motion, Waypoints):
            start = self.motion.position(0.0)
            check(
                bool(np.allclose(start, self.ellipse.center, rtol=0.0, atol=1e-9)),
                "Obstacle.ellipse.center",
                self.ellipse.center,
                f"must equal the first waypoint {tuple(start.tolist())} (the motion starts there)",
            )

    @property
    def moving(self) -> bool:
        return not isinstance(self.motion, Static)

    def center_at(self, t: float) -> np.ndarray:
        """(2,) centre at time ``t`` [s] [m]."""
        return np.asarray(self.ellipse.center) + self.motion.offset(t)

    def ellipse_at(self, t: float) -> Ellipse:
        """The obstacle's pose at time ``t`` [s]."""
        if not self.moving:
            return self.ellipse
        return self.ellipse.moved_to(tuple(self.center_at(t).tolist()))
