"""The paper's path ``p_y = zeta(p_x)`` (a line or a sinusoid, Section IV-D) and its tracker:
the vertical error ``e = p_y - zeta(p_x)`` of eq. 27. Re-exported by
:mod:`controllers.navigation.paths`."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np

from controllers.errors import check
from controllers.navigation.path_point import PathPoint
from controllers.ranges import Range

FUNCTION_PATH_RANGES: dict[str, Range] = {
    "slope": Range(ge=-1.0e3, le=1.0e3),  # [-]
    "amplitude": Range(ge=-1.0e3, le=1.0e3),  # [m]
    # [m]: a sine shorter than a footstep (~0.1 m) is no path to follow, and 2 pi x / 1e-300
    # is inf.
    "wavelength": Range(ge=0.1, le=1.0e4),
    "phase": Range(ge=-1.0e3, le=1.0e3),  # [rad]
}
"""Allowed values of :class:`FunctionPath`'s shape parameters (the scene format reads them);
its coordinates ``offset``, ``x_start``, ``x_end`` need only be finite."""


@dataclass(frozen=True)
class FunctionPath:
    """The paper's path ``p_y = zeta(p_x)`` for ``x_start <= p_x <= x_end`` (eq. 27).

    ``kind="line"``: ``zeta(x) = slope x + offset``; ``kind="sine"``:
    ``zeta(x) = slope x + offset + amplitude sin(2 pi x / wavelength + phase)``. Lengths [m],
    phase [rad]. The path ends at ``x_end``.
    """

    kind: Literal["line", "sine"]
    slope: float = 0.0
    offset: float = 0.0
    amplitude: float = 0.0
    wavelength: float = 4.0
    phase: float = 0.0
    x_start: float = 0.0
    x_end: float = 10.0

    def __post_init__(self) -> None:
        check(self.kind in ("line", "sine"), "FunctionPath.kind", self.kind, "'line' or 'sine'")
        for name in ("offset", "x_start", "x_end"):
            value = getattr(self, name)
            check(math.isfinite(value), f"FunctionPath.{name}", value, "must be finite")
        for name, rng in FUNCTION_PATH_RANGES.items():
            rng.check(f"FunctionPath.{name}", getattr(self, name))
        check(self.x_end > self.x_start, "FunctionPath.x_end", self.x_end, "must be > x_start")

    def zeta(self, x: np.ndarray | float) -> np.ndarray:
        """Desired ``p_y`` at ``p_x = x`` [m]."""
        x = np.asarray(x, dtype=float)
        y = self.slope * x + self.offset
        if self.kind == "sine":
            y = y + self.amplitude * np.sin(2.0 * math.pi * x / self.wavelength + self.phase)
        return y

    def dzeta(self, x: np.ndarray | float) -> np.ndarray:
        """``d zeta / d x`` at ``x`` [-]."""
        x = np.asarray(x, dtype=float)
        dy = np.full_like(x, self.slope)
        if self.kind == "sine":
            k = 2.0 * math.pi / self.wavelength
            dy = dy + self.amplitude * k * np.cos(k * x + self.phase)
        return dy

    def sample(self, n: int) -> np.ndarray:
        """(n, 2) points along the path [m], for drawing."""
        check(n >= 2, "FunctionPath.sample n", n, "must be >= 2")
        x = np.linspace(self.x_start, self.x_end, n)
        return np.column_stack((x, self.zeta(x)))

    @cached_property
    def arc_table(self) -> tuple[np.ndarray, np.ndarray]:
        """Arc-length table ``(x, s)``, both (4097,): ``x`` samples [m] from ``x_start`` to
        ``x_end`` and the arc length [m] from ``x_start`` to each (what the tracker looks up)."""
        x = np.linspace(self.x_start, self.x_end, 4097)
        ds = np.hypot(np.diff(x), np.diff(self.zeta(x)))
        return x, np.concatenate(([0.0], np.cumsum(ds)))

    @property
    def length(self) -> float:
        """Arc length from ``x_start`` to ``x_end`` [m]."""
        return float(self.arc_table[1][-1])

    def tracker(self) -> FunctionTracker:
        return FunctionTracker(self)


class FunctionTracker:
    """Progress along a :class:`FunctionPath`; the path is a graph, so no branch can be confused."""

    def __init__(self, path: FunctionPath) -> None:
        self.path = path
        self._x, self._s = path.arc_table
        self.progress: float | None = None

    def locate(self, point: np.ndarray) -> PathPoint:
        """Error ``e = p_y - zeta(p_x)`` (eq. 27) and its gradient ``(-zeta'(p_x), 1)``."""
        x, y = float(point[0]), float(point[1])
        z = float(self.path.zeta(x))
        grad = np.array([-float(self.path.dzeta(x)), 1.0])
        s = float(np.interp(x, self._x, self._s))
        return PathPoint(y - z, grad, s, np.array([x, z]), math.atan2(-grad[0], 1.0))

    def locate_many(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(error, heading)``, (n,) each [m], [rad]: :meth:`locate`'s at (n, 2) points."""
        p = np.asarray(points, dtype=float)
        return p[:, 1] - self.path.zeta(p[:, 0]), np.arctan2(self.path.dzeta(p[:, 0]), 1.0)

    def update(self, point: np.ndarray) -> PathPoint:
        out = self.locate(point)
        self.progress = out.progress
        self._last_x = float(point[0])
        return out

    @property
    def reached_end(self) -> bool:
        return self.progress is not None and self._last_x >= self.path.x_end

    def reset(self) -> None:
        self.progress = None
