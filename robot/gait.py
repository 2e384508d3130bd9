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

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from controllers.errors import check
from robot.bezier import bezier, end_of_step
from robot.footstep_map import Side, other_side
from robot.leg_ik import leg_ik, rot_z
from robot.zmp_preview import PreviewConfig, ZmpPreview

THIGH = 0.38  # [m], robot/biped.xml
SHANK = 0.38
HIP_OFFSET = np.array([0.0, 0.10, -0.04])  # left hip in the pelvis frame [m]
SOLE_TO_ANKLE = np.array([-0.02, 0.0, 0.05])  # in the foot frame [m]
SOLE_HALF = np.array([0.12, 0.065])  # foot box half extents [m]


def wrap(a: float) -> float:
    """Angle wrapped to [-pi, pi) [rad]."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class GaitConfig:
    """Nominal gait (the paper's ``alpha``) and its timing.

    Attributes:
        step_length: forward advance per step [m].
        step_width: lateral distance between the feet [m].
        single_support: swing duration ``T_ss`` [s].
        double_support: ZMP transfer duration ``T_ds`` [s].
        start_time: initial double support before the first swing [s].
        pelvis_height: pelvis height above the floor [m].
        swing_height: swing-foot apex above the floor [m].
        control_dt: pattern + IK period [s] (a multiple of the physics step).
        horizon: ZMP preview horizon [s].
        max_turn: largest heading change per step the gait accepts [rad].
    """

    step_length: float = 0.10
    step_width: float = 0.20
    single_support: float = 0.35
    double_support: float = 0.10
    start_time: float = 0.5
    pelvis_height: float = 0.80
    swing_height: float = 0.05
    control_dt: float = 0.005
    horizon: float = 1.6
    max_turn: float = 0.4

    def __post_init__(self) -> None:
        for name in ("single_support", "double_support", "start_time", "control_dt", "horizon"):
            v = getattr(self, name)
            check(v > 0, f"GaitConfig.{name}", v, "must be > 0")
        check(
            0 <= self.step_length <= 0.2,
            "GaitConfig.step_length",
            self.step_length,
            "must be in [0, 0.2] (longer steps fell)",
        )
        check(
            0.15 <= self.step_width <= 0.3,
            "GaitConfig.step_width",
            self.step_width,
            "must be in [0.15, 0.3]",
        )
        check(
            0.6 <= self.pelvis_height <= 0.84,
            "GaitConfig.pelvis_height",
            self.pelvis_height,
            "must be in [0.6, 0.84] (the legs are 0.76 m)",
        )
        check(
            0 < self.swing_height <= 0.15,
            "GaitConfig.swing_height",
            self.swing_height,
            "must be in (0, 0.15]",
        )
        check(0 < self.max_turn <= 0.6, "GaitConfig.max_turn", self.max_turn, "must be in (0, 0.6]")

    @property
    def step_time(self) -> float:
        """Touchdown-to-touchdown period ``T_ds + T_ss`` [s]."""
        return self.single_support + self.double_support


@dataclass
class PlannedStep:
    """A footstep of the schedule in the plan frame: sole centre [m], yaw [rad], side, touchdown."""

    x: float
    y: float
    yaw: float
    side: Side
    time: float
    stop: bool = False


# Swing height 16 h (u (1 - u))^2 as a degree-4 Bezier: u^2 (1 - u)^2 = b_2(u) / 6.
_LIFT = np.array([0.0, 0.0, 16.0 / 6.0, 0.0, 0.0])


class Gait:
    """Pattern generator and IK: joint targets for the servos, one control tick at a time."""

    def __init__(self, model: mujoco.MjModel, config: GaitConfig | None = None) -> None:
        self.config = cfg = config or GaitConfig()
        self.model = model
        self._scratch = mujoco.MjData(model)
        self._mass = model.body_mass.copy()
        self._total_mass = float(self._mass.sum())
        self._nominal_com_z = self._nominal_com_height()
        self.preview = ZmpPreview(
            PreviewConfig(dt=cfg.control_dt, com_height=self._nominal_com_z, horizon=cfg.horizon)
        )
        self._sample = np.arange(self.preview.n_preview + 1) * cfg.control_dt

    # -- schedule --------------------------------------------------------------------------
    def reset(self, x: float, y: float, heading: float) -> PlannedStep:
        """Stand with the feet beside (x, y) facing ``heading``; returns the first stance (left)."""
        cfg = self.config
        self.time = 0.0
        self.last_turn = 0.0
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
        self._com_offset = np.zeros(2)
        self.commit(self.nominal_next(0.0), stop=False)
        self._pose(np.array([x, y]), warm=True)
        return left

    def nominal_next(self, turn: float | None, base: PlannedStep | None = None) -> PlannedStep:
        """The next footstep after ``base`` (default: the current stance) turning by ``turn``.

        ``turn=None`` steps in place: same yaw, beside the stance foot.
        """
        cfg = self.config
        base = base or self.steps[self.k]
        stop = turn is None
        yaw = base.yaw + (0.0 if stop else turn)
        lateral = -cfg.step_width if base.side == "left" else cfg.step_width
        forward = 0.0 if stop else cfg.step_length
        c, s = math.cos(yaw), math.sin(yaw)
        return PlannedStep(
            base.x + c * forward - s * lateral,
            base.y + s * forward + c * lateral,
            yaw,
            other_side(base.side),
            base.time + cfg.step_time,
            stop,
        )

    def commit(self, step: PlannedStep, *, stop: bool) -> None:
        """Fix footstep k+1 (the foot about to swing) and assume the rest for the preview."""
        del self.steps[self.k + 1 :]
        step.time = self.steps[self.k].time + self.config.step_time
        self.steps.append(step)
        self.stopped = stop
        if not stop:
            self.last_turn = wrap(step.yaw - self.steps[self.k].yaw)

    def _assumed(self) -> list[PlannedStep]:
        """Committed steps plus assumed ones covering the preview horizon."""
        out = self.steps[self.k :]
        horizon_end = self.time + self.config.horizon + self.config.step_time
        turn = None if self.stopped else self.last_turn
        while out[-1].time < horizon_end:
            out.append(self.nominal_next(turn, out[-1]))
        return out

    def _zmp_reference(self, steps: list[PlannedStep]) -> np.ndarray:
        """(N + 1, 2) ZMP reference at the preview samples [m] (vectorized interpolation).

        Knots: the ZMP rests on stance sole j from ``t_j + T_ds`` to ``t_{j+1}`` and moves
        linearly to sole j+1 during the next double support; before the first step it moves from
        between the feet to the first stance sole over ``start_time``.
        """
        tds = self.config.double_support
        first = steps[0]
        if self.k == 0:
            times = [0.0, first.time + tds]
            pts = [self.start_mid, (first.x, first.y)]
        else:
            prev = self.steps[self.k - 1]
            times = [first.time, first.time + tds]
            pts = [(prev.x, prev.y), (first.x, first.y)]
        for a, b in zip(steps[:-1], steps[1:], strict=True):
            times += [b.time, b.time + tds]
            pts += [(a.x, a.y), (b.x, b.y)]
        knots = np.asarray(pts, dtype=float)
        t = self.time + self._sample
        return np.stack([np.interp(t, times, knots[:, 0]), np.interp(t, times, knots[:, 1])], 1)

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
            self.commit(
                self.nominal_next(None if self.stopped else self.last_turn), stop=self.stopped
            )
        steps = self._assumed()
        ref = self._zmp_reference(steps)
        state = self.preview.step(ref)
        return self._pose(state[0], warm=False), touched

    def feet(self) -> dict[Side, tuple[np.ndarray, float]]:
        """Desired sole pose of each foot now: ((3,) position [m], yaw [rad])."""
        cfg = self.config
        stance = self.steps[self.k]
        target = self.steps[self.k + 1]
        lift = stance.time + cfg.double_support
        prev = self.steps[self.k - 1] if self.k > 0 else self.start_right
        out = {stance.side: (np.array([stance.x, stance.y, 0.0]), stance.yaw)}
        tau = (self.time - lift) / cfg.single_support
        if tau <= 0.0:
            out[target.side] = (np.array([prev.x, prev.y, 0.0]), prev.yaw)
            return out
        start = np.array([prev.x, prev.y, wrap(prev.yaw - target.yaw) + target.yaw])
        beta = np.array([target.x, target.y, target.yaw]) - start
        xyyaw = start + end_of_step(tau, beta)
        z = cfg.swing_height * float(bezier(tau, _LIFT))
        out[target.side] = (np.array([xyyaw[0], xyyaw[1], z]), float(xyyaw[2]))
        return out

    def _pose(self, com: np.ndarray, *, warm: bool) -> np.ndarray:
        cfg = self.config
        feet = self.feet()
        (pl, yl), (pr, yr) = feet["left"], feet["right"]
        yaw = yl + wrap(yr - yl) / 2
        rp = rot_z(yaw)
        iterations = 3 if warm else 1
        for _ in range(iterations):
            pelvis = np.array([*(com + self._com_offset), cfg.pelvis_height])
            q = np.zeros(15)
            for i, (side, (p, fy)) in enumerate((("left", feet["left"]), ("right", feet["right"]))):
                hip_off = HIP_OFFSET if side == "left" else HIP_OFFSET * np.array([1, -1, 1])
                rf = rot_z(fy)
                q[3 + 6 * i : 9 + 6 * i] = leg_ik(
                    pelvis + rp @ hip_off, rp, p + rf @ SOLE_TO_ANKLE, rf, THIGH, SHANK
                )
            self._com_offset = pelvis[:2] - self._com_of(pelvis, yaw, q)
        self.pelvis_target = (pelvis, yaw)
        return q

    def _com_of(self, pelvis: np.ndarray, yaw: float, q: np.ndarray) -> np.ndarray:
        d = self._scratch
        d.qpos[:3] = pelvis
        d.qpos[3:7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        d.qpos[7:] = q
        mujoco.mj_kinematics(self.model, d)
        return (self._mass @ d.xipos[:, :2]) / self._total_mass

    def _nominal_com_height(self) -> float:
        d = self._scratch
        mujoco.mj_resetData(self.model, d)
        d.qpos[2] = self.config.pelvis_height
        d.qpos[7 + 6] = 0.6  # a bent-knee posture close to walking's
        d.qpos[7 + 12] = 0.6
        mujoco.mj_kinematics(self.model, d)
        return float(self._mass @ d.xipos[:, 2] / self._total_mass)
