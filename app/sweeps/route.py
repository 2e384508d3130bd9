"""Does a route for the robot exist from its start to the path's end? (independent of the planner)

The report's "success where a route exists" needs to know which static scenes are solvable at
all. This module answers it with a grid search over free space, using nothing of the planner:
only the obstacles' signed distance (:func:`controllers.navigation.distance.signed_distance`,
tested against brute force in ``tests/test_distance.py``) and the path's geometry.

**Robot model.** The robot is a disc of radius ``r = step_width / 2 + sole width / 2 + map
error`` [m] about its walking centre (:func:`half_width`; the shipped biped on its identified
map, which scenes default to: 0.0955 + 0.065 + 0.0454 = 0.206 m; on the kinematic map 0.10 +
0.065 + 0 = 0.165 m). Across its direction of travel the disc is exactly as wide as the
two soles; along it, the disc reaches ``r`` ahead of the centre where a sole reaches
``sole length / 2 = 0.12`` m beyond its footstep point (the disc is the more conservative
there); turning in place sweeps the sole corners out to ``hypot(step_width / 2 + sole width /
2, sole length / 2) = 0.204`` m, which the disc does not cover (optimistic for turning in a
tight spot). A route must keep the centre within ``corridor`` [m] of the path (a robot that
tracks the path is not asked to find a detour around the whole clutter band).

**Two grids, one answer.** With square cells of side ``h`` (default 5 cm) and ``delta = h /
sqrt(2)`` (the half diagonal), the signed distance ``d`` to the obstacles being 1-Lipschitz:

- *conservative*: a cell is free when ``d(cell centre) > r + delta`` (every point of the cell
  keeps the disc clear); a 4-connected chain of free cells from the start's cell to the end's
  cell is a route (the segments between the centres stay inside the cells), so **True** is
  certain;
- *optimistic*: a cell is free when ``d(cell centre) > r - delta`` (some point of it might keep
  the disc clear); any continuous route passes through an 8-connected chain of such cells, so
  no chain means **False** is certain.

:func:`route_exists` returns True, False, or None ("unknown") when the two disagree: a passage
within about ``2 delta`` (7 cm at 5 cm cells) of the robot's width, or a start or end within
``delta`` of touching an obstacle. Corridor membership is judged at the cell centres, the same
for both grids (so both answers are about the same corridor).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from controllers.navigation.distance import signed_distance
from controllers.navigation.foot import BIPED_FOOT, FootGeometry
from controllers.navigation.footstep_map import FootstepMap
from controllers.navigation.obstacles import Obstacle
from controllers.navigation.paths import FunctionPath, PolylinePath

CELL = 0.05
"""grid cell side [m] (4-8 cm is the useful range: finer cells narrow the unknown band)"""
CORRIDOR = 2.0
"""half-width [m] about the path within which a route must keep the walking centre (today's
planner walked round a wall reaching 1.6 m either side of the path, 1.8 m off it)"""
_PATH_SAMPLES = 4001  # path points for the corridor test (a few mm apart on a sweep's paths)
_SUB = 64  # the corridor brackets' subsample: every 64th path point (h ~ 5 cm)
_GUARD = 1e-9  # [m] rounding guard of the brackets
_FOUR = ndimage.generate_binary_structure(2, 1)
_EIGHT = ndimage.generate_binary_structure(2, 2)


def half_width(fmap: FootstepMap, foot: FootGeometry = BIPED_FOOT) -> float:
    """The robot's half-width [m]: ``step_width / 2 + foot.width / 2 + error_bound``."""
    return fmap.step_width / 2 + foot.width / 2 + fmap.error_bound


def _connected(free: np.ndarray, a: tuple[int, int], b: tuple[int, int], eight: bool) -> bool:
    if not (free[a] and free[b]):
        return False
    labels, _ = ndimage.label(free, structure=_EIGHT if eight else _FOUR)
    return bool(labels[a] == labels[b])


@dataclass
class _Grid:
    """The cells of a route check: centres ``flat`` (M, 2) [m] of a ``shape`` grid, the
    signed distance ``d`` (shape) [m] to the obstacles, the start and goal cells."""

    path: np.ndarray
    lo: np.ndarray
    flat: np.ndarray
    shape: tuple[int, int]
    d: np.ndarray
    radius: float
    delta: float
    a: tuple[int, int]
    b: tuple[int, int]

    def connected(self, inside: np.ndarray, *, eight: bool, conservative: bool) -> bool:
        """Whether the start and goal cells are joined by cells of ``inside`` (grid shape) that
        are free: conservatively (4-connected, ``d > r + delta``) or optimistically
        (8-connected, ``d > r - delta``)."""
        inside = inside.copy()
        # The robot stands at the start and the end is where it must get to: both count as
        # inside the corridor even if the start is off the path.
        inside[self.a] = inside[self.b] = True
        margin = self.delta if conservative else -self.delta
        return _connected(inside & (self.d > self.radius + margin), self.a, self.b, eight)

    def answer(self, inside: np.ndarray) -> bool | None:
        if self.connected(inside, eight=False, conservative=True):
            return True
        if not self.connected(inside, eight=True, conservative=False):
            return False
        return None


