"""Where the whole-body clearance's measuring model has the obstacles and the robot at a time.

:class:`robot.clearance.WholeBodyClearance` measures in its own copy of the robot model with
the obstacles on mocap bodies (:mod:`robot.clearance_model`). ``mj_kinematics`` puts everything
in place (1-2 us); two cheaper ways give the same poses bit for bit, which is what keeps the
trace's clearance what measuring every pair with ``mj_kinematics`` at every tick gives:

* **The robot's geoms** from the physics data: ``mj_step`` starts with the kinematics of the
  state it steps from, so after it the physics data holds the poses of the tick before
  (``geom_xpos``, ``geom_xmat``), computed by the same code from the same ``qpos``; copying them
  (:func:`robot_geoms_match`: same ids, types, sizes, bodies) replaces ``mj_kinematics``.
* **A moving obstacle's geom**: ``mj_kinematics`` computes ``geom_xpos = xmat geom_pos +
  xpos`` (the mesh is re-centred, so ``geom_pos`` is not 0), with ``xpos`` the mocap position
  and a yaw that never changes: the first term, read once with the body at the origin, plus
  the position is the same two additions (:class:`ObstaclePlacement`; checked against
  ``mj_kinematics`` when built, else it falls back to it).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from controllers.navigation.obstacles import ConstantVelocity, Obstacle, Waypoints

_CHECK_TIME = 1.2345  # [s] any time: where the additions are checked against mj_kinematics


def robot_geoms_match(model: mujoco.MjModel, other: mujoco.MjModel, span: tuple[int, int]) -> bool:
    """Whether geoms ``span`` = ``(first, end)`` of ``model`` are those of ``other`` (types,
    sizes and bodies), so their poses in one's data are the other's."""
    lo, hi = span
    return (
        hi <= model.ngeom
        and hi <= other.ngeom
        and np.array_equal(model.geom_type[lo:hi], other.geom_type[lo:hi])
        and np.array_equal(model.geom_size[lo:hi], other.geom_size[lo:hi])
        and np.array_equal(model.geom_bodyid[lo:hi], other.geom_bodyid[lo:hi])
    )


class RobotPoses:
    """The robot geoms' poses (geoms ``span`` = ``(first, end)``) of a physics data copied into
    the measuring ``data`` of ``model`` (:func:`robot_geoms_match`)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, span: tuple[int, int]) -> None:
        lo, hi = span
        self._model, self._span = model, span
        self._to = (data.geom_xpos[lo:hi], data.geom_xmat[lo:hi])
        self._source: mujoco.MjData | None = None
        self._from: tuple[np.ndarray, ...] = ()
        self.usable = False
        """whether the attached physics data's robot is this one (:meth:`copy` allowed)"""

    def attach(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        """Copy from ``data`` (of ``model``) from now on; :attr:`usable`."""
        if data is not self._source:
            lo, hi = self._span
            self._source = data
            self.usable = robot_geoms_match(model, self._model, self._span)
            self._from = (data.geom_xpos[lo:hi], data.geom_xmat[lo:hi]) if self.usable else ()
        return self.usable

    def copy(self) -> None:
        """The attached data's robot geom poses into the measuring data (``usable`` only)."""
        (x_to, r_to), (x_from, r_from) = self._to, self._from
        np.copyto(x_to, x_from)
        np.copyto(r_to, r_from)


class ObstaclePlacement:
    """The obstacles of a measuring model (``obstacles[i]`` on mocap body ``mocap[i]``, geom
    ``geoms[i]``) at a time: :meth:`place` moves the mocap bodies (``mj_kinematics`` then moves
    their geoms), :meth:`move_geoms` the moving ones' geoms directly, :meth:`centers` their
    centres. Static obstacles stay where the model has them."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        obstacles: Sequence[Obstacle],
        mocap: Sequence[int],
        geoms: np.ndarray,
    ) -> None:
        self.model, self.data, self.obstacles = model, data, tuple(obstacles)
        self._mocap = list(mocap)
        self._linear = [
            (self._mocap[i], *o.ellipse.center, *o.motion.velocity)
            for i, o in enumerate(self.obstacles)
            if isinstance(o.motion, ConstantVelocity)
        ]
        self._waypoints = [
            i for i, o in enumerate(self.obstacles) if isinstance(o.motion, Waypoints)
        ]
        self.moving = [isinstance(o.motion, (ConstantVelocity, Waypoints)) for o in self.obstacles]
        """whether obstacle ``i`` moves"""
        n = len(self.obstacles)
        self._center0 = np.array([o.ellipse.center for o in self.obstacles]).reshape(n, 2)
        self._velocity = np.array(
            [
                o.motion.velocity if isinstance(o.motion, ConstantVelocity) else (0.0, 0.0)
                for o in self.obstacles
            ]
        ).reshape(n, 2)
        self.offsets = self._geom_offsets(geoms)
        """per moving obstacle ``(geom, x, y, index, line)``; None: :meth:`move_geoms` would
        not match ``mj_kinematics`` (not used then)"""
        self.place(0.0)
        mujoco.mj_kinematics(model, data)  # the static ones' geoms, for good

    def place(self, t: float) -> None:
        """The moving obstacles' mocap bodies at time ``t`` [s]."""
        mocap = self.data.mocap_pos
        for j, x, y, vx, vy in self._linear:
            mocap[j, 0], mocap[j, 1] = x + vx * t, y + vy * t
        for i in self._waypoints:
            mocap[self._mocap[i], :2] = self.obstacles[i].center_at(t)

    def move_geoms(self, t: float) -> None:
        """The moving obstacles' geoms at time ``t`` [s], bit for bit where ``mj_kinematics``
        puts them after :meth:`place` (the mocap bodies stay)."""
        for _, _, _, i, _ in self.offsets:
            self.move_geom(i, t)

    def move_geom(self, i: int, t: float) -> None:
        """Moving obstacle ``i``'s geom at time ``t`` [s] (:meth:`move_geoms`)."""
        g, ox, oy, _, line = self._offset_of[i]
        if line is None:  # waypoints
            x, y = self.obstacles[i].center_at(t)
        else:  # the arithmetic of place
            x0, y0, vx, vy = line
            x, y = x0 + vx * t, y0 + vy * t
        xpos = self.data.geom_xpos
        xpos[g, 0], xpos[g, 1] = ox + x, oy + y

    def centers(self, t: float) -> np.ndarray:
        """(O, 2) obstacle centres [m] at time ``t`` [s]."""
        c = self._center0 + self._velocity * t
        for i in self._waypoints:
            c[i] = self.obstacles[i].center_at(t)
        return c

    def _geom_offsets(self, geoms: np.ndarray) -> list[tuple] | None:
        """:attr:`offsets`: each moving geom's position with its body at the origin, then
        :meth:`move_geoms` against ``mj_kinematics`` at one time."""
        lines = {j: (x, y, vx, vy) for j, x, y, vx, vy in self._linear}
        movers = [(i, lines.get(self._mocap[i])) for i, m in enumerate(self.moving) if m]
        m, d = self.model, self.data
        for i, _ in movers:
            d.mocap_pos[self._mocap[i], :2] = 0.0
        mujoco.mj_kinematics(m, d)
        self.offsets = [
            (int(geoms[i]), *d.geom_xpos[geoms[i], :2].tolist(), i, ln) for i, ln in movers
        ]
        self._offset_of = {o[3]: o for o in self.offsets}
        self.place(_CHECK_TIME)
        mujoco.mj_kinematics(m, d)
        reference = d.geom_xpos[geoms].copy()
        self.move_geoms(_CHECK_TIME)
        same = np.array_equal(d.geom_xpos[geoms], reference)
        return self.offsets if same else None
