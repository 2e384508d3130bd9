"""The public robot: a MuJoCo biped walking footstep by footstep on heading commands.

``Biped`` couples the continuous-time gait (robot.gait: ZMP preview, swing virtual constraints,
IK, MuJoCo position servos) with the discrete-time stride controller (robot.stride, eq. 24) at
the Poincare section, touchdown. At touchdown k the caller's heading change ``dphi_k`` sets
footstep k+1, the foot that starts to swing after the double support; only that footstep is
committed (the ZMP preview assumes the rest repeat the command). Physics always moves the robot:
nothing sets the base or the feet kinematically after :meth:`Biped.reset`.

``Biped(tracker="io")`` tracks the same pattern with torques instead of the servos: the
stance-constrained computed torque of robot.io_tracker (a hybrid with a joint PD; see there).

``model`` and ``data`` are exposed read-only (a viewer copies poses from them); a tick is a few
physics steps plus one pattern/IK update and never blocks.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from typing import Literal

import mujoco
import numpy as np

from controllers.angles import wrap
from controllers.errors import check
from controllers.navigation.footstep_map import Footstep, FootstepMap, Side, other_side
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacles import Obstacle
from robot import balance
from robot.biped_state import BipedState
from robot.clearance import WholeBodyClearance, step_observed
from robot.gait import Gait, GaitConfig
from robot.identified import kinematic_map, load_identified
from robot.io_tracker import IoConfig, IoTracker, io_model
from robot.mjcf import foot_geometry, model_path
from robot.stride import StrideConfig, StrideController, StrideModel
from robot.touchdown import Touchdown


class Biped(BipedState):
    """The simulated biped; see the module docstring for the step semantics.

    ``tracker`` picks the low-level mode: ``"servo"`` (MuJoCo position servos, the default) or
    ``"io"`` (torque motors driven by :class:`robot.io_tracker.IoTracker` with ``io_config``).
    """

    def __init__(
        self,
        *,
        gait: GaitConfig | None = None,
        stride: StrideConfig | None = None,
        stride_model: StrideModel | None = None,
        footstep_map: FootstepMap | None = None,
        fall_height: float = 0.55,
        limits: StepLimits | None = None,
        tracker: Literal["servo", "io"] = "servo",
        io_config: IoConfig | None = None,
        obstacles: Sequence[Obstacle] = (),
    ) -> None:
        check(
            0.2 <= fall_height <= 0.75, "Biped.fall_height", fall_height, "must be in [0.2, 0.75]"
        )
        check(tracker in ("servo", "io"), "Biped.tracker", tracker, "must be 'servo' or 'io'")
        self.tracker = tracker
        # "io": the same MJCF with torque motors, driven by robot.io_tracker's computed torque.
        self.io: IoTracker | None = None
        if tracker == "io":
            io_config = io_config or IoConfig()
            self.model = io_model(model_path(), kp=io_config.joint_kp, kv=io_config.joint_kv)
            self.data = mujoco.MjData(self.model)
            self.io = IoTracker(self.model, self.data, io_config)
        else:
            self.model = mujoco.MjModel.from_xml_path(model_path())
            self.data = mujoco.MjData(self.model)
        self.clearance = WholeBodyClearance(model_path(), obstacles) if obstacles else None
        """whole-body clearance measured at every physics tick (when obstacles are given)"""
        self.gait = Gait(self.model, gait)
        n_sub = self.gait.config.control_dt / self.model.opt.timestep
        check(
            abs(n_sub - round(n_sub)) < 1e-9 and round(n_sub) >= 1,
            "GaitConfig.control_dt",
            self.gait.config.control_dt,
            f"must be a multiple of the physics timestep {self.model.opt.timestep}",
        )
        self._n_sub = round(n_sub)
        identified = load_identified()
        self.stride = StrideController(
            stride_model or (identified.stride if identified else None), stride
        )
        if footstep_map is None:
            footstep_map = identified.footstep_map if identified else self.kinematic_map()
        self.footstep_map = footstep_map
        self.fall_height = fall_height
        # The published command ranges (GaitConfig.limits unless given); max_turn is always
        # the gait's (GaitConfig.max_turn).
        self.limits: StepLimits = dataclasses.replace(
            limits or self.gait.config.limits, max_turn=self.gait.config.max_turn
        )
        """What the biped takes in one step (:class:`StepLimits`): refused beyond, never clamped."""
        m = self.model
        self._pelvis = m.body("pelvis").id
        self._foot_body = {s: m.body(f"{s}_foot").id for s in ("left", "right")}
        self._foot_geom = {s: m.geom(f"{s}_foot").id for s in ("left", "right")}
        self._sole_site = {s: m.site(f"{s}_sole").id for s in ("left", "right")}
        self._corners = np.c_[foot_geometry().local_corners(), np.zeros(4)]  # (4, 3) [m]
        self._push_until = -1.0
        # Wall time [s] spent inside mj_step, so benchmarks can compare the stack with the
        # physics of the very same trajectory.
        self.physics_wall = 0.0
        self.clearance_wall = 0.0
        """wall time [s] spent placing obstacles and measuring the whole-body clearance"""
        self.reset()

    def kinematic_map(self) -> FootstepMap:
        """The nominal gait's footstep map (before identification)."""
        return kinematic_map(self.gait.config)

    # -- episode -------------------------------------------------------------------------------
    def reset(self, x: float = 0.0, y: float = 0.0, heading: float = 0.0) -> Footstep:
        """Stand at (x, y) [m] facing ``heading`` [rad]; returns the initial stance footstep
        (the left foot; the right foot swings first)."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self.gait.reset(x, y, heading)
        q = self.gait.pose(self.gait.preview.state[0], warm=True)
        pelvis, yaw = self.gait.pelvis_target
        d.qpos[:3] = pelvis
        d.qpos[3:7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        d.qpos[7:] = q
        d.ctrl[:] = q if self.io is None else 0.0
        self._q_ref = q.copy()
        if self.io is not None:
            self.io.reset(q)
        mujoco.mj_kinematics(m, d)
        # Rest the soles on the floor (0.2 mm penetration) so the first contact is quiet.
        d.qpos[2] -= min(d.site_xpos[i][2] for i in self._sole_site.values()) + 2e-4
        mujoco.mj_forward(m, d)
        self.stride.reset(heading)
        self._command: float | None = 0.0
        self._in_place = False
        self._length: float | None = None
        self._side = 0.0
        self._side_step = -1
        self._desired_next = heading
        self.fallen = False
        self.step_index = 0
        self._heading = heading
        self._push_until = -1.0
        self._foot_shift = (0.0, 0.0)
        d.xfrc_applied[:] = 0.0
        if self.clearance is not None:  # the robot jumped: its pairs' bounds say nothing now
            self.clearance.forget()
        self._commit()
        # The initial stance is where the robot was put: its walking heading is the given one.
        first = self._measure("left", heading)
        self.last_touchdown = dataclasses.replace(first, heading=heading)
        self._heading = heading
        return self.last_touchdown.footstep

    @property
    def physics_substeps(self) -> int:
        """Physics steps per control tick (``control_dt / timestep``)."""
        return self._n_sub

    @property
    def time(self) -> float:
        """Simulation time [s]."""
        return float(self.data.time)

    # -- commands ------------------------------------------------------------------------------
    def command(
        self,
        dphi: float | None,
        *,
        length: float | None = None,
        side: float = 0.0,
        in_place: bool = False,
    ) -> None:
        """Step command for the next uncommitted footstep (controllers.navigation.limits): heading
        change
        ``dphi`` [rad] (``None`` steps in place), step ``length`` [m] (default: the gait's
        ``step_length``) and ``side`` offset [m] (left positive, towards the swing foot).

        ``in_place=True`` steps in place while turning by ``dphi`` (the foot lands beside the
        stance foot, yawed by ``dphi``): the planner's way out when no forward step is safe; it
        counts as length 0. Up to ``limits.command_deadline`` (0.06 s) after a touchdown it
        sets the footstep about to swing (the ZMP preview needs the rest of the double support
        to see it); later it applies from the following touchdown on. ``dphi`` and ``length``
        persist until changed, ``side`` applies to one step. Commands outside :attr:`limits`
        raise ``ParameterError`` naming the limit.
        """
        late = self.command_is_late()  # then it applies to footstep k+2, after k+1
        base = self.gait.steps[self.gait.k + (1 if late else 0)]
        if in_place or dphi is None:
            effective = 0.0
        else:
            effective = self.gait.config.step_length if length is None else float(length)
        self.limits.check(
            0.0 if dphi is None else float(dphi),
            effective,
            float(side),
            other_side(base.side),
            base.length,
            step=self.gait.k + (1 if late else 0),
            turns=self.commanded_turns(late),
        )
        self._command = dphi
        self._in_place = in_place or dphi is None
        self._length = length
        self._side = side
        self._side_step = self.gait.k + (2 if late else 1)
        if not late:
            self._commit()

    def commanded_turns(self, late: bool = False) -> list[float]:
        """The commanded ``dphi`` [rad] of the steps before the next uncommitted one, most
        recent first (``limits.settle_steps`` of them; fewer near the start)."""
        last = self.gait.k + (1 if late else 0)
        first = max(0, last - self.limits.settle_steps + 1)
        return [self.gait.steps[i].turn for i in range(last, first - 1, -1)]

    def command_is_late(self) -> bool:
        """Whether a command now misses footstep k+1 (``limits.command_deadline`` passed)."""
        since = self.gait.time - self.gait.steps[self.gait.k].time
        return since > self.limits.command_deadline + 1e-9

    def _commit(self) -> None:
        """Footstep k+1 from the command and the stride controller's beta (eq. 24)."""
        stop = self._in_place
        dphi = 0.0 if self._command is None else float(self._command)
        beta = self.stride.beta()
        side = self._side if self._side_step == self.gait.k + 1 else 0.0
        step = self.gait.nominal_next(dphi + beta, stop=stop, length=self._length, side=side)
        step.x += self._foot_shift[0]
        step.y += self._foot_shift[1]
        self.gait.commit(step, stop=stop, turn=dphi, length=self._length)
        self._desired_next = self.stride.desired + dphi

    def walk_step(
        self,
        dphi: float | None,
        *,
        length: float | None = None,
        side: float = 0.0,
        in_place: bool = False,
    ) -> Touchdown | None:
        """Command ``dphi`` [rad] (``None``: step in place; ``in_place``: turn in place, see
        :meth:`command`) and simulate until the next touchdown; returns it, or ``None`` if the
        robot fell."""
        self.command(dphi, length=length, side=side, in_place=in_place)
        limit = 4 * round(self.gait.config.step_time / self.gait.config.control_dt) + 200
        for _ in range(limit):
            td = self.tick()
            if td is not None:
                return td
            if self.fallen:
                return None
        raise AssertionError("no touchdown within four step periods")  # pragma: no cover

    def shift_next_footstep(self, dx: float, dy: float) -> None:
        """Displace footstep k+1 by ``(dx, dy)`` [m] (world frame) at its next commit, as the
        push correction does; the next touchdown's correction replaces it."""
        check(math.isfinite(dx) and math.isfinite(dy), "shift", (dx, dy), "must be finite")
        self._foot_shift = (float(dx), float(dy))

    @property
    def foot_shift(self) -> tuple[float, float]:
        """The displacement [m] of footstep k+1 from its nominal place (push correction)."""
        return self._foot_shift

    def pelvis_position(self) -> np.ndarray:
        """(3,) pelvis position [m] now (a copy)."""
        return self.data.xpos[self._pelvis].copy()

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        """Measure the whole-body clearance against ``obstacles`` from now on (none: stop
        measuring); the physics is the same either way."""
        if not obstacles:
            self.clearance = None
        elif self.clearance is None:
            self.clearance = WholeBodyClearance(model_path(), obstacles)
        else:
            self.clearance.set_obstacles(obstacles)

    def push(self, force: tuple[float, float, float], duration: float = 0.2) -> None:
        """Apply ``force`` (3,) [N] at the pelvis for ``duration`` [s] (physics, world frame)."""
        check(duration > 0, "duration", duration, "must be > 0")
        self.data.xfrc_applied[self._pelvis, :3] = force
        self._push_until = self.time + duration

    # -- simulation ----------------------------------------------------------------------------
    def tick(self) -> Touchdown | None:
        """One control tick: pattern + IK update, then ``control_dt`` of physics. Returns the
        touchdown that happened in this tick, if any."""
        m, d = self.model, self.data
        if self.fallen:  # either tracker holds its last command
            mujoco.mj_step(m, d, nstep=self._n_sub)
            return None
        q, touched = self.gait.tick()
        self._attitude_feedback(q)
        self._q_ref = q
        if self.io is None and self.clearance is not None:
            d.ctrl[:] = q
            self._step_measured()
        elif self.io is None:
            d.ctrl[:] = q
            start = time.perf_counter()
            mujoco.mj_step(m, d, nstep=self._n_sub)
            self.physics_wall += time.perf_counter() - start
        else:
            self.physics_wall += self.io.track(
                q, self.gait.config.control_dt, self._n_sub, self._support()
            )
            if self.clearance is not None:  # the io tracker steps physics itself: once a tick
                start = time.perf_counter()
                self.clearance.observe(d.qpos, float(d.time))
                self.clearance_wall += time.perf_counter() - start
        if self._push_until >= 0 and d.time >= self._push_until - 1e-9:
            d.xfrc_applied[self._pelvis] = 0.0
            self._push_until = -1.0
        if d.xpos[self._pelvis, 2] < self.fall_height or d.xmat[self._pelvis, 8] < 0.77:
            self.fallen = True
            return None
        if not touched:
            return None
        self.step_index += 1
        side = self.gait.steps[self.gait.k].side
        td = self._measure(side, self._desired_next)
        self.stride.touchdown(td.heading, self._desired_next)
        self.last_touchdown = td
        self._capture_point_feedback(td)
        self._commit()
        return td

    def output_error(self) -> np.ndarray:
        """The outputs ``y = q_a - q_d`` (15,) [rad]: measured hinge angles minus the joint
        references of the current tick (pattern, IK and attitude feedback), either tracker."""
        return self.data.qpos[7:] - self._q_ref

    def _support(self) -> list[int]:
        """Body ids of the feet the schedule has on the ground (the io tracker's contacts)."""
        stance = self.gait.steps[self.gait.k].side
        sides = (stance,) if self.gait.swing_started() else ("left", "right")
        return [self._foot_body[side] for side in sides]

    def capture_point_error(self, td: Touchdown) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Measured minus planned capture point at touchdown ``td`` and the CoM position and
        velocity errors (:func:`robot.balance.capture_point_error`)."""
        return balance.capture_point_error(self.model, self.data, self._pelvis, self.gait, td)

    def _capture_point_feedback(self, td: Touchdown) -> None:
        """Soft touchdown correction for pushes (:func:`robot.balance.foothold_correction`)."""
        self._foot_shift = (0.0, 0.0)
        cfg = self.stride.config
        if cfg.foothold_gain == 0.0 and cfg.state_blend == 0.0:
            return
        error = self.capture_point_error(td)
        self._foot_shift = balance.foothold_correction(
            cfg, self.stride.model.capture_offset, self.gait, td, error
        )

    def _attitude_feedback(self, q: np.ndarray) -> None:
        """Tilt the stance ankle(s) against the measured pelvis roll and pitch
        (:func:`robot.balance.attitude_feedback`)."""
        balance.attitude_feedback(self.data.qpos, self.gait, q)

    def _measure(self, side: Side, near: float) -> Touchdown:
        d = self.data
        sole = d.site_xpos[self._sole_site[side]]
        rot = d.xmat[self._foot_body[side]]
        yaw = math.atan2(rot[3], rot[0])
        offset = self.stride.model.side_offset
        walking = yaw - (offset if side == "left" else -offset)
        heading = near + wrap(walking - near)  # unwrapped next to the desired heading
        self._heading = heading
        return Touchdown(
            side, float(sole[0]), float(sole[1]), yaw, heading, self.time, self.step_index
        )

    def _step_measured(self) -> None:
        """``n_sub`` physics steps with the whole-body clearance (robot.clearance.step_observed:
        the same physics as one ``mj_step(nstep=n_sub)``, bit for bit)."""
        physics, clearance = step_observed(self.model, self.data, self.clearance, self._n_sub)
        self.physics_wall += physics
        self.clearance_wall += clearance

    def collision_points(self) -> np.ndarray:
        """(9, 2) xy [m] of the 4 sole corners of each foot and of the pelvis, now."""
        d = self.data
        pts = []
        for side in ("left", "right"):
            g = self._foot_geom[side]
            rot = d.geom_xmat[g].reshape(3, 3)
            pts.append(d.geom_xpos[g][:2] + (self._corners @ rot.T)[:, :2])
        pts.append(d.xpos[self._pelvis][None, :2])
        return np.concatenate(pts).copy()
