"""Which cells of the route field's grid the robot fits in: the signed distance of each cell
centre to the nearest obstacle, and the best of a few points inside the cells where only part
of the cell may fit the robot.

A cell is free when the robot's half width fits *somewhere in it*, not only at its centre.
With the centre only, a channel whose free band is narrower than a cell (5 cm) is open or shut
by where the grid's rows happen to fall: ``tight_gap``'s 0.432 m gap leaves its walking centre
a 2 cm band, and as the MuJoCo biped drifted a few millimetres the rebuilt field shut the gap
and sent the robot round the wall (1 of 5 starts 1 mm apart went through; the gap moved 2-3 cm
off the grid, the step model detoured too). The points inside a cell are a 5 x 5 lattice
``h / 5`` apart (with the neighbours', one lattice over the grid), so any straight band of free
centres at least ``h / 5 * sqrt(2)`` (1.4 cm) wide holds one (1 cm along a grid axis); only
cells whose centre misses by less than half a diagonal are looked at, against the obstacles
near them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from controllers.navigation.distance import BROAD_SLACK, broad_gap, signed_distance
from controllers.navigation.obstacles import Obstacle

_INSIDE = np.array([(i, j) for i in range(-2, 3) for j in range(-2, 3) if i or j], float) / 5.0
"""(24, 2) the points a cell is tried at besides its centre, in cells"""


def best_in_cells(
    obstacles: Sequence[Obstacle],
    xs: np.ndarray,
    ys: np.ndarray,
    clear: np.ndarray,
    radius: float,
    pairs: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> np.ndarray:
    """(ny nx,) the largest clearance [m] of the points inside each cell of the grid ``xs``
    (nx,) x ``ys`` (ny,) [m] whose centre's clearance ``clear`` (ny nx,) [m] is within half a
    diagonal below ``radius`` [m] (-inf at every other cell): where the robot may fit only in
    part of the cell. ``pairs``: :func:`near_cells` of the grid with a ``need`` of at least
    ``radius`` and half a diagonal (the points are nearer their centre than that)."""
    out = np.full(len(clear), -np.inf)
    h = xs[1] - xs[0] if len(xs) > 1 else 1.0
    maybe = (clear < radius) & (clear >= radius - h / math.sqrt(2.0))
    if not maybe.any():
        return out
    # the obstacles that can reach a point inside within the radius: the centre's pairs up to
    # radius + a half diagonal
    ci, ki, d = pairs
    pick = maybe[ci] & (d < radius + h / math.sqrt(2.0) + BROAD_SLACK)
    ci, ki = ci[pick], ki[pick]
    ctr = np.array([o.ellipse.center for o in obstacles], float)
    axes = np.array([o.ellipse.semi_axes for o in obstacles], float)
    yaw = np.array([o.ellipse.yaw for o in obstacles], float)
    nx = len(xs)
    centre = np.column_stack((xs[ci % nx], ys[ci // nx]))  # (P, 2)
    pts = centre[:, None, :] + h * _INSIDE[None, :, :]  # (P, 24, 2)
    dist = signed_distance(pts, ctr[ki, None], axes[ki, None], yaw[ki, None])  # (P, 24)
    cells, row = np.unique(ci, return_inverse=True)
    least = np.full((len(cells), len(_INSIDE)), np.inf)
    np.minimum.at(least, row, dist)  # each point's nearest obstacle
    out[cells] = least.max(axis=1)
    return out


def near_cells(
    obstacles: Sequence[Obstacle], xs: np.ndarray, ys: np.ndarray, need: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (obstacle, cell) pairs of the grid ``xs`` (nx,) x ``ys`` (ny,) [m] (cell
    ``i nx + j`` at ``(xs[j], ys[i])``) whose centre distance less the larger semi-axis is
    below ``need`` [m] (+ ``BROAD_SLACK``): their cells, obstacles and exact signed distances
    [m], (P,) each. Only each obstacle's window of cells within reach is looked at (the grid
    is regular)."""
    h = xs[1] - xs[0] if len(xs) > 1 else 1.0
    ctr = np.array([o.ellipse.center for o in obstacles], float)
    axes = np.array([o.ellipse.semi_axes for o in obstacles], float)
    yaw = np.array([o.ellipse.yaw for o in obstacles], float)
    big = axes.max(axis=1)
    reach = max(float(big.max()) + need, 0.0) + BROAD_SLACK
    w = math.ceil(2.0 * reach / h) + 4  # cells a window spans, with a cell of slack each side
    ny, nx = len(ys), len(xs)
    if w >= max(nx, ny):  # windows as large as the grid: every cell
        jj, ii = (
            np.broadcast_to(np.arange(nx), (len(ctr), nx)),
            np.broadcast_to(np.arange(ny), (len(ctr), ny)),
        )
    else:
        j0 = np.floor((ctr[:, 0] - reach - xs[0]) / h).astype(int) - 1
        i0 = np.floor((ctr[:, 1] - reach - ys[0]) / h).astype(int) - 1
        jj, ii = j0[:, None] + np.arange(w), i0[:, None] + np.arange(w)
    inside = ((jj >= 0) & (jj < nx))[:, None, :] & ((ii >= 0) & (ii < ny))[:, :, None]
    jc, ic = np.clip(jj, 0, nx - 1), np.clip(ii, 0, ny - 1)
    dx = xs[jc] - ctr[:, 0, None]  # (K, wx)
    dy = ys[ic] - ctr[:, 1, None]  # (K, wy)
    gap = broad_gap(dx[:, None, :], dy[:, :, None])  # (K, wy, wx)
    near = inside & (gap - big[:, None, None] < need + BROAD_SLACK)
    ki, a, b = np.nonzero(near)
    ci = ic[ki, a] * nx + jc[ki, b]
    cells = np.column_stack((xs[jc[ki, b]], ys[ic[ki, a]]))
    return ci, ki, signed_distance(cells, ctr[ki], axes[ki], yaw[ki])
