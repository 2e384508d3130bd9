"""Whole-body clearance on MuJoCo: every robot geom against every obstacle, at every physics tick.

The obstacles are non-colliding mesh prisms in the clearance's own copy of the robot model
(:mod:`robot.clearance_model`); ``mujoco.mj_geomDistance`` gives a robot geom's signed distance
to one (~1-7 us a pair here: a box or capsule against a 128-vertex prism costs the most).

**Why not every pair at every tick.** A pair's distance changes by at most the speed of its
robot geom's points plus its obstacle's speed, so a pair known to be at least ``L`` apart at
``t0`` is at least ``L - s (t - t0)`` apart at ``t``. A pair therefore needs measuring only at
the first tick at which that bound could fall below the threshold ``tau`` (the swing's minimum
so far, at most ``CUTOFF``; 0 for collisions only): before it, the pair can neither collide nor
set the minimum. :class:`WholeBodyClearance` keeps the pairs in a heap ordered by that due
time; a due pair gets an exact ``mj_geomDistance``, except when ``BULK`` or more are due at once
(a swing's start): then one numpy pass of certified lower bounds first
(:mod:`robot.clearance_bounds`: each geom's footprint disc against the grown ellipse), and only
the pairs it leaves below ``tau`` get an exact distance. (A second heap of "far" pairs refreshed
only by numpy passes cut the calls in the scattered layout 18-fold but cost more than it saved:
a numpy pass costs as much as ~15 exact calls here.)

:meth:`WholeBodyClearance.step` (what :meth:`robot.biped.Biped` calls through
:func:`step_observed`) steps the physics with one ``mj_step(nstep=)`` up to the next tick a
pair falls due (:meth:`WholeBodyClearance.ticks_unobserved`), measures there and at the end
of each control tick; a due tick before the last is measured one tick late with the poses
``mj_step`` computed for it (:mod:`robot.clearance_placement`: bit for bit those of
``mj_kinematics``, which it then needs only at the end of a control tick). **The guarantee**:
at every physics tick ``t`` and every pair, either the pair was measured at ``t`` or its bound
proves its distance at least ``tau`` at ``t`` (the ticks skipped are the ones strictly before
the earliest due time), so a negative distance at any tick is measured, and so is the swing's
exact minimum while below ``CUTOFF`` -- as long as no point of a robot geom moves faster than
its :data:`BODY_SPEED` (twice the fastest seen walking random step commands;
``tests/test_robot_clearance.py`` checks at least 1.5 times). A pair measured twice whose
distance fell faster than its bound allows is counted in
:attr:`WholeBodyClearance.speed_violations` (0 in every test and bench walk).

Cost: ``stepsafe bench robot`` (README, Robot). Its floor for the exact minimum: a pair within
``s dt`` (8 mm at 4 m/s and 2 ms) of the swing's minimum is due at every tick, whatever the
schedule -- typically a stance foot beside an obstacle, which creeps ~0.1 mm a control tick
(its pose is never bit for bit the last one, so its distance cannot be reused); in the bench's
corridor that is 0.92 of the 4.6 calls a tick, and that one call a tick alone, stepped tick by
tick with its poses copied, costs ~20 % of ``mj_step`` (the bench's floor figure).
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Sequence

import mujoco
import numpy as np

from controllers.errors import check
from controllers.navigation.footprint import obstacle_speed
from controllers.navigation.obstacles import Obstacle
from robot.clearance_bounds import (
    ellipse_lower_bound,
    footprint_radius,
    geom_extents,
    prism_growth,
)
from robot.clearance_model import (
    PRISM_SIDES,
    add_obstacles,
    dominated,
    obstacle_name,
    robot_geoms,
    yaw_quat,
)
from robot.clearance_placement import ObstaclePlacement, RobotPoses

ROBOT_SPEED = 4.0
"""bound on the speed of any point of any robot geom [m/s]: twice the largest seen walking with
random turns and in-place steps (2.0 m/s, a shank; centre speed + bounding radius x turn rate);
``motion_bound`` and the bodies without a :data:`BODY_SPEED`"""
BODY_SPEED = {
    **{b: 1.5 for b in ("pelvis", "waist_yaw_link", "waist_roll_link", "torso")},
    **{f"{s}_hip_{j}_link": 1.5 for s in ("left", "right") for j in ("yaw", "roll")},
    "left_thigh": 3.2,
    "right_thigh": 3.2,
}
"""[m/s] tighter bounds for the shipped biped's bodies (twice the fastest seen: 0.70 m/s above
the hips, 1.54 m/s a thigh); every other body: ``ROBOT_SPEED``"""
CUTOFF = 0.3
"""[m] the clearance is exact below this; a swing whose minimum is not below it reports it"""
PREFETCH = 0.02
"""[s] a refresh at least this long after the last also measures the pairs due within this,
so sparse due times share one ``mj_kinematics``"""
BULK = 40
"""due pairs from which one numpy bound pass is cheaper than their exact distances"""
_CAP = 2.0  # [m] exact distances are asked up to this (farther: a bound)
_FAR = 2.0  # [m] distmax of measure_all: farther pairs are reported as this far


class WholeBodyClearance:
    """The smallest signed distance of any robot geom to any obstacle over a swing, and which
    body part and obstacle set it.

    It keeps its own copy of the robot model with the obstacles added
    (:func:`robot.clearance_model.add_obstacles`), so the physics model is untouched
    (bit-identical walks) and the obstacles can be replaced (:meth:`set_obstacles`); a
    measurement copies the robot's ``qpos`` into it and runs ``mj_kinematics``, or, inside
    :meth:`step`, copies the robot's geom poses from the physics data.

    **What it reports.** With ``m`` the swing's true whole-body minimum over its physics ticks:
    if ``m < CUTOFF`` [m], :attr:`clearance` is ``m`` (``tolerance = 0``: exactly what measuring
    every pair at every tick gives; else at most ``tolerance`` above it, never above 0 when
    ``m >= 0``, and exact once below 0); if ``m >= CUTOFF``, it is ``CUTOFF`` ("at least").
    A negative distance is always found (the module docstring's guarantee).

    Bounds outlive a swing (they bound distances, not minima); a jump back in time or
    :meth:`forget` drops them.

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
        self.refreshes = 0
        """observed ticks that measured something"""
        self.speed_violations = 0
        """pairs whose distance fell faster than their speed bound allows (must stay 0)"""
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
                self.data.mocap_quat[self._mocap[i]] = yaw_quat(o.ellipse.yaw)
        self.obstacles = obstacles
        n_o = len(obstacles)
        self._placement = ObstaclePlacement(
            self.model, self.data, obstacles, self._mocap, self.obstacle_geoms
        )
        moving = self._placement.moving
        self._moving = [moving[p % n_o] for p in range(len(self._pair_ids))]  # pair's obstacle
        self._extent, self._round = geom_extents(self.model, self.measured_geoms)
        grow = prism_growth(PRISM_SIDES)
        self._semi = grow * np.array([o.ellipse.semi_axes for o in obstacles]).reshape(n_o, 2)
        self._yaw = np.array([o.ellipse.yaw for o in obstacles])
        moving = [obstacle_speed(o) for o in obstacles]
        self._speed = [g + o for g in self._geom_speed for o in moving]  # pair = g * O + o
        self.forget()

    def forget(self) -> None:
        """Drop every pair's bound (the robot moved discontinuously: a reset) and restart the
        swing."""
        n_pairs = len(self._speed)
        self._bound = [-math.inf] * n_pairs  # certified lower bound of each pair [m]
        self._bound_time = [0.0] * n_pairs  # when it was taken [s]
        self._last = -math.inf  # time of the last observed tick [s]
        self._refreshed = -math.inf  # time of the last refresh [s]
        self._synced = math.nan
        self._placed = [math.nan] * self._n_obstacles  # when each one's geom was placed [s]
        self.start_swing()

    def _build(self, obstacles: tuple[Obstacle, ...]) -> None:
        """The measuring model: the robot's, with ``obstacles``' prisms on mocap bodies, and
        the pair tables of the broad phase."""
        spec = mujoco.MjSpec.from_file(self._mjcf)
        add_obstacles(spec, obstacles)
        self.model = model = spec.compile()
        self.data = mujoco.MjData(model)
        self.robot_geoms = robot_geoms(model, self._root)
        lo, hi = int(self.robot_geoms.min()), int(self.robot_geoms.max()) + 1
        check(
            hi - lo == len(self.robot_geoms),
            "robot_root",
            self._root,
            "must own a contiguous geom range",
        )
        self._poses = RobotPoses(model, self.data, (lo, hi))
        self.parts = [model.body(int(model.geom_bodyid[g])).name for g in self.robot_geoms]
        self.obstacle_geoms = np.array(
            [model.geom(obstacle_name(i)).id for i in range(len(obstacles))], dtype=int
        )
        self._mocap = [
            int(model.body_mocapid[model.body(obstacle_name(i)).id]) for i in range(len(obstacles))
        ]
        skip = dominated(self._mjcf, self._root)  # the robot's geoms come first: same ids
        keep = [i for i in range(len(self.robot_geoms)) if i not in skip]
        self.measured_geoms = self.robot_geoms[keep]
        """the robot geoms the broad phase measures (not inside another one in every pose)"""
        self._measured_parts = [self.parts[i] for i in keep]
        self._geom_speed = [BODY_SPEED.get(p, ROBOT_SPEED) for p in self._measured_parts]
        n_o = len(obstacles)
        self._n_obstacles = n_o
        ids = [int(g) for g in self.obstacle_geoms]
        self._pair_ids = [
            (ids[p % n_o], int(self.measured_geoms[p // n_o])) for p in range(len(keep) * n_o)
        ]

    def motion_bound(self, dt: float) -> float:
        """Bound [m] on how far any robot point moves in ``dt`` [s] (``ROBOT_SPEED dt``): with
        a measurement at every physics tick, what a penetration could hide between two."""
        return ROBOT_SPEED * dt

    def start_swing(self) -> None:
        """Forget the swing's minimum (the pairs' bounds stay: they bound distances)."""
        self._min = math.inf  # the smallest exact distance measured this swing [m]
        self._min_pair = -1
        self._seen = False  # a tick of this swing observed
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
        """The swing's whole-body minimum [m], ``CUTOFF`` if it is not below (see the class
        docstring; inf before any swing tick could be seen)."""
        if self._min < CUTOFF:
            return self._min
        return CUTOFF if self._seen else math.inf

    @property
    def part(self) -> str:
        """The body part that set :attr:`clearance` ("" when it is not below ``CUTOFF``: which
        pairs got measured above it depends on the schedule, not on the walk)."""
        p = self._min_pair
        return self._measured_parts[p // self._n_obstacles] if self._min < CUTOFF else ""

    @property
    def obstacle(self) -> int:
        """The obstacle that set :attr:`clearance` (-1 when it is not below ``CUTOFF``)."""
        return self._min_pair % self._n_obstacles if self._min < CUTOFF else -1

    def next_due(self) -> float:
        """The earliest time [s] at which some pair needs refreshing (inf: never)."""
        return self._due[0][0] if self._due else math.inf

    def ticks_unobserved(self, t: float, dt: float, n: int) -> int:
        """How many of the next ``n`` physics ticks of ``dt`` [s] after time ``t`` [s] to step
        before :meth:`observe` (1 to ``n``): every tick before the last is strictly before
        :meth:`next_due` (by 1e-6 ticks at least, against the clock's rounding), so no pair
        is due at it."""
        ticks = (self.next_due() - t) / dt - 1e-6
        return 1 if ticks <= 1.0 else n if ticks >= n else math.ceil(ticks)

    def _sync(self, qpos: np.ndarray, t: float, *, force: bool = False) -> None:
        """The robot at ``qpos`` and the obstacles at time ``t`` [s] in the measuring model
        (once per time: a tick's measurements share it)."""
        if t == self._synced and not force:
            return
        self._placement.place(t)
        self._placed = [t] * self._n_obstacles
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)
        self._synced = t

    def observe(self, qpos: np.ndarray, t: float) -> None:
        """Account for the robot at ``qpos`` (its physics model's, time ``t`` [s]; the ticks
        since the last call had no pair due): measure the pairs due by now."""
        if t < self._last:  # a reset brought time back: the bounds describe another walk
            self.forget()
        due = self._due
        if due and due[0][0] <= t:
            self._refresh(qpos, t)
        self._last = t
        self._seen = True

    def step(self, model: mujoco.MjModel, data: mujoco.MjData, n: int) -> tuple[float, float]:
        """Step ``data`` ``n`` physics ticks, measuring every pair at each tick it is due, and
        observe the last tick; ``(physics, clearance)`` wall times [s] (:func:`step_observed`).

        A due tick before the last is measured one tick late, with the poses ``mj_step``
        computed for it at the start of the next tick (``mj_step`` runs the kinematics of the
        state it starts from; bit-identical to ``mj_kinematics`` here, tested): no
        ``mj_kinematics`` of its own. The last tick's poses come from ``mj_kinematics``."""
        clock, mj_step = time.perf_counter, mujoco.mj_step
        start = clock()
        dt, physics, due = model.opt.timestep, 0.0, self._due
        lagged = self._poses.attach(model, data)
        t = data.time
        if t < self._last:  # a reset brought time back: the bounds describe another walk
            self.forget()
            due = self._due
        while n:
            ticks = ((due[0][0] if due else math.inf) - t) / dt - 1e-6
            k = 1 if ticks <= 1.0 else n if ticks >= n else math.ceil(ticks)
            s0 = clock()
            mj_step(model, data, nstep=k)
            physics += clock() - s0
            n -= k
            t = data.time
            while due and due[0][0] <= t:  # the tick at t is due
                if n and lagged:
                    s0 = clock()
                    mj_step(model, data)  # computes the poses of t
                    physics += clock() - s0
                    n -= 1
                    self._refresh(None, t, data)
                    t = data.time
                else:
                    self._refresh(data.qpos, t)
                    break
        self._last = t
        self._seen = True
        return physics, clock() - start - physics

    def _refresh(
        self, qpos: np.ndarray | None, t: float, lagged: mujoco.MjData | None = None
    ) -> None:
        """Pop the due pairs; a numpy bound pass when many are due; exact distances for the
        rest (the hot loop: kept flat). ``lagged``: the physics data one tick after ``t``,
        whose robot poses are those of ``t``."""
        due, bound, when, speed = self._due, self._bound, self._bound_time, self._speed
        pop, push = heapq.heappop, heapq.heappush
        self.refreshes += 1
        # early is allowed: where refreshes are sparse, pull the next PREFETCH in (fewer syncs)
        soon = t + PREFETCH if t - self._refreshed >= PREFETCH else t
        self._refreshed = t
        pairs = [pop(due)[1]]  # the caller saw it due
        while due and due[0][0] <= soon:
            pairs.append(pop(due)[1])
        if lagged is None:
            self._sync(qpos, t)
        else:
            self._poses.copy()
            self._synced = math.nan  # the robot's bodies (not geoms) and qpos are stale
        low, low_pair, tol = self._min, self._min_pair, self.tolerance
        if len(pairs) >= BULK:
            pairs = self._bulk(pairs, t, min(CUTOFF, max(low - tol, min(low, 0.0))))
        distance, model, data, ids = mujoco.mj_geomDistance, self.model, self.data, self._pair_ids
        cap, violations, moving, placed = _CAP, 0, self._moving, self._placed
        n_o = self._n_obstacles
        for p in pairs:
            if moving[p] and placed[p % n_o] != t:  # a moving one's geom only when asked
                self._move_obstacle(p % n_o, t)
                placed = self._placed
            obstacle, geom = ids[p]
            d = distance(model, data, obstacle, geom, cap, None)
            if d < low:
                low, low_pair = d, p
            if 0.0 <= d < bound[p] - speed[p] * (t - when[p]) - 1e-9:
                violations += 1
            bound[p] = d if d < cap else cap  # farther: a bound only
            when[p] = t
        self.calls += len(pairs)
        self.speed_violations += violations
        self._min, self._min_pair = low, low_pair
        tau = min(CUTOFF, max(low - tol, min(low, 0.0)))  # self._threshold(), inlined
        for p in pairs:
            push(due, (t + (bound[p] - tau) / speed[p], p))

    def _move_obstacle(self, i: int, t: float) -> None:
        """Moving obstacle ``i``'s geom at time ``t`` [s] without touching the robot's (copied
        from the physics data): by additions, else every mocap body and ``mj_kinematics``
        before the robot's poses are copied again."""
        placement = self._placement
        if placement.offsets is not None:
            placement.move_geom(i, t)
            self._placed[i] = t
        else:
            placement.place(t)
            mujoco.mj_kinematics(self.model, self.data)
            self._poses.copy()
            self._placed = [t] * self._n_obstacles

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
        out = ellipse_lower_bound(xy[g], self._placement.centers(t)[o], self._semi[o], self._yaw[o])
        return out - radius[g]

    def measure_all(self, qpos: np.ndarray, t: float) -> tuple[float, str, int]:
        """``(distance, part, obstacle)`` of the closest pair with the robot at ``qpos`` and the
        obstacles at ``t`` [s], every pair measured (the broad phase's reference; the start
        check)."""
        self._sync(qpos, t, force=True)
        best = (math.inf, "", -1)
        for o, obstacle in enumerate(self.obstacle_geoms.tolist()):
            for g, geom in enumerate(self.robot_geoms.tolist()):
                d = mujoco.mj_geomDistance(self.model, self.data, obstacle, geom, _FAR, None)
                if d < best[0]:
                    best = (float(d), self.parts[g], o)
        return best


def step_observed(
    model: mujoco.MjModel, data: mujoco.MjData, clearance: WholeBodyClearance, n: int
) -> tuple[float, float]:
    """Step ``n`` physics ticks, measuring ``clearance``'s pairs at each tick one is due (the
    ticks between are one ``mj_step(nstep=)``) and observing the last
    (:meth:`WholeBodyClearance.step`); ``(physics, clearance)`` wall times [s]."""
    return clearance.step(model, data, n)
