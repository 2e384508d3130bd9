"""The horizon planner's route field between decisions (:class:`RouteCache`): kept while its
goal and box still fit, its goal a free path point beyond the horizon that only moves on, and
the channels the footsteps could not take shut in every field built after (:meth:`RouteCache.shut`).
The field itself is :class:`~controllers.navigation.route.RouteField`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from controllers.navigation.distance import signed_distance
from controllers.navigation.local_path import LocalPath
from controllers.navigation.obstacles import Obstacle
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.route import ROUTE_MARGIN, ROUTE_SPACING, TIGHT_COST, RouteField

__all__ = ["ROUTE_AHEAD", "ROUTE_MOVE", "SHUT_RADIUS", "RouteCache"]

ROUTE_AHEAD = 1.5  # [m] the route field's goal: this far along the path past the horizon
_ROUTE_PAD = 1.5  # [m] the route field's box: this much around the robot and the goal
ROUTE_MOVE = 0.3
"""[m] the route field is rebuilt when its goal lags this far behind the target along the path;
a goal ahead of the target is kept, and a rebuilt field's goal is never behind the last one's.
(A rule both ways, within 0.3 m of the target, made detour cycles: backing out of a pocket
moved the target back, the rebuilt field's goal came before an obstacle covering the path,
whose shorter way round was the other side; walking that way moved the goal past it again.
On MuJoCo, static_clutter seeds 113 and 482 stalled 104 and 117 steps that way.)"""
SHUT_RADIUS = 0.4
"""[m] how far from the walking centre :meth:`RouteCache.shut` blocks tight cells: the
channel the robot stalled before (it stalls a step or two short of one) and its mouth"""


class RouteCache:
    """The horizon planner's detour field (a :class:`RouteField`), kept between decisions."""

    def __init__(self) -> None:
        self._field: RouteField | None = None
        self._wanted: np.ndarray | None = None  # the target point, when the goal is further
        self._shut: tuple[np.ndarray, ...] = ()

    def clear(self) -> None:
        """Forget the field and its shut channels (the obstacles, path or parameters
        changed)."""
        self._field = None
        self._wanted = None
        self._shut = ()

    @property
    def shut_count(self) -> int:
        """How many channels are shut (:meth:`shut`), for :meth:`reopen`."""
        return len(self._shut)

    def reopen(self, count: int) -> None:
        """Forget the channels shut after the first ``count`` (and the field, if any was):
        the web preview's decision leaves the planner as it was."""
        if len(self._shut) > count:
            self._shut = self._shut[:count]
            self._field = None

    def shut(self, centre: np.ndarray) -> RouteField | None:
        """Block the tight cells within :data:`SHUT_RADIUS` of the walking centre ``centre``
        ((2,) [m]) in the field and every field built after it (until :meth:`clear`); the
        field so changed, or None if no free tight cell is there.

        The planner calls it where the field sees a way round but the detour search finds
        no safe plan along it: a diagonal channel of tight cells a cell wide, open to the
        walking centre's disc, that the footsteps (turning into it, the feet alternating
        either side of the centre) cannot thread. The robot held ``blocked`` before it with
        the way round the obstacles open (static_clutter seeds 727 and 886); with the channel
        shut the field leads round it, or, if no other way is left, says so."""
        if self._field is None:
            return None
        disc = np.array([centre[0], centre[1], SHUT_RADIUS])
        field = self._field.shut_tight(disc)
        if field is not None:
            self._shut += (disc,)
            self._field = field
        return field

    def field(
        self,
        obstacles: Sequence[Obstacle],
        local: LocalPath,
        s0: float,
        centre: np.ndarray,
        reach: float,
        half_width: float,
        path: FunctionPath | PolylinePath | None = None,
    ) -> RouteField | None:
        """The detour field to a path point beyond the horizon, around the static of
        ``obstacles`` (None if there are none); kept while its goal and box still fit.
        ``local`` is the path about the robot, ``s0`` [m] the walking centre's ``centre``
        ((2,) [m]) progress on it, ``reach`` [m] how far the horizon's steps can go and
        ``half_width`` [m] the robot's half width about its walking centre (cells within
        :data:`ROUTE_MARGIN` of it are tight). The goal is the first path point from there
        on, 0.1 m apart, that the robot fits at; if none of the first 2 m does (obstacles lie
        along the path there), the first further along ``path`` (the whole path, when
        given) that does."""
        static = tuple(o for o in obstacles if not o.moving)
        if not static:
            return None
        target = s0 + reach + ROUTE_AHEAD
        field = self._field
        if field is not None:
            # the goal only moves on (see ROUTE_MOVE): a robot that walks back along the
            # path (a detour out of a pocket) keeps it, and a new one is never behind it
            goal = field.origin + field.spacing * field.goal_cell[::-1]
            reached = float(local.project(goal[None, :])[0][0])
            wanted = reached  # the target the field was built for
            if self._wanted is not None:  # a goal further on: kept while the target is near
                wanted = float(local.project(self._wanted[None, :])[0][0])
            inside = np.all(centre - field.origin > reach) and np.all(
                field.origin + field.spacing * (np.array(field.shape[::-1]) - 1) - centre > reach
            )
            if inside and target - wanted < ROUTE_MOVE:
                return field
            target = max(target, reached)
        goals = local.point_at(target + 0.1 * np.arange(20))
        self._wanted = None
        if path is not None and _clearance(static, goals).max() < half_width + _GOAL_SLACK:
            self._wanted = goals[0]
            goals = _free_goal(static, path, target, half_width + _GOAL_SLACK, goals)
        lo = np.minimum(centre, goals.min(axis=0)) - reach - _ROUTE_PAD
        # cells on the world's grid: a field rebuilt a few mm over reads the same cells
        lo = ROUTE_SPACING * np.floor(lo / ROUTE_SPACING)
        hi = np.maximum(centre, goals.max(axis=0)) + reach + _ROUTE_PAD
        self._field = RouteField(
            static,
            goals,
            lo,
            hi,
            half_width,
            margin=ROUTE_MARGIN,
            tight_cost=TIGHT_COST,
            shut=self._shut,
        )
        return self._field