def _grid(
    path_points: np.ndarray,
    obstacles: Sequence[Obstacle],
    start: np.ndarray,
    radius: float,
    t: float,
    cell: float,
    corridor: float,
) -> _Grid:
    path_points = np.asarray(path_points, dtype=float)
    start = np.asarray(start, dtype=float)
    goal = path_points[-1]
    pad = corridor + 2 * cell
    lo = np.minimum(path_points.min(axis=0), start) - pad
    hi = np.maximum(path_points.max(axis=0), start) + pad
    shape = tuple(math.ceil(float(v)) for v in (hi - lo) / cell)
    ix, iy = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    centres = lo + (np.stack((ix, iy), axis=-1) + 0.5) * cell  # (nx, ny, 2)
    flat = centres.reshape(-1, 2)
    delta = cell / math.sqrt(2.0)
    # Signed distance to the nearest obstacle, computed only where it can matter: a cell
    # farther than max(a, b) + radius + delta from an ellipse's centre is clear of it in both
    # grids, so it keeps +inf there (a tenth of the work on a sweep's scenes).
    d = np.full(shape, np.inf)
    for o in obstacles:
        e = o.ellipse_at(t)
        reach = max(e.semi_axes) + radius + delta + cell
        # the cells within reach lie in this box of indices (one cell of slack each side)
        i0, j0 = np.maximum(np.floor((np.asarray(e.center) - reach - lo) / cell) - 1, 0)
        i1, j1 = np.floor((np.asarray(e.center) + reach - lo) / cell) + 2
        box = (slice(int(i0), int(i1)), slice(int(j0), int(j1)))
        part = centres[box]
        near = np.hypot(part[..., 0] - e.center[0], part[..., 1] - e.center[1]) <= reach
        if near.any():
            here = signed_distance(part[near], np.array(e.center), np.array(e.semi_axes), e.yaw)
            d[box][near] = np.minimum(d[box][near], here)

    def index(p: np.ndarray) -> tuple[int, int]:
        i, j = np.floor((p - lo) / cell).astype(int)
        return int(i), int(j)

    return _Grid(
        path_points,
        lo,
        flat,
        (shape[0], shape[1]),
        d,
        radius,
        delta,
        index(start),
        index(goal),
    )


