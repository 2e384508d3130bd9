"""The horizon planner's cost-to-go beyond its horizon: how far static obstacles make the
walking centre detour on its way to a point on the path ahead.

A plan that ends in front of an obstacle on the path has made progress along the path but
must walk around it later; one that ends beside it need not. :class:`RouteField` measures the
difference on a grid of ``spacing`` [m]: the geodesic distance to the ``goal`` (a path point
beyond the horizon) around the static obstacles, Dijkstra on the 8-connected grid
(:func:`scipy.sparse.csgraph.dijkstra`), less the same grid's distance without obstacles (the
octile distance), so the detour is exactly 0 where nothing is in the way and the grid's
metrication error cancels.

A cell is free when the robot's half width ``radius`` (half the step width plus half the sole,
map error and margin) fits at its centre: the signed distance of the centre is at least
``radius``. (It used to be free when the walking centre fitted *anywhere* in the cell, ``radius``
less the half diagonal: at 0.1 m cells that opened gaps 14 cm narrower than the robot, and the
field led the robot into pockets it then could not leave, ``blocked`` where the route check
saw a way round.) Cells that fit it by less than ``margin`` are *tight*: crossing them costs
``1 + tight_cost`` times their length, so the field prefers a way round to a channel barely as
wide as the robot, and where the robot stands close to an obstacle its detour falls away from
it (the grid is 5 cm: at 0.1 m the robot standing a sole's width from an obstacle had blocked
cells all round and the field was flat there). The field shapes the cost only; safety is the
footstep barriers' business.

:class:`RouteCache` keeps the horizon planner's field between decisions while its goal and box
still fit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from controllers.navigation.distance import signed_distance
from controllers.navigation.local_path import LocalPath
from controllers.navigation.obstacles import Obstacle

UNREACHABLE = 100.0  # [m] the detour reported where the goal cannot be reached
ROUTE_SPACING = 0.05
"""[m] the route field's cells (at 0.1 m the robot, standing a sole's width from an obstacle,
has blocked cells around it and the field there is flat)"""
TIGHT_COST = 4.0
"""[-] the extra cost per metre of a cell within :data:`ROUTE_MARGIN` of being blocked"""
ROUTE_AHEAD = 1.5  # [m] the route field's goal: this far along the path past the horizon
_ROUTE_PAD = 1.5  # [m] the route field's box: this much around the robot and the goal
_ROUTE_MOVE = 0.3  # [m] the route field is rebuilt when its goal lags by this much
ROUTE_MARGIN = 0.04
"""[m] the route field's cells within this of being blocked are *tight* (slow, at
:data:`TIGHT_COST`): the field prefers a way round to a channel only a few millimetres wider
than the soles' cover (where the footsteps, turning, with their swing boxes widening as the
soles yaw, stall), and its cost falls away from the obstacles where the robot stands close"""
_SQRT2 = math.sqrt(2.0)


class RouteField:
    """Detour [m] to ``goal`` around ``obstacles`` (static) over the box ``lo``-``hi`` [m].

    Args:
        obstacles: the static obstacles.
        goal: (G, 2) points on the path to reach [m], in order of preference: the first whose
            cell is free is the goal (the first if none is).
        lo, hi: (2,) the box's corners [m].
        radius: the robot's half width about its walking centre [m].
        spacing: cell size [m].
        margin: cells within ``radius + margin`` [m] of an obstacle are *tight*: crossing
            them costs ``1 + tight_cost`` times their length [m/m].
        tight_cost: the extra cost of a tight cell [-].
    """

    def __init__(
        self,
        obstacles: Sequence[Obstacle],
        goal: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        radius: float,
        spacing: float = ROUTE_SPACING,
        margin: float = 0.0,
        tight_cost: float = 0.0,
    ) -> None:
        self.spacing = h = spacing
        self.origin = np.asarray(lo, dtype=float)
        self.shape = ny, nx = (
            math.ceil((hi[1] - lo[1]) / h) + 1,
            math.ceil((hi[0] - lo[0]) / h) + 1,
        )
        xs = self.origin[0] + h * np.arange(nx)
        ys = self.origin[1] + h * np.arange(ny)
        cx, cy = np.meshgrid(xs, ys)
        cells = np.column_stack((cx.ravel(), cy.ravel()))
        clear = np.full(len(cells), np.inf)  # signed distance to the nearest obstacle [m]
        for o in obstacles:
            e = o.ellipse
            near = np.hypot(*(cells - np.asarray(e.center)).T) - max(e.semi_axes) < radius + margin
            if near.any():
                idx = np.flatnonzero(near)
                d = signed_distance(cells[near], e.center, e.semi_axes, e.yaw)
                clear[idx] = np.minimum(clear[idx], d)
        # blocked: the robot does not fit at the cell's centre; tight: it fits, narrowly
        self.free = (clear >= radius).reshape(ny, nx)
        self.tight = (self.free & (clear < radius + margin).reshape(ny, nx)) if margin > 0 else None
        self.tight_cost = tight_cost
        goals = self._cell(np.atleast_2d(np.asarray(goal, dtype=float)))
        ok = self.free[goals[:, 0], goals[:, 1]]
        self.goal_cell = goals[int(np.argmax(ok))] if ok.any() else goals[0]
        self.dist = self._dijkstra()
        gi, gj = self.goal_cell
        iy, ix = np.mgrid[0:ny, 0:nx]
        dx, dy = np.abs(ix - gj), np.abs(iy - gi)
        octile = h * (np.maximum(dx, dy) + (_SQRT2 - 1.0) * np.minimum(dx, dy))
        self.detour_grid = np.where(np.isfinite(self.dist), self.dist - octile, np.inf)

    def _cell(self, points: np.ndarray) -> np.ndarray:
        """(M, 2) the ``(row, column)`` of the nearest cell centre, clamped to the grid."""
        q = np.rint((points - self.origin) / self.spacing).astype(int)
        ny, nx = self.shape
        return np.column_stack((np.clip(q[:, 1], 0, ny - 1), np.clip(q[:, 0], 0, nx - 1)))

    def _dijkstra(self) -> np.ndarray:
        ny, nx = self.shape
        free = self.free
        gi, gj = self.goal_cell
        if not free[gi, gj]:
            return np.full((ny, nx), np.inf)
        node = np.arange(ny * nx).reshape(ny, nx)
        rows, cols, w = [], [], []
        h = self.spacing

        tight = self.tight if self.tight is not None else np.zeros_like(free)
        slow = 1.0 + self.tight_cost * tight  # (ny, nx) cost per metre in each cell

        def link(a, b, ok, cost):
            rows.append(a[ok])
            cols.append(b[ok])
            # half of the edge in each cell
            w.append(cost * 0.5 * (slow.ravel()[a[ok]] + slow.ravel()[b[ok]]))

        link(node[:, :-1], node[:, 1:], free[:, :-1] & free[:, 1:], h)
        link(node[:-1, :], node[1:, :], free[:-1, :] & free[1:, :], h)
        # diagonals only where both cells beside them are free (no cutting a corner)
        side = free[:-1, :-1] & free[1:, 1:] & free[:-1, 1:] & free[1:, :-1]
        link(node[:-1, :-1], node[1:, 1:], side, _SQRT2 * h)
        link(node[:-1, 1:], node[1:, :-1], side, _SQRT2 * h)
        graph = csr_matrix(
            (np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))),
            shape=(ny * nx, ny * nx),
        )
        d = dijkstra(graph, directed=False, indices=int(node[gi, gj]))
        return np.asarray(d).reshape(ny, nx)

    @property
    def reachable(self) -> bool:
        """Whether the goal's cell is free."""
        gi, gj = self.goal_cell
        return bool(self.free[gi, gj])

    def detour(self, points: np.ndarray) -> np.ndarray:
        """(M,) the detour [m] at (M, 2) points: bilinear over the 4 surrounding cells, a
        blocked or unreachable one replaced by the largest finite of them
        (:data:`UNREACHABLE` if none); outside the box, the nearest edge cell's."""
        q = (np.asarray(points, dtype=float) - self.origin) / self.spacing
        ny, nx = self.shape
        x = np.clip(q[:, 0], 0.0, nx - 1.0)
        y = np.clip(q[:, 1], 0.0, ny - 1.0)
        j0 = np.minimum(np.floor(x).astype(int), max(nx - 2, 0))
        i0 = np.minimum(np.floor(y).astype(int), max(ny - 2, 0))
        j1, i1 = np.minimum(j0 + 1, nx - 1), np.minimum(i0 + 1, ny - 1)
        fx, fy = x - j0, y - i0
        g = self.detour_grid
        vals = np.stack((g[i0, j0], g[i0, j1], g[i1, j0], g[i1, j1]), axis=1)
        wts = np.stack(((1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy), axis=1)
        finite = np.isfinite(vals)
        fill = np.where(finite, vals, -np.inf).max(axis=1)
        fill = np.where(np.isfinite(fill), fill, UNREACHABLE)
        vals = np.where(finite, vals, fill[:, None])
        return np.minimum((vals * wts).sum(axis=1), UNREACHABLE)


class RouteCache:
    """The horizon planner's detour field (a :class:`RouteField`), kept between decisions."""

    def __init__(self) -> None:
        self._field: RouteField | None = None

    def clear(self) -> None:
        """Forget the field (the obstacles, path or parameters changed)."""
        self._field = None

    def field(
        self,
        obstacles: Sequence[Obstacle],
        local: LocalPath,
        s0: float,
        centre: np.ndarray,
        reach: float,
        half_width: float,
    ) -> RouteField | None:
        """The detour field to a path point beyond the horizon, around the static of
        ``obstacles`` (None if there are none); kept while its goal and box still fit.
        ``local`` is the path about the robot, ``s0`` [m] the walking centre's ``centre``
        ((2,) [m]) progress on it, ``reach`` [m] how far the horizon's steps can go and
        ``half_width`` [m] the robot's half width about its walking centre (cells within
        :data:`ROUTE_MARGIN` of it are tight)."""
        static = tuple(o for o in obstacles if not o.moving)
        if not static:
            return None
        target = s0 + reach + ROUTE_AHEAD
        field = self._field
        if field is not None:
            goal = field.origin + field.spacing * field.goal_cell[::-1]
            inside = np.all(centre - field.origin > reach) and np.all(
                field.origin + field.spacing * (np.array(field.shape[::-1]) - 1) - centre > reach
            )
            if inside and np.hypot(*(goal - local.point_at([target])[0])) < _ROUTE_MOVE:
                return field
        goals = local.point_at(target + 0.1 * np.arange(20))
        lo = np.minimum(centre, goals.min(axis=0)) - reach - _ROUTE_PAD
        hi = np.maximum(centre, goals.max(axis=0)) + reach + _ROUTE_PAD
        self._field = RouteField(
            static, goals, lo, hi, half_width, margin=ROUTE_MARGIN, tight_cost=TIGHT_COST
        )
        return self._field
