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

Broad phase (:class:`WholeBodyClearance`): a pair's distance changes by at most the relative
speed of its two geoms times the time elapsed, so a pair known to be at least ``L`` apart at
``t0`` is at least ``L - (v_robot + v_obstacle)(t - t0)`` apart at ``t``; it is measured again
only once that could fall below the swing's minimum (or ``CUTOFF``, above which the clearance
is only a bound), and the joint spheres that lie inside another geom in every pose are never
measured. The swing minimum is therefore the same as measuring every pair at every tick while
it is below ``CUTOFF``, as long as no robot point moves faster than ``ROBOT_SPEED`` (checked in
the tests on the shipped gait).

Cost: ``stepsafe bench robot`` (README, Robot); an exact distance costs about an
``mj_kinematics``, so what the broad phase saves is calls.
"""

from __future__ import annotations

import functools
import heapq
import math
from collections.abc import Sequence

import mujoco
import numpy as np

from controllers.errors import check
from controllers.navigation.footprint import obstacle_speed
from controllers.navigation.obstacles import ConstantVelocity, Obstacle, Waypoints
from robot.clearance_bounds import (
    dominated_geoms,
    ellipse_lower_bound,
    footprint_radius,
    geom_extents,
    prism_growth,
)

PRISM_SIDES = 64
"""polygon sides of an obstacle's cross-section"""
PRISM_HEIGHT = (-0.05, 2.5)
"""bottom and top of an obstacle's prism [m] (the robot is ~1.4 m tall)"""
ROBOT_SPEED = 4.0
"""bound on the speed of any point of any robot geom [m/s]: twice the largest seen walking with
random turns and in-place steps (2.0 m/s, centre speed + bounding radius x turn rate)"""
CUTOFF = 0.3
"""[m] the clearance is exact below this; above it, a lower bound (at least this)"""
BULK = 40
"""due pairs from which one numpy bound pass is cheaper than their exact distances"""
_CAP = 2.0  # [m] exact distances are asked up to this (farther: a bound; wait >= 0.4 s)
_FAR = 2.0  # [m] distmax of measure_all: farther pairs are reported as this far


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
    (:meth:`set_obstacles`); a measurement copies the robot's ``qpos`` into it and runs
    ``mj_kinematics``.

    **What it reports.** With ``m`` the swing's true whole-body minimum over the observed
    ticks: if ``m < CUTOFF`` [m], :attr:`clearance` is ``m`` (``tolerance = 0``: exactly what
    measuring every pair at every tick gives; else at most ``tolerance`` above it, never
    above 0 when ``m >= 0``, and exact once below 0); if ``m >= CUTOFF``, it is a certified
    lower bound of ``m``, at least ``CUTOFF``. A negative distance is always found: no pair is
    skipped unless its bound proves it non-negative.

    **How (broad phase).** Each of the ``G x O`` pairs holds a certified lower bound ``L`` of
    its distance taken at time ``t0``; it stays a bound as ``L - s (t - t0)`` with ``s`` the
    pair's speed bound (``ROBOT_SPEED`` plus the obstacle's), so the pair waits in a heap until
    that could fall below the threshold ``min(CUTOFF, m - tolerance)`` (0 at least while
    ``m >= 0``). Due pairs are refreshed, when ``BULK`` or more are due at once (a swing's
    start), by one numpy pass of :mod:`robot.clearance_bounds` (each geom's footprint disc
    against the grown ellipse); the pairs still below the threshold get an exact
    ``mj_geomDistance`` with ``distmax = _CAP``. Bounds outlive a swing (they bound
    distances, not minima); a jump back in time or :meth:`forget` drops them. Valid as long as
    no robot point moves faster than ``ROBOT_SPEED`` (checked in the tests).

    Args:
        mjcf: path of the robot's MJCF.
        obstacles: the obstacles.
        robot_root: the robot's root body; every geom below it is measured.
        tolerance: how far above the swing minimum the report may be [m] (0: exact; ``inf``:
            only collisions are exact, the cheapest that still finds every negative distance).
    """

    def __init__(
        self,
        mjcf: str,
        obstacles: Sequence[Obstacle],
        robot_root: str = "pelvis",
        *,
        tolerance: float = 0.0,
    ) -> None:
        check(tolerance >= 0.0, "WholeBodyClearance.tolerance", tolerance, "must be >= 0 [m]")
        self._mjcf, self._root = mjcf, robot_root
        self.tolerance = float(tolerance)
        self.calls = 0
        """mj_geomDistance calls so far (the broad phase's effect)"""
        self.bulk_passes = 0
        """numpy bound passes so far"""
        self.set_obstacles(obstacles)

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        """Measure against these obstacles from now on and restart the swing. New shapes (or
        a new count) rebuild the measuring model (a few ms); obstacles of the same shapes, as a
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
        n_o = len(self.obstacles)
        n_pairs = len(self.measured_geoms) * n_o
        self._linear = [
            (self._mocap[i], *o.ellipse.center, *o.motion.velocity)
            for i, o in enumerate(self.obstacles)
            if isinstance(o.motion, ConstantVelocity)
        ]
        self._extent, self._round = geom_extents(self.model, self.measured_geoms)
        grow = prism_growth(PRISM_SIDES)
        self._center0 = np.array([o.ellipse.center for o in self.obstacles]).reshape(n_o, 2)
        self._velocity = np.array(
            [
                o.motion.velocity if isinstance(o.motion, ConstantVelocity) else (0.0, 0.0)
                for o in self.obstacles
            ]
        ).reshape(n_o, 2)
        self._waypoints = [
            i for i, o in enumerate(self.obstacles) if isinstance(o.motion, Waypoints)
        ]
        self._semi = grow * np.array([o.ellipse.semi_axes for o in self.obstacles]).reshape(n_o, 2)
        self._yaw = np.array([o.ellipse.yaw for o in self.obstacles])
        speed = [ROBOT_SPEED + obstacle_speed(o) for o in self.obstacles]
        self._speed = [speed[p % n_o] for p in range(n_pairs)] if n_o else []
        self._slowest = min(speed, default=ROBOT_SPEED)
        self.forget()

    def forget(self) -> None:
        """Drop every pair's bound (the robot moved discontinuously: a reset) and restart the
        swing."""
        n_pairs = len(self._speed)
        self._bound = [-math.inf] * n_pairs  # certified lower bound of each pair [m]
        self._bound_time = [0.0] * n_pairs  # when it was taken [s]
        self._last = -math.inf  # time of the last observed tick [s]
        self._synced = math.nan
        self.start_swing()

    def _build(self, obstacles: tuple[Obstacle, ...]) -> None:
        """The measuring model: the robot's, with ``obstacles``' prisms on mocap bodies, and
        the pair tables of the broad phase."""
        spec = mujoco.MjSpec.from_file(self._mjcf)
        add_obstacles(spec, obstacles)
        self.model = model = spec.compile()
        self.data = mujoco.MjData(model)
        self.robot_geoms = _robot_geoms(model, self._root)
        self.parts = [model.body(int(model.geom_bodyid[g])).name for g in self.robot_geoms]
        self.obstacle_geoms = np.array(
            [model.geom(obstacle_name(i)).id for i in range(len(obstacles))], dtype=int
        )
        self._mocap = [
            int(model.body_mocapid[model.body(obstacle_name(i)).id]) for i in range(len(obstacles))
        ]
        skip = _dominated(self._mjcf, self._root)  # the robot's geoms come first: same ids
        keep = [i for i in range(len(self.robot_geoms)) if i not in skip]
        self.measured_geoms = self.robot_geoms[keep]
        """the robot geoms the broad phase measures (not inside another one in every pose)"""
        self._measured_parts = [self.parts[i] for i in keep]
        self._obstacle_ids = [int(g) for g in self.obstacle_geoms]
        n_o = len(obstacles)
        self._n_obstacles = n_o
        n_pairs = len(self.measured_geoms) * n_o
        self._pair_ids = [
            (self._obstacle_ids[p % n_o], int(self.measured_geoms[p // n_o]))
            for p in range(n_pairs)
        ]

    def motion_bound(self, dt: float) -> float:
        """Bound [m] on how far any robot point moves in ``dt`` [s] (``ROBOT_SPEED dt``): with
        a measurement at every physics tick, what a penetration could hide between two."""
        return ROBOT_SPEED * dt

    def start_swing(self) -> None:
        """Forget the swing's minimum (the pairs' bounds stay: they bound distances)."""
        self._min = math.inf  # the smallest exact distance measured this swing [m]
        self._min_pair = -1
        self._floor = math.inf  # the smallest bound of a skipped tick this swing [m]
        self._floor_pair = -1
        self._start = self._last  # skipped ticks before this belong to the last swing
        tau = self._threshold()
        bound, when, speed = self._bound, self._bound_time, self._speed
        self._due = [(when[p] + (bound[p] - tau) / speed[p], p) for p in range(len(bound))]
        heapq.heapify(self._due)

    def _threshold(self) -> float:
        """A pair whose bound is at least this needs no exact distance [m]."""
        m = self._min
        return min(CUTOFF, max(m - self.tolerance, min(m, 0.0)))

    @property
    def clearance(self) -> float:
        """The swing's whole-body minimum [m] (see the class docstring; inf before any)."""
        return self._report()[0]

    @property
    def part(self) -> str:
        """The body part that set :attr:`clearance` ("" before any)."""
        p = self._report()[1]
        return self._measured_parts[p // self._n_obstacles] if p >= 0 else ""

    @property
    def obstacle(self) -> int:
        """The obstacle that set :attr:`clearance` (-1 before any)."""
        p = self._report()[1]
        return p % self._n_obstacles if p >= 0 else -1

    def _report(self) -> tuple[float, int]:
        """``(value, pair)``: the exact minimum when below ``CUTOFF``, else the smallest bound
        of any skipped tick (at least ``CUTOFF``; a pending pair's bound at the last tick is
        ``tau + s (due - last)``, bounded below with the heap's first due time)."""
        best = (self._min, self._min_pair)
        if best[0] < CUTOFF:
            return best
        if self._floor < best[0]:
            best = (self._floor, self._floor_pair)
        due, last = self._due, self._last
        if due and last > self._start:
            v = self._threshold() + self._slowest * (due[0][0] - last)
            if v < best[0]:
                best = (v, due[0][1])
        return best

    def _sync(self, qpos: np.ndarray, t: float, *, force: bool = False) -> None:
        """The robot at ``qpos`` and the obstacles at time ``t`` [s] in the measuring model
        (once per time: a tick's measurements share it)."""
        if t == self._synced and not force:
            return
        d = self.data
        mocap = d.mocap_pos
        for j, x, y, vx, vy in self._linear:
            mocap[j, 0], mocap[j, 1] = x + vx * t, y + vy * t
        for i in self._waypoints:  # static ones stay where add_obstacles put them
            mocap[self._mocap[i], :2] = self.obstacles[i].center_at(t)
        d.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, d)
        self._synced = t

    def _centers(self, t: float) -> np.ndarray:
        """(O, 2) obstacle centres [m] at time ``t`` [s]."""
        c = self._center0 + self._velocity * t
        for i in self._waypoints:
            c[i] = self.obstacles[i].center_at(t)
        return c

    def observe(self, qpos: np.ndarray, t: float) -> None:
        """Account for the robot at ``qpos`` (its physics model's, time ``t`` [s]): measure
        the pairs whose bound could now fall below the threshold; most ticks measure none."""
        due = self._due
        if t < self._last:  # a reset brought time back: the bounds describe another walk
            self.forget()
            due = self._due
        if due and due[0][0] <= t:
            self._refresh(qpos, t)
        self._last = t

    def _refresh(self, qpos: np.ndarray, t: float) -> None:
        """Pop the due pairs; a numpy bound pass when many are due; exact distances for the
        rest (the hot loop: kept flat)."""
        due, bound, when, speed = self._due, self._bound, self._bound_time, self._speed
        self._sync(qpos, t)
        pairs = []
        while due and due[0][0] <= t:
            pairs.append(heapq.heappop(due)[1])
        low, low_pair, tol = self._min, self._min_pair, self.tolerance
        if low >= CUTOFF:  # the report may become a bound: note the skipped ticks' lowest
            self._note_skipped(pairs)
        if len(pairs) >= BULK:
            pairs = self._bulk(pairs, t, min(CUTOFF, max(low - tol, min(low, 0.0))))
        distance, model, data, ids = mujoco.mj_geomDistance, self.model, self.data, self._pair_ids
        for p in pairs:
            obstacle, geom = ids[p]
            d = distance(model, data, obstacle, geom, _CAP, None)
            if d < low:
                low, low_pair = d, p
            bound[p] = d if d < _CAP else _CAP  # farther: a bound only
            when[p] = t
        self.calls += len(pairs)
        self._min, self._min_pair = low, low_pair
        tau = min(CUTOFF, max(low - tol, min(low, 0.0)))  # self._threshold(), inlined
        for p in pairs:
            heapq.heappush(due, (t + (bound[p] - tau) / speed[p], p))

    def _note_skipped(self, pairs: list[int]) -> None:
        """Lower :attr:`_floor` to the bound the ``pairs`` had at the last observed tick (their
        last skipped tick, if it was this swing's)."""
        prev = self._last
        if prev <= self._start:
            return
        bound, when, speed = self._bound, self._bound_time, self._speed
        for p in pairs:
            if prev > when[p]:
                v = bound[p] - speed[p] * (prev - when[p])
                if v < self._floor:
                    self._floor, self._floor_pair = v, p

    def _bulk(self, pairs: list[int], t: float, tau: float) -> list[int]:
        """Refresh ``pairs`` with :meth:`footprint_bounds`; the ones still below ``tau``."""
        fresh = self.footprint_bounds(np.array(pairs), t).tolist()
        self.bulk_passes += 1
        bound, when, speed, due = self._bound, self._bound_time, self._speed, self._due
        rest = []
        for p, b in zip(pairs, fresh, strict=True):
            if b >= tau:
                bound[p], when[p] = b, t
                heapq.heappush(due, (t + (b - tau) / speed[p], p))
            else:
                rest.append(p)
        return rest

    def footprint_bounds(self, pairs: np.ndarray, t: float) -> np.ndarray:
        """(K,) certified lower bounds [m] of the distances of ``pairs`` (K,) (index
        ``geom * O + obstacle``) with the measuring model as last synced, obstacles at ``t``
        [s]: each robot geom's footprint disc against its obstacle's grown ellipse
        (:mod:`robot.clearance_bounds`)."""
        d = self.data
        g, o = np.divmod(pairs, self._n_obstacles)
        ids = self.measured_geoms
        radius = footprint_radius(d.geom_xmat[ids].reshape(-1, 3, 3), self._extent, self._round)
        xy = d.geom_xpos[ids, :2]
        out = ellipse_lower_bound(xy[g], self._centers(t)[o], self._semi[o], self._yaw[o])
        return out - radius[g]

    def measure_all(self, qpos: np.ndarray, t: float) -> tuple[float, str, int]:
        """``(distance, part, obstacle)`` of the closest pair with the robot at ``qpos`` and the
        obstacles at ``t`` [s], every pair measured (the broad phase's reference; the start
        check)."""
        self._sync(qpos, t, force=True)
        best = (math.inf, "", -1)
        for o, obstacle in enumerate(self._obstacle_ids):
            for g, geom in enumerate(self.robot_geoms.tolist()):
                d = mujoco.mj_geomDistance(self.model, self.data, obstacle, geom, _FAR, None)
                if d < best[0]:
                    best = (float(d), self.parts[g], o)
        return best


def _robot_geoms(model: mujoco.MjModel, root: str) -> np.ndarray:
    """(G,) ids of the geoms of ``root`` and the bodies below it."""
    r = model.body(root).id
    below = [b for b in range(model.nbody) if _descends(model, b, r)]
    return np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] in below], dtype=int)


@functools.lru_cache(maxsize=8)
def _dominated(mjcf: str, root: str) -> frozenset[int]:
    """:func:`robot.clearance_bounds.dominated_geoms` of the robot alone (once per model)."""
    model = mujoco.MjModel.from_xml_path(mjcf)
    return frozenset(dominated_geoms(model, _robot_geoms(model, root)))


def _descends(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(model.body_parentid[body])
    return False