def _coarse_masks(
    tree: cKDTree, lo: np.ndarray, shape: tuple[int, int], cell: float, t_in: float, t_out: float
) -> tuple[np.ndarray, np.ndarray]:
    """``(D' <= t_in, D' <= t_out)`` over the cells of a ``shape`` grid from ``lo`` [m] (cell
    centres at ``lo + (index + 0.5) cell``), ``D'`` the distance to ``tree``'s points,
    ``t_in <= t_out`` [m]. Square blocks of ``B`` cells are settled from the distance at their
    centre (``D'`` is 1-Lipschitz, every cell centre of the block within ``r = (B - 1) cell /
    sqrt 2`` of it): below ``t_in - r`` both hold for the whole block, above ``t_out + r``
    neither; the rest split into four, down to single cells (a few thousand queries, not one
    per cell)."""
    inner = np.zeros(shape, bool)
    outer = np.zeros(shape, bool)
    size = 1 << max(0, math.ceil(math.log2(max(shape))))
    blocks = np.zeros((1, 2), int)  # lower-left cell index of each unsettled block
    while len(blocks):
        centre = lo + (blocks + 0.5 * size) * cell
        r = (size - 1) * cell / math.sqrt(2.0)
        d, _ = tree.query(centre, distance_upper_bound=t_out + r + cell)
        for sure, mask in ((d + r <= t_in, inner), (d + r <= t_out, outer)):
            if sure.any():  # paint the settled blocks: mark them on the block grid, upsample
                level = np.zeros((-(-shape[0] // size), -(-shape[1] // size)), bool)
                i, j = (blocks[sure] // size).T
                level[i, j] = True
                mask |= level.repeat(size, 0).repeat(size, 1)[: shape[0], : shape[1]]
        if size == 1:
            break
        split = blocks[(d + r > t_in) & (d - r <= t_out)]
        half = size // 2
        blocks = (split[:, None, :] + half * np.array([[0, 0], [0, 1], [1, 0], [1, 1]])).reshape(
            -1, 2
        )
        blocks = blocks[(blocks[:, 0] < shape[0]) & (blocks[:, 1] < shape[1])]
        size = half
    return inner, outer


def _inside_corridor(
    grid: _Grid, corridor: float, cell: float, sub: int = _SUB
) -> tuple[np.ndarray, np.ndarray, Callable[[], np.ndarray]]:
    """``(inner, outer, exact)`` corridor masks (grid shape) of ``grid``'s cells: ``exact()``
    is "the nearest of the path points within ``corridor``" (a k-d tree query per cell is most
    of the check's time, and slow for cells ~``corridor`` from a curved path); ``inner`` and
    ``outer`` bracket it from a subsample of every ``sub``-th point.

    With ``D`` the distance to all the points and ``D'`` to the subsample, ``D <= D'`` and
    ``D >= D' - h``, ``h`` the largest distance of a point to the subsample (the triangle
    inequality), so ``D' <= corridor`` is inside and ``D' - h > corridor`` outside
    (:func:`_coarse_masks`); only the band between needs the exact query (a 1e-9 m guard
    keeps rounding out of the brackets)."""
    points = grid.path
    coarse = cKDTree(np.vstack((points[::sub], points[-1:])))
    h = float(coarse.query(points)[0].max())
    inner, outer = _coarse_masks(
        coarse, grid.lo, grid.shape, cell, corridor - _GUARD, corridor + h + _GUARD
    )

    def exact() -> np.ndarray:
        out = inner.copy()
        band = np.argwhere(outer & ~inner)
        if len(band):
            centres = grid.lo + (band + 0.5) * cell
            d, _ = cKDTree(points).query(centres, distance_upper_bound=corridor + cell)
            out[band[:, 0], band[:, 1]] = d <= corridor
        return out

    return inner, outer, exact


def route_exists(
    path_points: np.ndarray,
    obstacles: Sequence[Obstacle],
    start: np.ndarray,
    radius: float,
    *,
    t: float = 0.0,
    cell: float = CELL,
    corridor: float = CORRIDOR,
) -> bool | None:
    """True if a disc of ``radius`` [m] can move from ``start`` (2,) [m] to the last of
    ``path_points`` (N, 2) [m] keeping its centre within ``corridor`` [m] of the path and clear
    of every obstacle at its pose at time ``t`` [s]; False if it certainly cannot; None when
    the grid of ``cell`` [m] cannot tell (see the module docstring).

    The corridor is bracketed first (:func:`_inside_corridor`): a conservative chain inside
    the inner corridor is a chain inside the corridor, and no optimistic chain inside the
    outer one means none inside it; only when neither settles it is the exact corridor
    computed. The answer is the same as with the exact corridor throughout (tested)."""
    grid = _grid(path_points, obstacles, start, radius, t, cell, corridor)
    inner, outer, exact = _inside_corridor(grid, corridor, cell)
    if grid.connected(inner, eight=False, conservative=True):
        return True
    if not grid.connected(outer, eight=True, conservative=False):
        return False
    return grid.answer(exact())


def route_exists_reference(
    path_points: np.ndarray,
    obstacles: Sequence[Obstacle],
    start: np.ndarray,
    radius: float,
    *,
    t: float = 0.0,
    cell: float = CELL,
    corridor: float = CORRIDOR,
) -> bool | None:
    """:func:`route_exists` with the exact corridor computed for every cell (the reference
    its brackets are tested against)."""
    grid = _grid(path_points, obstacles, start, radius, t, cell, corridor)
    to_path, _ = cKDTree(grid.path).query(grid.flat, distance_upper_bound=corridor + cell)
    return grid.answer((to_path <= corridor).reshape(grid.shape))


def scene_route(
    path: FunctionPath | PolylinePath,
    obstacles: Sequence[Obstacle],
    start_centre: np.ndarray,
    fmap: FootstepMap,
    *,
    corridor: float = CORRIDOR,
) -> tuple[bool | None, str]:
    """``(route_exists, route_check)`` for a run on ``path`` (the end: its last point): a
    static scene is checked as it is (``"static"``); a scene with movers as the snapshot of
    every obstacle at ``t = 0`` (``"t0_snapshot"``: the movers frozen where they start, a rough
    guide only); a closed path has no end (``None, "closed_path"``)."""
    if getattr(path, "closed", False):
        return None, "closed_path"
    check = "t0_snapshot" if any(o.moving for o in obstacles) else "static"
    points = path.sample(_PATH_SAMPLES)
    found = route_exists(points, obstacles, start_centre, half_width(fmap), corridor=corridor)
    return found, check
