"""Whole-body clearance on MuJoCo: every robot geom against every obstacle, at every physics tick.

Each elliptic obstacle becomes a convex mesh geom in the model (:func:`add_obstacles`): a
vertical prism whose cross-section is the regular ``PRISM_SIDES``-gon *circumscribed* about the
ellipse (the affine image of a regular polygon about the unit circle), so the mesh contains the
obstacle and overstates it by at most ``max(a, b) (1 / cos(pi / n) - 1)`` (1.2 mm per metre of
semi-axis at n = 64). It sits on a ``mocap`` body moved each tick to the obstacle's pose, with
``contype = conaffinity = 0``: the physics never sees it (``d.ncon`` unchanged), but
``mujoco.mj_geomDistance`` still gives the signed distance of any robot geom to it. That model
is the clearance's own copy of the robot's: the physics model never holds the obstacles (exact when
apart, the sign right but the depth approximate when overlapping; /work notes: 0.7 us a pair).

Broad phase (:class:`WholeBodyClearance`): the distance of a pair changes by at most the
relative speed of its two geoms times the time elapsed, so a pair measured ``d`` apart at
``t0`` is at least ``d - (v_robot + v_obstacle)(t - t0)`` apart at ``t``; a pair is measured
again only once that bound could beat the swing's smallest distance so far (a heap of due
times), and far pairs are asked with a bounded ``distmax`` (the minimum + ``_SLACK``). The
swing minimum is therefore the same as measuring every pair at every tick, as long as no robot
point moves faster than ``ROBOT_SPEED`` (checked in the tests on the shipped gait).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence

import mujoco
import numpy as np

from controllers.navigation.footprint import obstacle_speed
from controllers.navigation.obstacles import ConstantVelocity, Obstacle, Waypoints

PRISM_SIDES = 64
"""polygon sides of an obstacle's cross-section"""
PRISM_HEIGHT = (-0.05, 2.5)
"""bottom and top of an obstacle's prism [m] (the robot is ~1.4 m tall)"""
ROBOT_SPEED = 4.0
"""bound on the speed of any point of any robot geom [m/s]: twice the largest seen walking with
random turns and in-place steps (2.0 m/s, centre speed + bounding radius x turn rate)"""
_FAR = 2.0  # [m] distmax of a first measurement: farther pairs are recorded as this far
_SLACK = 1.0  # [m] later measurements look this far beyond the minimum (~125 ticks' wait)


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
        body.quat = _yaw_quat(o.ellipse.yaw)
        geom = body.add_geom()
        geom.name = obstacle_name(i)
        geom.type = mujoco.mjtGeom.mjGEOM_MESH
        geom.meshname = mesh.name
        geom.contype = 0
        geom.conaffinity = 0
        geom.density = 0.0  # massless: a whole-model centre of mass must not see it
        geom.group = 5  # hidden in the default viewer groups
        geom.rgba = [0.8, 0.3, 0.2, 0.0]


def _yaw_quat(yaw: float) -> list[float]:
    return [math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)]


