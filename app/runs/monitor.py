"""The collision judge of a run: robot points against the uninflated obstacles, as they move.

Collisions are judged against the *uninflated* obstacles at their pose at the time of the check:
on the step model each footstep's sole at its touchdown and the swing foot's path into it
(:meth:`CollisionMonitor.observe_step`); on the biped every robot geom at every physics tick
(:class:`robot.clearance.WholeBodyClearance`, handed over by :meth:`~CollisionMonitor.
observe_distance`), or, on a biped without it, every foot corner and the pelvis
(``Biped.collision_points()``) at every control tick (:meth:`~CollisionMonitor.observe`). So the
paper's Remark 14 ("the robot does not strike any obstacles during the swing phase") is
measured, not assumed.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.navigation.distance import distance_lower_bound, signed_distance
from controllers.navigation.footprint import (
    sole_distance,
    sole_distance_bound,
    swing_distance,
    swing_distance_bound,
)
from controllers.navigation.footstep_map import Footstep
from controllers.navigation.obstacles import Obstacle


class CollisionMonitor:
    """Tracks, over one swing, the smallest signed distance of any robot point to any
    uninflated obstacle at its pose at the time of each check, which robot part set it
    (:attr:`part`), and whether one was inside."""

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
        self.part = ""

    def observe_step(
        self,
        step: Footstep,
        t: float,
        swing_from: Footstep | None = None,
        t0: float | None = None,
    ) -> None:
        """The step model: ``step``'s sole rectangle at its touchdown time ``t`` [s] and, with
        ``swing_from`` (the swing foot's previous foothold) and ``t0`` [s], the swing foot's
        straight path during ``[t0, t]`` (:mod:`controllers.navigation.footprint`), against
        every obstacle."""
        # Broad phase: exact distances cost a root solve per sample (tens of ms a step with a
        # few obstacles); a check whose cheap lower bound is positive and no smaller than the
        # minimum so far can neither collide nor set the minimum, so the result is exact.
        checks = []
        for i, obstacle in enumerate(self.obstacles):
            checks.append((sole_distance_bound(obstacle, step, t), i, 0, obstacle))
            if swing_from is not None:
                assert t0 is not None
                bound = swing_distance_bound(obstacle, swing_from, step, t0, t)
                checks.append((bound, i, 1, obstacle))
        best, found = self.clearance, {}
        for bound, i, kind, obstacle in sorted(checks, key=lambda c: c[:3]):
            if bound > 0.0 and bound > best:  # strictly: a skipped check cannot even tie
                break
            if kind == 0:
                found[i, kind] = sole_distance(obstacle, step, t)
            else:
                found[i, kind] = swing_distance(obstacle, swing_from, step, t0, t)
            best = min(best, found[i, kind])
        # In obstacle order, sole before swing, as without the broad phase (ties keep the first).
        for (_, kind), d in sorted(found.items()):
            self.observe_distance(d, "sole" if kind == 0 else "swing")

    def observe_distance(self, distance: float, part: str) -> None:
        """A signed distance [m] of robot ``part`` to the nearest obstacle measured elsewhere
        (the whole body on MuJoCo, :class:`robot.clearance.WholeBodyClearance`)."""
        if distance < self.clearance:
            self.clearance, self.part = float(distance), part
        if distance < 0.0:
            self.collision = True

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
            # Exact distances cost a root solve; skip points that cannot beat the minimum.
            near = distance_lower_bound(pts, e.center, e.semi_axes) < self.clearance
            if near.any():
                d = signed_distance(pts[near], e.center, e.semi_axes, e.yaw)
                if float(d.min()) < self.clearance:
                    self.clearance, self.part = float(d.min()), "points"
