"""Does a route for the robot exist from its start to the path's end? (independent of the planner)

The report's "success where a route exists" needs to know which static scenes are solvable at
all. This module answers it with a grid search over free space, using nothing of the planner:
only the obstacles' signed distance (:func:`controllers.navigation.distance.signed_distance`,
tested against brute force in ``tests/test_distance.py``) and the path's geometry.

**Robot model.** The robot is a disc of radius ``r = step_width / 2 + sole width / 2 + map
error`` [m] about its walking centre (:func:`half_width`; the shipped biped on the kinematic map:
0.10 + 0.065 + 0 = 0.165 m). Across its direction of travel the disc is exactly as wide as the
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
from collections.abc import Sequence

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
    the grid of ``cell`` [m] cannot tell (see the module docstring)."""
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
    to_path, _ = cKDTree(path_points).query(flat, distance_upper_bound=corridor + cell)
    inside = (to_path <= corridor).reshape(shape)
    delta = cell / math.sqrt(2.0)
    # Signed distance to the nearest obstacle, computed only where it can matter: a cell
    # farther than max(a, b) + radius + delta from an ellipse's centre is clear of it in both
    # grids, so it keeps +inf there (a tenth of the work on a sweep's scenes).
    d = np.full(len(flat), np.inf)
    for o in obstacles:
        e = o.ellipse_at(t)
        reach = max(e.semi_axes) + radius + delta + cell
        near = np.flatnonzero(np.hypot(*(flat - e.center).T) <= reach)
        if len(near):
            here = signed_distance(flat[near], np.array(e.center), np.array(e.semi_axes), e.yaw)
            d[near] = np.minimum(d[near], here)
    d = d.reshape(shape)

    def index(p: np.ndarray) -> tuple[int, int]:
        i, j = np.floor((p - lo) / cell).astype(int)
        return int(i), int(j)

    a, b = index(start), index(goal)
    # The robot stands at the start and the end is where it must get to: both count as inside
    # the corridor even if the start is off the path.
    inside[a] = inside[b] = True
    if _connected(inside & (d > radius + delta), a, b, eight=False):
        return True
    if not _connected(inside & (d > radius - delta), a, b, eight=True):
        return False
    return None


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
