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
map error and margin) fits somewhere in it: the signed distance of its centre, or of one of a
lattice of points inside it, is at least ``radius`` (:mod:`~controllers.navigation.route_cells`;
with the centre alone a channel narrower than a cell was open or shut by where the grid's rows
fell). (It used to be free when the walking centre fitted *anywhere* by a Lipschitz bound,
``radius`` less the half diagonal: at 0.1 m cells that opened gaps 14 cm narrower than the
robot, and the field led the robot into pockets it then could not leave, ``blocked`` where the
route check saw a way round; the points inside are exact: every free cell has a point the
robot fits at.) The grid lies on the world's: a field rebuilt as the robot moves reads the
same cells.
Cells that fit it by less than ``margin`` are *tight*: crossing them costs
``1 + tight_cost`` times their length, so the field prefers a way round to a channel barely as
wide as the robot, and where the robot stands close to an obstacle its detour falls away from
it (the grid is 5 cm: at 0.1 m the robot standing a sole's width from an obstacle had blocked
cells all round and the field was flat there). The field shapes the cost only; safety is the
footstep barriers' business.

:class:`~controllers.navigation.route_cache.RouteCache` keeps the horizon planner's field
between decisions while its goal and box still fit.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from controllers.navigation.obstacles import Obstacle
from controllers.navigation.route_cells import best_in_cells, near_cells

