"""The whole-body clearance of one pose of the biped: standing at a start (the start check of
``stepsafe play``, ``stepsafe scene check`` and the web app's edits on MuJoCo), or as it is now
(the web's check that an obstacle is not dropped onto it).

The standing pose is the one :meth:`robot.biped.Biped.reset` puts the default biped in (its
walking centre beside the start footstep, as :class:`app.runs.walkers.BipedWalker` does), so
the check sees exactly the robot a run would start with. Obstacles that cannot reach the pose
(the :func:`robot.clearance_bounds.ellipse_lower_bound` of the pose's centre beyond its reach)
are not measured, so most edits cost no MuJoCo model build.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import mujoco
import numpy as np

from controllers.navigation.footstep_map import Footstep
from controllers.navigation.obstacles import Obstacle
from robot.biped import Biped
from robot.clearance import WholeBodyClearance
from robot.clearance_bounds import ellipse_lower_bound, footprint_radius, geom_extents, prism_growth
from robot.clearance_model import PRISM_SIDES
from robot.mjcf import model_path


@functools.cache
def _biped() -> Biped:
    return Biped()


@functools.lru_cache(maxsize=64)
def standing_pose(x: float, y: float, heading: float, side: str) -> np.ndarray:
    """(nq,) joint positions (read-only) of the default biped standing at footstep
    ``(x [m], y [m], heading [rad], side)``."""
    b = _biped()
    c = b.footstep_map.centre(Footstep(x, y, heading, side))  # type: ignore[arg-type]
    b.reset(x=float(c[0]), y=float(c[1]), heading=heading)
    qpos = b.data.qpos.copy()
    qpos.flags.writeable = False
    return qpos


def _reach(qpos: np.ndarray) -> tuple[np.ndarray, float]:
    """``(centre, reach)``: the (2,) mean xy [m] of the robot's geoms at ``qpos`` and the
    radius [m] about it that holds every geom's footprint."""
    m = _biped().model
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    geoms = np.array([g for g in range(m.ngeom) if m.geom_bodyid[g] > 0])
    e, r = geom_extents(m, geoms)
    radius = footprint_radius(d.geom_xmat[geoms].reshape(-1, 3, 3), e, r)
    xy = d.geom_xpos[geoms, :2]
    centre = xy.mean(axis=0)
    return centre, float(np.max(np.linalg.norm(xy - centre, axis=1) + radius))


def pose_clearance(
    qpos: np.ndarray, obstacles: Sequence[Obstacle], t: float
) -> tuple[float, str, int]:
    """``(distance [m], part, obstacle index)`` of the closest robot geom and obstacle (at
    time ``t`` [s]) with the biped at ``qpos`` (nq,); negative: it overlaps. ``(inf, "", -1)``
    when no obstacle can reach the robot."""
    centre, reach = _reach(qpos)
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


def standing_clearance(
    start: Footstep, obstacles: Sequence[Obstacle], t: float = 0.0
) -> tuple[float, str, int]:
    """:func:`pose_clearance` of the default biped standing at ``start``, obstacles at ``t``
    [s] (a run starts at 0)."""
    qpos = standing_pose(float(start.x), float(start.y), float(start.heading), start.side)
    return pose_clearance(qpos, obstacles, t)
