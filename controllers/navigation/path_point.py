"""What a path tells the planner about a point: :class:`PathPoint` (the error of eq. 27, its
gradient, the progress) and the :class:`PathTracker` protocol every path's tracker follows
(:mod:`controllers.navigation.paths`)."""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np


class PathPoint(NamedTuple):
    """The path error at one point.

    Attributes:
        error: signed error [m] (eq. 27; cross-track distance, + on the left).
        gradient: (2,) derivative of ``error`` with respect to the point [-].
        progress: arc length of the closest path point [m] (unwrapped for closed paths).
        closest: (2,) the path point the error is measured to [m].
        heading: direction of travel of the path there [rad].
    """

    error: float
    gradient: np.ndarray
    progress: float
    closest: np.ndarray
    heading: float


class PathTracker(Protocol):
    """Stateful progress along a path (what :meth:`FunctionPath.tracker` etc. return)."""

    progress: float | None

    def locate(self, point: np.ndarray) -> PathPoint:
        """The error at a (2,) point [m] given the current progress; changes nothing."""
        ...

    def locate_many(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(error, heading)`` of :meth:`locate` at (n, 2) points, (n,) each."""
        ...

    def update(self, point: np.ndarray) -> PathPoint:
        """:meth:`locate` and move the progress there."""
        ...

    @property
    def reached_end(self) -> bool: ...

    def reset(self) -> None: ...