_GOAL_SLACK = ROUTE_SPACING
"""[m] a goal point is taken when the robot fits there with this to spare: its cell's centre,
within ``ROUTE_SPACING / sqrt(2)`` of it, is then free"""


def _clearance(obstacles: Sequence[Obstacle], points: np.ndarray) -> np.ndarray:
    """(M,) the least signed distance [m] of (M, 2) ``points`` to the static ``obstacles``."""
    ctr = np.array([o.ellipse.center for o in obstacles], float)
    axes = np.array([o.ellipse.semi_axes for o in obstacles], float)
    yaw = np.array([o.ellipse.yaw for o in obstacles], float)
    d = signed_distance(points[:, None, :], ctr[None], axes[None], yaw[None])
    return d.min(axis=1)


def _free_goal(
    obstacles: Sequence[Obstacle],
    path: FunctionPath | PolylinePath,
    start: float,
    need: float,
    fallback: np.ndarray,
) -> np.ndarray:
    """(1, 2) the first point of ``path`` from arc length ``start`` [m] on, 0.1 m apart, whose
    clearance is at least ``need`` [m] (a closed path is searched one lap; an open one to its
    end and 2 m past it); ``fallback`` if there is none. Without it the route field's goal
    lay inside the obstacles that cover 2 m of the path, the field had no way round anywhere,
    and the planner reported blocked where a route existed (static_clutter seed 38)."""
    closed = isinstance(path, PolylinePath) and path.closed
    # an open path is searched to its end and 2 m on along its end's tangent (walking past
    # the end counts as reaching it)
    end = start + path.length if closed else max(path.length, start) + 2.0
    pts = LocalPath.around(path, start, behind=0.0, ahead=end - start, spacing=0.1).vertices
    for lo in range(0, len(pts), 200):  # in chunks: the first free point is usually near
        ok = np.flatnonzero(_clearance(obstacles, pts[lo : lo + 200]) >= need)
        if len(ok):
            return pts[lo + ok[:1]]
    return fallback