UNREACHABLE = 100.0  # [m] the detour reported where the goal cannot be reached
ROUTE_SPACING = 0.05
"""[m] the route field's cells (at 0.1 m the robot, standing a sole's width from an obstacle,
has blocked cells around it and the field there is flat)"""
TIGHT_COST = 4.0
"""[-] the extra cost per metre of a cell within :data:`ROUTE_MARGIN` of being blocked"""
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
        shut: discs ``(x, y, r)`` [m] whose tight cells are blocked
            (:meth:`~controllers.navigation.route_cache.RouteCache.shut`).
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
        shut: Sequence[np.ndarray] = (),
    ) -> None:
        self.spacing = h = spacing
        self.origin = np.asarray(lo, dtype=float)
        self.shape = ny, nx = (
            math.ceil((hi[1] - lo[1]) / h) + 1,
            math.ceil((hi[0] - lo[0]) / h) + 1,
        )
        xs = self.origin[0] + h * np.arange(nx)
        ys = self.origin[1] + h * np.arange(ny)
        clear = np.full(ny * nx, np.inf)  # signed distance to the nearest obstacle [m]
        if obstacles:
            # (pairs far enough for the tight band and for the points inside a cell)
            pairs = near_cells(obstacles, xs, ys, radius + max(margin, h))
            np.minimum.at(clear, pairs[0], pairs[2])
            # a cell is free where the robot fits somewhere in it, not only at its centre
            # (route_cells.py: a channel narrower than a cell open or shut by the grid's offset)
            clear = np.maximum(clear, best_in_cells(obstacles, xs, ys, clear, radius, pairs))
        # blocked: the robot fits nowhere in the cell; tight: it fits, narrowly
        self.free = (clear >= radius).reshape(ny, nx)
        self.tight = (self.free & (clear < radius + margin).reshape(ny, nx)) if margin > 0 else None
        self.tight_cost = tight_cost
        self.goals = self._cell(np.atleast_2d(np.asarray(goal, dtype=float)))
        self._xy = (xs, ys)
        self._solve(tuple(shut))

    def _solve(self, shut: tuple[np.ndarray, ...]) -> None:
        """Block the tight cells in the discs ``shut`` (each ``(x, y, r)`` [m]), pick the goal
        cell and run the search."""
        if shut and self.tight is not None:
            for disc in shut:
                self.free = self.free & ~(self._in_disc(disc) & self.tight)
            self.tight = self.tight & self.free
        self.shut = shut
        goals = self.goals
        ok = self.free[goals[:, 0], goals[:, 1]]
        self.goal_cell = goals[int(np.argmax(ok))] if ok.any() else goals[0]
        self.dist = self._dijkstra()
        ny, nx, h = *self.shape, self.spacing
        gi, gj = self.goal_cell
        dx = np.abs(np.arange(nx) - gj)[None, :]  # (the cells' offsets from the goal's)
        dy = np.abs(np.arange(ny) - gi)[:, None]
        octile = h * (np.maximum(dx, dy) + (_SQRT2 - 1.0) * np.minimum(dx, dy))
        self.detour_grid = np.where(np.isfinite(self.dist), self.dist - octile, np.inf)

    def shut_tight(self, disc: np.ndarray) -> RouteField | None:
        """A copy with the tight cells within the disc ``(x, y, r)`` [m] blocked too, or None
        if none of them is free (nothing would change). See
        :meth:`~controllers.navigation.route_cache.RouteCache.shut`."""
        if self.tight is None or not np.any(self._in_disc(disc) & self.tight):
            return None
        out = copy.copy(self)
        out._solve((*self.shut, np.asarray(disc, dtype=float)))  # noqa: SLF001 (its own class)
        return out

    def _in_disc(self, disc: np.ndarray) -> np.ndarray:
        """(ny, nx) whether each cell's centre lies in the disc ``(x, y, r)`` [m]."""
        (xs, ys), (x, y, r) = self._xy, disc
        return (xs[None, :] - x) ** 2 + (ys[:, None] - y) ** 2 <= r * r

    def _cell(self, points: np.ndarray) -> np.ndarray:
        """(M, 2) the ``(row, column)`` of the nearest cell centre, clamped to the grid."""
        q = np.rint((points - self.origin) / self.spacing).astype(int)
        ny, nx = self.shape
        return np.column_stack((np.clip(q[:, 1], 0, ny - 1), np.clip(q[:, 0], 0, nx - 1)))

    def _dijkstra(self) -> np.ndarray:
        ny, nx = self.shape
        gi, gj = self.goal_cell
        if not self.free[gi, gj]:
            return np.full((ny, nx), np.inf)
        slow = None
        if self.tight is not None:  # (ny, nx) cost per metre in each cell
            slow = 1.0 + self.tight_cost * self.tight
        graph = _grid_graph(self.free, self.spacing, slow)
        d = dijkstra(graph, directed=True, indices=int(gi * nx + gj))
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
        return self._bilinear(self.detour_grid, points)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """(M,) the walking distance [m] to the goal round the obstacles at (M, 2) points,
        read off the grid as :meth:`detour` is (:data:`UNREACHABLE` where no cell near is
        reachable)."""
        return self._bilinear(self.dist, points)

    def _bilinear(self, g: np.ndarray, points: np.ndarray) -> np.ndarray:
        q = (np.asarray(points, dtype=float) - self.origin) / self.spacing
        ny, nx = self.shape
        x = np.clip(q[:, 0], 0.0, nx - 1.0)
        y = np.clip(q[:, 1], 0.0, ny - 1.0)
        j0 = np.minimum(np.floor(x).astype(int), max(nx - 2, 0))
        i0 = np.minimum(np.floor(y).astype(int), max(ny - 2, 0))
        j1, i1 = np.minimum(j0 + 1, nx - 1), np.minimum(i0 + 1, ny - 1)
        fx, fy = x - j0, y - i0
        vals = np.stack((g[i0, j0], g[i0, j1], g[i1, j0], g[i1, j1]), axis=1)
        wts = np.stack(((1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy), axis=1)
        finite = np.isfinite(vals)
        fill = np.where(finite, vals, -np.inf).max(axis=1)
        fill = np.where(np.isfinite(fill), fill, UNREACHABLE)
        vals = np.where(finite, vals, fill[:, None])
        return np.minimum((vals * wts).sum(axis=1), UNREACHABLE)


def _grid_graph(free: np.ndarray, h: float, slow: np.ndarray | None = None) -> csr_matrix:
    """The 8-connected graph of the free cells of ``free`` (ny, nx) (cell ``i nx + j``), edges
    ``h`` [m] straight and ``sqrt(2) h`` diagonal, a diagonal only where both cells beside it
    are free too (no cutting a corner); both directions of every edge, built row by row in
    CSR order (no sparse format conversions: they cost as much as the search). ``slow``
    (ny, nx): each cell's cost per metre (half of an edge lies in each of its two cells).

    The edges are one (N, 8) mask, neighbours in increasing index order, read once in memory
    order: its flat index is the edge's row and direction (``>> 3``, ``& 7``), each row's edge
    count the popcount of its 8 mask bytes, and the weights are gathered from the dense
    (N, 8) weights of every direction (the same floats as per edge, without its gathers)."""
    ny, nx = free.shape
    n = ny * nx
    pad = np.zeros((ny + 2, nx + 2), bool)
    pad[1:-1, 1:-1] = free
    spad = None
    if slow is not None:
        spad = np.zeros((ny + 2, nx + 2))
        spad[1:-1, 1:-1] = slow

    def at(grid: np.ndarray, di: int, dj: int) -> np.ndarray:
        return grid[1 + di : ny + 1 + di, 1 + dj : nx + 1 + dj]

    rows, offsets, lengths, beside = [], [], [], []
    for di in (-1, 0, 1):  # neighbours in increasing index order
        for dj in (-1, 0, 1):
            if di == dj == 0:
                continue
            ok = free & at(pad, di, dj)
            if di and dj:
                ok = ok & at(pad, di, 0) & at(pad, 0, dj)
            rows.append(ok.ravel())
            offsets.append(di * nx + dj)
            lengths.append(_SQRT2 * h if di and dj else h)
            if spad is not None:
                beside.append(at(spad, di, dj).ravel())
    ok = np.column_stack(rows)  # (N, 8)
    flat = np.flatnonzero(ok)
    node = flat >> 3
    cols = (node + np.array(offsets)[flat & 7]).astype(np.int32)
    if slow is None:
        w = np.broadcast_to(np.array(lengths), ok.shape).ravel()[flat]
    else:
        per = slow.ravel()[:, None]
        w = (np.array(lengths)[None, :] * 0.5 * (per + np.column_stack(beside))).ravel()[flat]
    indptr = np.zeros(n + 1, np.int32)
    np.cumsum(np.bitwise_count(ok.view(np.uint64).ravel()), out=indptr[1:])
    return csr_matrix((w, cols, indptr), shape=(n, n))


class RouteProgress:
    """The route field as the detour search's progress: ``-`` the walking distance to the
    goal round the static obstacles (:meth:`RouteField.distance`), with the interface of
    :meth:`~controllers.navigation.local_path.LocalPath.project_xy` (no cross-track error: the
    detour search does not track the path). Its "path heading" is the way the route goes, the
    direction in which the distance falls fastest (central differences a cell apart; ``nan``
    where the field is flat or unreachable, where no way is known), and the route's end, where
    that progress reaches 0, is :data:`END`."""

    END = 0.0
    """[m] the progress at the goal (``-`` its distance)"""

    def __init__(self, field: RouteField) -> None:
        self.field = field

    def progress(self, points: np.ndarray) -> np.ndarray:
        """(M,) ``-`` the distance to the goal [m] at (M, 2) points."""
        return -self.field.distance(points)

    def project_xy(
        self, x: np.ndarray, y: np.ndarray, near: np.ndarray | None = None, window: int = 3
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(progress, 0, heading)`` at the points ``(x, y)`` (same shapes) [m], [m], [rad]."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        pts = np.column_stack((x.ravel(), y.ravel()))
        prog = self.progress(pts).reshape(x.shape)
        h = self.field.spacing
        off = np.array([[h, 0.0], [-h, 0.0], [0.0, h], [0.0, -h]])
        d = self.field.distance((pts[None, :, :] + off[:, None, :]).reshape(-1, 2))
        n = len(pts)
        gx, gy = (d[:n] - d[n : 2 * n]) / (2 * h), (d[2 * n : 3 * n] - d[3 * n :]) / (2 * h)
        # a distance field falls at 1 m/m; much less is a flat or unreachable stretch
        known = (np.hypot(gx, gy) > 0.5) & (np.max(d.reshape(4, n), axis=0) < UNREACHABLE)
        heading = np.where(known, np.arctan2(-gy, -gx), np.nan).reshape(x.shape)
        return prog, np.zeros_like(prog), heading