class WholeBodyClearance:
    """The smallest signed distance of any robot geom to any obstacle over a swing, and which
    body part and obstacle set it.

    It keeps its own copy of the robot model with the obstacles added (:func:`add_obstacles`),
    so the physics model is untouched (bit-identical walks) and the obstacles can be replaced
    (:meth:`set_obstacles`); each measurement copies the robot's ``qpos`` into it and runs
    ``mj_kinematics``.

    Args:
        mjcf: path of the robot's MJCF.
        obstacles: the obstacles.
        robot_root: the robot's root body; every geom below it is measured.
    """

    def __init__(
        self, mjcf: str, obstacles: Sequence[Obstacle], robot_root: str = "pelvis"
    ) -> None:
        self._mjcf, self._root = mjcf, robot_root
        self.calls = 0
        """mj_geomDistance calls so far (the broad phase's effect)"""
        self.set_obstacles(obstacles)

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        """Measure against these obstacles from now on and restart the swing. New shapes (or
        a new count) rebuild the measuring model (~15 ms); obstacles of the same shapes, as a
        drag or a new velocity in the web app leaves them, only move its mocap bodies."""
        obstacles = tuple(obstacles)
        shapes = tuple(o.ellipse.semi_axes for o in obstacles)
        if shapes != getattr(self, "_shapes", None):
            self._build(obstacles)  # placed where they are by the compiled model
            self._shapes = shapes
        else:
            for i, o in enumerate(obstacles):
                self.data.mocap_pos[self._mocap[i]] = (*o.ellipse.center, 0.0)
                self.data.mocap_quat[self._mocap[i]] = _yaw_quat(o.ellipse.yaw)
        self.obstacles = obstacles
        self._linear = [
            (int(self._mocap[i]), (*o.ellipse.center, *o.motion.velocity))
            for i, o in enumerate(self.obstacles)
            if isinstance(o.motion, ConstantVelocity)
        ]
        self._waypoints = [
            i for i, o in enumerate(self.obstacles) if isinstance(o.motion, Waypoints)
        ]
        self._pair_speed = [ROBOT_SPEED + obstacle_speed(o) for o in self.obstacles]
        self._pending: list[tuple[int, int, float]] = []
        self.start_swing()

    def _build(self, obstacles: tuple[Obstacle, ...]) -> None:
        """The measuring model: the robot's, with ``obstacles``' prisms on mocap bodies."""
        spec = mujoco.MjSpec.from_file(self._mjcf)
        add_obstacles(spec, obstacles)
        self.model = model = spec.compile()
        self.data = mujoco.MjData(model)
        root = model.body(self._root).id
        below = [b for b in range(model.nbody) if _descends(model, b, root)]
        self.robot_geoms = np.array(
            [g for g in range(model.ngeom) if model.geom_bodyid[g] in below], dtype=int
        )
        self.parts = [model.body(int(model.geom_bodyid[g])).name for g in self.robot_geoms]
        self.obstacle_geoms = np.array(
            [model.geom(obstacle_name(i)).id for i in range(len(obstacles))], dtype=int
        )
        self._mocap = np.array(
            [model.body_mocapid[model.body(obstacle_name(i)).id] for i in range(len(obstacles))],
            dtype=int,
        )
        self._robot_ids = [int(g) for g in self.robot_geoms]
        self._obstacle_ids = [int(g) for g in self.obstacle_geoms]
        self._fromto = np.zeros(6)

    def motion_bound(self, dt: float) -> float:
        """Bound [m] on how far any robot point moves in ``dt`` [s] (``ROBOT_SPEED dt``): with
        a measurement at every physics tick, what a penetration could hide between two."""
        return ROBOT_SPEED * dt

    def start_swing(self) -> None:
        """Forget the swing's minimum (the next tick measures every pair)."""
        self.clearance = math.inf
        self.part = ""
        self.obstacle = -1
        self._due: list[tuple[float, int, int]] = []  # (time [s], robot geom, obstacle) heap
        self._fresh = True
        self._synced = math.nan  # a reset may bring the same time back

    def _sync(self, qpos: np.ndarray, t: float, *, force: bool = False) -> None:
        """The robot at ``qpos`` and the obstacles at time ``t`` [s] in the measuring model
        (once per time: a tick's measurements share it)."""
        if t == self._synced and not force:
            return
        d = self.data
        for j, (x, y, vx, vy) in self._linear:
            pos = d.mocap_pos[j]
            pos[0], pos[1] = x + vx * t, y + vy * t
        for i in self._waypoints:
            d.mocap_pos[self._mocap[i], :2] = self.obstacles[i].center_at(t)
        d.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, d)
        self._synced = t

    def observe(self, qpos: np.ndarray, t: float) -> None:
        """Measure, with the robot at ``qpos`` (its physics model's, time ``t`` [s]), every pair
        that could beat the swing's minimum; update it.

        Each pair waits in a heap until the earliest time its bound
        ``d - speed (t - t_measured)`` can reach the minimum as it was when measured; the
        minimum only falls within a swing, so waiting less than needed is all that can happen.
        Most ticks measure only the pair that set the minimum.
        """
        due = self._due
        if self._fresh:
            self._fresh = False
            if not len(self.obstacles):
                return
            self._sync(qpos, t)
            for g in range(len(self.robot_geoms)):
                for o in range(len(self.obstacles)):
                    self._measure(t, g, o, _FAR)
            for g, o, d in self._pending:
                heapq.heappush(due, (t + (d - self.clearance) / self._pair_speed[o], g, o))
            self._pending.clear()
            return
        while due and due[0][0] <= t:
            _, g, o = heapq.heappop(due)
            self._sync(qpos, t)
            self._measure(t, g, o, self.clearance + _SLACK)
        for g, o, d in self._pending:
            heapq.heappush(due, (t + (d - self.clearance) / self._pair_speed[o], g, o))
        self._pending.clear()

    def _measure(self, t: float, g: int, o: int, cap: float) -> None:
        d = mujoco.mj_geomDistance(
            self.model, self.data, self._obstacle_ids[o], self._robot_ids[g], cap, self._fromto
        )
        self.calls += 1
        if d < self.clearance:
            self.clearance, self.part, self.obstacle = d, self.parts[g], o
        self._pending.append((g, o, d))

    def measure_all(self, qpos: np.ndarray, t: float) -> tuple[float, str, int]:
        """``(distance, part, obstacle)`` of the closest pair with the robot at ``qpos`` and the
        obstacles at ``t`` [s], every pair measured (the broad phase's reference; the start
        check)."""
        self._sync(qpos, t, force=True)
        model, data = self.model, self.data
        best = (math.inf, "", -1)
        for o in range(len(self.obstacles)):
            for g in range(len(self.robot_geoms)):
                d = mujoco.mj_geomDistance(
                    model,
                    data,
                    int(self.obstacle_geoms[o]),
                    int(self.robot_geoms[g]),
                    _FAR,
                    self._fromto,
                )
                if d < best[0]:
                    best = (float(d), self.parts[g], o)
        return best


def _descends(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(model.body_parentid[body])
    return False
