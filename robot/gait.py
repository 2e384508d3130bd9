"""The walking pattern: footstep schedule, ZMP-preview CoM, swing-foot virtual constraints, IK.

Every control tick (``GaitConfig.control_dt``) the gait

1. samples the ZMP reference over the preview horizon from the footstep schedule (stance-sole
   centre in single support, linear to the next sole in double support; vectorized ``np.interp``),
2. advances the ZMP preview controller to get the desired CoM (x, y),
3. evaluates the swing foot's outputs ``y^d(tau, alpha) + y^b(tau, beta)`` (robot.bezier,
   eq. 22) with ``tau = (t - t_lift) / T_ss``,
4. solves both legs' inverse kinematics for a pelvis placed so the whole-body CoM of the desired
   posture sits on the planned CoM (the CoM-pelvis offset comes from forward kinematics of the
   previous tick's posture, a fixed-point iteration across ticks),

and returns the 15 joint targets the MuJoCo position servos track. Only the next footstep is
committed; the later ones the preview needs are assumed to continue the last command.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from controllers.angles import wrap
from controllers.navigation.footstep_map import Side, other_side
from robot.bezier import end_of_step_scalar, lift_scalar
from robot.gait_config import GaitConfig
from robot.leg_ik import leg_ik_level
from robot.zmp_preview import PreviewConfig, ZmpPreview

THIGH = 0.38  # [m], robot/biped.xml
SHANK = 0.38
HIP_OFFSET = np.array([0.0, 0.10, -0.04])  # left hip in the pelvis frame [m]
SOLE_TO_ANKLE = np.array([-0.02, 0.0, 0.05])  # in the foot frame [m]


@dataclass
class PlannedStep:
    """A footstep of the schedule in the plan frame: sole centre [m], yaw [rad], side, touchdown
    time [s], whether it is a step in place, its commanded forward length [m] and its
    commanded heading change [rad]."""

    x: float
    y: float
    yaw: float
    side: Side
    time: float
    stop: bool = False
    length: float = 0.0
    turn: float = 0.0


class Gait:
    """Pattern generator and IK: joint targets for the servos, one control tick at a time."""

    def __init__(self, model: mujoco.MjModel, config: GaitConfig | None = None) -> None:
        self.config = cfg = config or GaitConfig()
        self.model = model
        self._scratch = mujoco.MjData(model)
        self._mass = model.body_mass.copy()
        self._total_mass = float(self._mass.sum())
        self._weights = self._mass / self._total_mass
        self._nominal_com_z = self._nominal_com_height()
        self.preview = ZmpPreview(
            PreviewConfig(dt=cfg.control_dt, com_height=self._nominal_com_z, horizon=cfg.horizon)
        )
        self._sample = np.arange(self.preview.n_preview + 1) * cfg.control_dt
        self._ref = np.empty((self.preview.n_preview + 1, 2))

    # -- schedule --------------------------------------------------------------------------
    def reset(self, x: float, y: float, heading: float) -> PlannedStep:
        """Stand with the feet beside (x, y) facing ``heading``; returns the first stance (left)."""
        cfg = self.config
        self.time = 0.0
        self.last_turn = 0.0
        self.last_length: float | None = None
        self.stopped = False
        half = cfg.step_width / 2
        c, s = math.cos(heading), math.sin(heading)
        left = PlannedStep(
            x - s * half, y + c * half, heading, "left", cfg.start_time - cfg.double_support
        )
        right = PlannedStep(x + s * half, y - c * half, heading, "right", -1.0)
        self.start_right = right
        self.start_mid = np.array([x, y])
        self.steps: list[PlannedStep] = [left]  # steps[k]: stance k; steps[k+1] committed
        self.k = 0
        self.preview.reset(np.array([x, y]))
        self._com_offset = (0.0, 0.0)
        self.commit(self.nominal_next(0.0), stop=False, turn=0.0)
        self.pose(np.array([x, y]), warm=True)
        return left

    def nominal_next(
        self,
        turn: float,
        base: PlannedStep | None = None,
        *,
        stop: bool = False,
        length: float | None = None,
        side: float = 0.0,
    ) -> PlannedStep:
        """The next footstep after ``base`` (default: the current stance), yaw turned by ``turn``
        [rad], ``length`` [m] ahead along the new yaw (default ``step_length``; negative steps
        back) and ``step_width`` across it, shifted by ``side`` [m] (left positive, in the new
        yaw's frame); ``stop=True`` lands beside the stance foot (stepping in place)."""
        cfg = self.config
        base = base or self.steps[self.k]
        yaw = base.yaw + turn
        lateral = (-cfg.step_width if base.side == "left" else cfg.step_width) + side
        forward = 0.0 if stop else (cfg.step_length if length is None else length)
        c, s = math.cos(yaw), math.sin(yaw)
        return PlannedStep(
            base.x + c * forward - s * lateral,
            base.y + s * forward + c * lateral,
            yaw,
            other_side(base.side),
            base.time + cfg.step_time,
            stop,
            forward,
        )

    def commit(
        self, step: PlannedStep, *, stop: bool, turn: float = 0.0, length: float | None = None
    ) -> None:
        """Fix footstep k+1 (the foot about to swing); the preview assumes the later steps
        repeat ``turn`` [rad] and ``length`` [m] (or step in place when ``stop``) with no side
        offset."""
        del self.steps[self.k + 1 :]
        step.time = self.steps[self.k].time + self.config.step_time
        step.turn = turn
        self.steps.append(step)
        self.stopped = stop
        self.last_turn = 0.0 if stop else turn
        self.last_length = length
        self._knots = self._zmp_knots(self._assumed())

    def swing_started(self) -> bool:
        """Whether the foot of footstep k+1 has left the ground (its footstep is then fixed)."""
        return self.time >= self.steps[self.k].time + self.config.double_support

    _STATE = (
        "time",
        "last_turn",
        "last_length",
        "stopped",
        "k",
        "_com_offset",
        "_knots",
        "pelvis_target",
    )

    def get_state(self) -> dict:
        """A copy of everything :meth:`tick` changes (for save/restore around rollouts)."""
        state = {name: copy.deepcopy(getattr(self, name)) for name in self._STATE}
        state["steps"] = [dataclasses.replace(st) for st in self.steps]
        state["preview"] = (self.preview.state.copy(), self.preview.error_sum.copy())
        return state

    def set_state(self, state: dict) -> None:
        for name in self._STATE:
            setattr(self, name, copy.deepcopy(state[name]))
        self.steps = [dataclasses.replace(st) for st in state["steps"]]
        self.preview.state = state["preview"][0].copy()
        self.preview.error_sum = state["preview"][1].copy()

    def _assumed(self) -> list[PlannedStep]:
        """Committed steps plus assumed ones covering the preview horizon."""
        out = self.steps[self.k :]
        horizon_end = self.time + self.config.horizon + 2.0 * self.config.step_time
        while out[-1].time < horizon_end:
            out.append(
                self.nominal_next(
                    self.last_turn, out[-1], stop=self.stopped, length=self.last_length
                )
            )
        return out

    def _zmp_knots(self, steps: list[PlannedStep]) -> tuple[np.ndarray, np.ndarray]:
        """Knots (times [s], x + i y [m]) of the piecewise-linear ZMP reference.

        The ZMP rests on stance sole j from ``t_j + T_ds`` to ``t_{j+1}`` and moves linearly to
        sole j+1 during the next double support; before the first step it moves from between
        the feet to the first stance sole over ``start_time``.
        """
        tds = self.config.double_support
        first = steps[0]
        if self.k == 0:
            times = [0.0, first.time + tds]
            pts = [tuple(self.start_mid), (first.x, first.y)]
        else:
            prev = self.steps[self.k - 1]
            times = [first.time, first.time + tds]
            pts = [(prev.x, prev.y), (first.x, first.y)]
        for a, b in itertools.pairwise(steps):
            times += [b.time, b.time + tds]
            pts += [(a.x, a.y), (b.x, b.y)]
        knots = np.asarray(pts, dtype=float)
        # x + iy: one complex np.interp call does both axes
        return np.asarray(times), knots[:, 0] + 1j * knots[:, 1]

    def zmp_reference(self) -> np.ndarray:
        """(N + 1, 2) ZMP reference at the preview samples from now [m] (vectorized)."""
        times, xy = self._knots
        z = np.interp(self.time + self._sample, times, xy)
        out = self._ref
        out[:, 0] = z.real
        out[:, 1] = z.imag
        return out

    # -- one control tick ------------------------------------------------------------------
    def tick(self) -> tuple[np.ndarray, bool]:
        """Advance the pattern by ``control_dt``; returns (15,) joint targets [rad] and whether
        footstep k+1 touched down during this tick (the schedule then moved to k+1)."""
        cfg = self.config
        self.time += cfg.control_dt
        touched = False
        if self.time >= self.steps[self.k + 1].time - 1e-9:
            self.k += 1
            touched = True
            step = self.nominal_next(self.last_turn, stop=self.stopped, length=self.last_length)
            self.commit(step, stop=self.stopped, turn=self.last_turn, length=self.last_length)
        state = self.preview.step(self.zmp_reference())
        return self.pose(state[0], warm=False), touched

    def feet(self) -> dict[Side, tuple[float, float, float, float]]:
        """Desired sole pose of each foot now: (x, y, z [m], yaw [rad])."""
        cfg = self.config
        stance = self.steps[self.k]
        target = self.steps[self.k + 1]
        prev = self.steps[self.k - 1] if self.k > 0 else self.start_right
        out = {stance.side: (stance.x, stance.y, 0.0, stance.yaw)}
        tau = (self.time - stance.time - cfg.double_support) / cfg.single_support
        if tau <= 0.0:
            out[target.side] = (prev.x, prev.y, 0.0, prev.yaw)
            return out
        # Swing outputs y^d + y^b (eq. 22): from the lift-off pose, the end-of-step term carries
        # the foot to the committed footstep (position and yaw).
        start_yaw = target.yaw + wrap(prev.yaw - target.yaw)
        s = end_of_step_scalar(tau)
        out[target.side] = (
            prev.x + s * (target.x - prev.x),
            prev.y + s * (target.y - prev.y),
            cfg.swing_height * lift_scalar(tau),
            start_yaw + s * (target.yaw - start_yaw),
        )
        return out

    def pose(self, com: np.ndarray, *, warm: bool) -> np.ndarray:
        """(15,) joint targets [rad] placing the whole-body CoM at ``com`` (2,) [m] over the
        desired feet (:meth:`feet`); sets :attr:`pelvis_target`. ``warm`` iterates the
        CoM-pelvis offset to convergence (3 passes) instead of one pass per tick."""
        cfg = self.config
        feet = self.feet()
        left, right = feet["left"], feet["right"]
        yaw = left[3] + wrap(right[3] - left[3]) / 2
        cy, sy = math.cos(yaw), math.sin(yaw)
        hx, hy, hz = HIP_OFFSET.tolist()
        ax, ay, az = SOLE_TO_ANKLE.tolist()
        cx, cyy = com.tolist()[:2]
        pz = cfg.pelvis_height
        for _ in range(3 if warm else 1):
            px = cx + self._com_offset[0]
            py = cyy + self._com_offset[1]
            q = [0.0, 0.0, 0.0]  # waist: torso upright over the pelvis
            for sign, (fx, fy, fz, fyaw) in ((1.0, left), (-1.0, right)):
                hip = (px + cy * hx - sy * sign * hy, py + sy * hx + cy * sign * hy, pz + hz)
                cf, sf = math.cos(fyaw), math.sin(fyaw)
                ankle = (fx + cf * ax - sf * ay, fy + sf * ax + cf * ay, fz + az)
                q.extend(leg_ik_level(hip, yaw, ankle, fyaw, THIGH, SHANK))
            qpos = [px, py, pz, math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2), *q]
            com_x, com_y = self._com_of(qpos)
            self._com_offset = (px - com_x, py - com_y)
        self.pelvis_target = (np.array([px, py, pz]), yaw)
        return np.array(q)

    def _com_of(self, qpos: list[float]) -> tuple[float, float]:
        """Whole-body CoM (x, y) [m] of the posture ``qpos`` (22,) by forward kinematics."""
        d = self._scratch
        d.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, d)
        com = self._weights @ d.xipos
        return float(com[0]), float(com[1])

    def _nominal_com_height(self) -> float:
        d = self._scratch
        mujoco.mj_resetData(self.model, d)
        d.qpos[2] = self.config.pelvis_height
        d.qpos[7 + 6] = 0.6  # a bent-knee posture close to walking's
        d.qpos[7 + 12] = 0.6
        mujoco.mj_kinematics(self.model, d)
        return float(self._mass @ d.xipos[:, 2] / self._total_mass)
