"""The collision judge of a run: robot points against the uninflated obstacles, as they move.

Collisions are judged against the *uninflated* obstacles at their pose at the time of the check:
on the step model each footstep at its touchdown; on the biped every foot corner and the pelvis
(``Biped.collision_points()``) at every tick of every swing. So the paper's Remark 14 ("the
robot does not strike any obstacles during the swing phase") is measured, not assumed.
"""

from __future__ import annotations

import math

import numpy as np

from app.runs.clearance import distance_lower_bound, ellipse_signed_distance
from controllers.navigation.obstacles import Obstacle


class CollisionMonitor:
    """Tracks, over one swing, the smallest signed distance of any robot point to any
    uninflated obstacle at its pose at the time of each check, and whether one was inside."""

    def __init__(self, obstacles: tuple[Obstacle, ...]) -> None:
        self.obstacles = obstacles
        self.max_motion = 0.0
        """largest displacement [m] of any robot point between two consecutive checks: a
        penetration shallower than about half of it could fall between checks"""
        self._last: np.ndarray | None = None
        self.start_swing()

    def start_swing(self) -> None:
        self.clearance = math.inf
        self.collision = False

    def observe(self, points: np.ndarray, t: float) -> None:
        """Check (M, 2) robot points [m] against every obstacle at time ``t`` [s]."""
        pts = np.atleast_2d(points)
        if self._last is not None and self._last.shape == pts.shape:
            moved = float(np.linalg.norm(pts - self._last, axis=1).max())
            self.max_motion = max(self.max_motion, moved)
        self._last = pts.copy()
        for obstacle in self.obstacles:
            e = obstacle.ellipse_at(t)
            if bool(e.contains(pts).any()):
                self.collision = True
            # Exact distances cost ~64 halvings; skip points that cannot beat the minimum.
            near = distance_lower_bound(pts, e.center, e.semi_axes) < self.clearance
            if near.any():
                d = ellipse_signed_distance(pts[near], e.center, e.semi_axes, e.yaw)
                self.clearance = min(self.clearance, float(d.min()))
