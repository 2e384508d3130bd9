"""Certified lower bounds of robot-geom-to-obstacle distances, for many pairs in one numpy pass.

The broad phase of :class:`robot.clearance.WholeBodyClearance`. Every bound here is a true lower
bound of what ``mujoco.mj_geomDistance`` returns for the pair (tested against it), so a pair
whose bound is at or above a threshold needs no exact call.

* **Footprint disc** of a robot geom: its horizontal shadow lies in the disc of radius
  ``sum_i e_i |R_i,xy| + r`` about its centre ``c``, with the geom's axes ``R_i`` (columns of
  ``geom_xmat``), half-extents ``e`` and a rounding radius ``r`` (sphere: ``e = 0``; capsule
  and cylinder: ``e = (0, 0, half length)``; box and ellipsoid: ``e = size``; anything else:
  its bounding sphere): the support ``sum_i e_i |n . R_i| + r`` bounds the geom's in any
  horizontal direction ``n``.
* **Grown ellipse**: the obstacle's prism (the circumscribed polygon of
  :func:`robot.clearance.prism_vertices`) lies inside its ellipse grown by ``1 / cos(pi / n)``.
  The signed distance of a point to an ellipse with semi-axes ``a >= b`` is at least
  ``|p - centre| - a`` (the ellipse lies in that circle) and, outside it, at least
  ``b (rho - 1)`` with ``rho`` the point's ellipse "radius" (the map onto the unit circle is
  ``1 / b``-Lipschitz); inside, at least ``-b``.
* A 3-D distance is never below the distance of the horizontal shadows, so the pair's
  distance is at least the disc centre's bound minus the disc radius.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np


def geom_extents(model: mujoco.MjModel, geoms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(e, r)``: (G, 3) half-extents [m] along each geom's axes and (G,) rounding radii [m]
    of the robot ``geoms`` (G,) (see the module docstring)."""
    e = np.zeros((len(geoms), 3))
    r = np.zeros(len(geoms))
    t = mujoco.mjtGeom
    for i, g in enumerate(geoms):
        kind, size = int(model.geom_type[g]), model.geom_size[g]
        if kind == t.mjGEOM_SPHERE:
            r[i] = size[0]
        elif kind in (t.mjGEOM_CAPSULE, t.mjGEOM_CYLINDER):
            e[i, 2], r[i] = size[1], size[0]
        elif kind in (t.mjGEOM_BOX, t.mjGEOM_ELLIPSOID):
            e[i] = size
        else:
            r[i] = model.geom_rbound[g]
    return e, r


def footprint_radius(axes: np.ndarray, e: np.ndarray, r: np.ndarray) -> np.ndarray:
    """(G,) radius [m] of a disc about each geom centre containing its horizontal shadow, for
    ``axes`` (G, 3, 3) (``geom_xmat`` reshaped: columns are the geom's axes) and the
    :func:`geom_extents` ``e``, ``r``."""
    horizontal = np.sqrt(axes[:, 0, :] ** 2 + axes[:, 1, :] ** 2)  # (G, 3) |R_i,xy|
    return (horizontal * e).sum(axis=1) + r


def ellipse_lower_bound(
    points: np.ndarray, centers: np.ndarray, semi_axes: np.ndarray, yaw: np.ndarray
) -> np.ndarray:
    """(P,) lower bound [m] of the signed distance of points (P, 2) to ellipses given per pair:
    centres (P, 2), semi-axes (P, 2) [m], yaws (P,) [rad] (see the module docstring)."""
    dx = points - centers
    c, s = np.cos(yaw), np.sin(yaw)
    u = dx[:, 0] * c + dx[:, 1] * s
    v = dx[:, 1] * c - dx[:, 0] * s
    a, b = semi_axes[:, 0], semi_axes[:, 1]
    big, small = np.maximum(a, b), np.minimum(a, b)
    rho = np.sqrt((u / a) ** 2 + (v / b) ** 2)
    scaled = np.where(rho >= 1.0, small * (rho - 1.0), -small)
    return np.maximum(np.sqrt(u * u + v * v) - big, scaled)


def prism_growth(sides: int) -> float:
    """How much larger than the ellipse the circumscribed ``sides``-gon reaches (a factor)."""
    return 1.0 / math.cos(math.pi / sides)


def dominated_geoms(model: mujoco.MjModel, geoms: np.ndarray, samples: int = 12) -> list[int]:
    """Indices into ``geoms`` (G,) of the spheres that lie inside another of ``geoms`` in every
    pose: their distance to a convex obstacle is never below that geom's, so the minimum never
    needs them (the biped's joint spheres sit on the thigh's and shank's capsule ends; its two
    waist spheres coincide and the first is kept).

    The sphere's centre must be fixed in the other geom's frame: checked on ``samples`` random
    poses (joints uniform in their ranges; a kinematic relation is either constant to 1e-16 or
    varies by centimetres), then the containment itself.
    """
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    pos, rot = [], []
    for _ in range(samples):
        for j in range(model.njnt):
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
                lo, hi = model.jnt_range[j] if model.jnt_limited[j] else (-math.pi, math.pi)
                data.qpos[model.jnt_qposadr[j]] = rng.uniform(lo, hi)
        mujoco.mj_kinematics(model, data)
        pos.append(data.geom_xpos[geoms].copy())
        rot.append(data.geom_xmat[geoms].reshape(-1, 3, 3).copy())
    pos, rot = np.array(pos), np.array(rot)  # (S, G, 3), (S, G, 3, 3)
    out = []
    for a, ga in enumerate(geoms):
        if model.geom_type[ga] != mujoco.mjtGeom.mjGEOM_SPHERE:
            continue
        ra = model.geom_size[ga][0]
        for b, gb in enumerate(geoms):
            if b == a:
                continue
            local = np.einsum("sji,sj->si", rot[:, b], pos[:, a] - pos[:, b])  # (S, 3)
            if np.ptp(local, axis=0).max() > 1e-9:
                continue
            x, kind, size = local[0], model.geom_type[gb], model.geom_size[gb]
            if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
                same = np.linalg.norm(x) < 1e-12 and size[0] == ra
                inside = (same and b < a) or (not same and np.linalg.norm(x) + ra <= size[0])
            elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
                axial = max(abs(x[2]) - size[1], 0.0)
                inside = math.hypot(x[0], x[1], axial) + ra <= size[0]
            elif kind == mujoco.mjtGeom.mjGEOM_BOX:
                inside = bool(np.all(np.abs(x) + ra <= size))
            else:
                inside = False
            if inside:
                out.append(a)
                break
    return out
