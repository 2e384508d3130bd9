"""The biped standing at a start, and its whole-body clearance there: the start check of
``stepsafe play``, ``stepsafe scene check`` and the web app's edits on MuJoCo.

The pose is the one :meth:`robot.biped.Biped.reset` puts the default biped in (its walking
centre beside the start footstep, as :class:`app.runs.walkers.BipedWalker` does), so the check
sees exactly the robot a run would start with. Obstacles that cannot reach it (the lower bound
of :func:`robot.clearance_bounds.ellipse_lower_bound` from the pose's centre beyond the pose's
reach) are not measured, so most edits cost no MuJoCo model build.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

from controllers.navigation.footstep_map import Footstep
from controllers.navigation.obstacles import Obstacle
from robot.biped import Biped
from robot.clearance import PRISM_SIDES, WholeBodyClearance
from robot.clearance_bounds import ellipse_lower_bound, footprint_radius, geom_extents, prism_growth
from robot.mjcf import model_path


@functools.cache
def _biped() -> Biped:
    return Biped()


@functools.lru_cache(maxsize=64)
def standing_pose(
    x: float, y: float, heading: float, side: str
) -> tuple[np.ndarray, np.ndarray, float]:
    """``(qpos, centre, reach)`` of the default biped standing at footstep ``(x, y, heading,
    side)``: its (nq,) joint positions (read-only), the (2,) xy [m] it is measured around and
    the radius [m] about it that holds every robot geom's footprint."""
    b = _biped()
    c = b.footstep_map.centre(Footstep(x, y, heading, side))  # type: ignore[arg-type]
    b.reset(x=float(c[0]), y=float(c[1]), heading=heading)
    m, d = b.model, b.data
    geoms = np.array([g for g in range(m.ngeom) if m.geom_bodyid[g] > 0])
    e, r = geom_extents(m, geoms)
    radius = footprint_radius(d.geom_xmat[geoms].reshape(-1, 3, 3), e, r)
    reach = float(np.max(np.linalg.norm(d.geom_xpos[geoms, :2] - c, axis=1) + radius))
    qpos = d.qpos.copy()
    qpos.flags.writeable = False
    return qpos, np.asarray(c, dtype=float), reach


def standing_clearance(
    start: Footstep, obstacles: Sequence[Obstacle], t: float = 0.0
) -> tuple[float, str, int]:
    """``(distance [m], part, obstacle index)`` of the closest robot geom and obstacle (at
    time ``t`` [s]) with the default biped standing at ``start``; negative: it starts inside.
    ``(inf, "", -1)`` when no obstacle can reach the standing robot."""
    qpos, centre, reach = standing_pose(
        float(start.x), float(start.y), float(start.heading), start.side
    )
    grow = prism_growth(PRISM_SIDES)
    near = []
    for i, o in enumerate(obstacles):
        e = o.ellipse
        bound = ellipse_lower_bound(
            centre[None], o.center_at(t)[None], grow * np.array([e.semi_axes]), np.array([e.yaw])
        )[0]
        if bound < reach:
            near.append(i)
    if not near:
        return math.inf, "", -1
    body = WholeBodyClearance(model_path(), [obstacles[i] for i in near])
    distance, part, k = body.measure_all(qpos, t)
    return distance, part, near[k] if k >= 0 else -1
