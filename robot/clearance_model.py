"""The obstacles inside a MuJoCo model, for whole-body distances (:mod:`robot.clearance`).

Each elliptic obstacle becomes a convex mesh geom (:func:`add_obstacles`): a vertical prism
whose cross-section is the regular ``PRISM_SIDES``-gon *circumscribed* about the ellipse (the
affine image of a regular polygon about the unit circle), so the mesh contains the obstacle and
overstates it by at most ``max(a, b) (1 / cos(pi / n) - 1)`` (1.2 mm per metre of semi-axis at
n = 64). It sits on a ``mocap`` body moved to the obstacle's pose, with ``contype = conaffinity
= 0``: the physics never sees it (``d.ncon`` unchanged), but ``mujoco.mj_geomDistance`` still
gives the signed distance of any robot geom to it (exact when apart, the sign right but the
depth approximate when overlapping; /work notes).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import mujoco
import numpy as np

from controllers.navigation.obstacles import Obstacle
from robot.clearance_bounds import dominated_geoms

PRISM_SIDES = 64
"""polygon sides of an obstacle's cross-section"""
PRISM_HEIGHT = (-0.05, 2.5)
"""bottom and top of an obstacle's prism [m] (the robot is ~1.4 m tall)"""


def obstacle_name(i: int) -> str:
    """Name of obstacle ``i``'s mocap body and geom in the model."""
    return f"obstacle_{i}"


def prism_vertices(semi_axes: tuple[float, float], n: int = PRISM_SIDES) -> np.ndarray:
    """(2n, 3) vertices [m] of the prism about an ellipse centred at the origin, along x."""
    a, b = semi_axes
    th = (np.arange(n) + 0.5) * (2.0 * math.pi / n)
    grow = 1.0 / math.cos(math.pi / n)  # from the inscribed to the circumscribed polygon
    ring = np.column_stack((a * grow * np.cos(th), b * grow * np.sin(th)))
    lo, hi = PRISM_HEIGHT
    return np.vstack(
        (np.column_stack((ring, np.full(n, lo))), np.column_stack((ring, np.full(n, hi))))
    )


def add_obstacles(spec: mujoco.MjSpec, obstacles: Sequence[Obstacle]) -> None:
    """Add every obstacle to ``spec`` as an invisible, non-colliding mesh prism on a mocap body
    (names from :func:`obstacle_name`); the physics of the compiled model is unchanged."""
    for i, o in enumerate(obstacles):
        mesh = spec.add_mesh()
        mesh.name = f"{obstacle_name(i)}_prism"
        mesh.uservert = prism_vertices(o.ellipse.semi_axes).ravel().tolist()
        body = spec.worldbody.add_body()
        body.name = obstacle_name(i)
        body.mocap = True
        body.pos = [*o.ellipse.center, 0.0]
        body.quat = yaw_quat(o.ellipse.yaw)
        geom = body.add_geom()
        geom.name = obstacle_name(i)
        geom.type = mujoco.mjtGeom.mjGEOM_MESH
        geom.meshname = mesh.name
        geom.contype = 0
        geom.conaffinity = 0
        geom.density = 0.0  # massless: a whole-model centre of mass must not see it
        geom.group = 5  # hidden in the default viewer groups
        geom.rgba = [0.8, 0.3, 0.2, 0.0]


def yaw_quat(yaw: float) -> list[float]:
    """MuJoCo quaternion (w, x, y, z) of a rotation by ``yaw`` [rad] about z."""
    return [math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)]


def robot_geoms(model: mujoco.MjModel, root: str) -> np.ndarray:
    """(G,) ids of the geoms of body ``root`` and the bodies below it."""
    r = model.body(root).id
    below = [b for b in range(model.nbody) if _descends(model, b, r)]
    return np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] in below], dtype=int)


@functools.lru_cache(maxsize=8)
def dominated(mjcf: str, root: str) -> frozenset[int]:
    """:func:`robot.clearance_bounds.dominated_geoms` of the robot of ``mjcf`` alone, as
    indices into its :func:`robot_geoms` (once per model)."""
    model = mujoco.MjModel.from_xml_path(mjcf)
    return frozenset(dominated_geoms(model, robot_geoms(model, root)))


def _descends(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(model.body_parentid[body])
    return False
