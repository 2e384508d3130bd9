"""The gait's parameters (the paper's nominal gait ``alpha``) and the step limits they imply.

Apart from :mod:`robot.gait` so that the planner side (the step model, the scene checks) gets
the walker's :class:`~controllers.navigation.limits.StepLimits` without importing MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass

from controllers.errors import check
from controllers.navigation.limits import StepLimits


@dataclass(frozen=True)
class GaitConfig:
    """Nominal gait (the paper's ``alpha``) and its timing.

    Attributes:
        step_length: forward advance per step [m].
        step_width: lateral distance between the feet [m].
        single_support: swing duration ``T_ss`` [s].
        double_support: ZMP transfer duration ``T_ds`` [s]. Speed comes from cadence as well
            as stride: 0.30 + 0.09 s (0.39 s a step) walks 0.145 m steps at ~0.41 m/s with
            0 falls over 50 random and sustained 400-step command runs; 0.28 + 0.08 and
            0.29 + 0.08 fell (3 and 1 in 26 runs, turns at the longest or most backward
            step), and 0.35 + 0.10 (the earlier 0.45 s) slipped from 0.14 m on.
        start_time: initial double support before the first swing [s].
        pelvis_height: pelvis height above the floor [m].
        swing_height: swing-foot apex above the floor [m].
        control_dt: pattern + IK period [s] (a multiple of the physics step; 100 Hz keeps the
            stack within 2x the cost of bare physics, 200 Hz walks the same).
        horizon: ZMP preview horizon [s].
        max_turn: largest heading change per step the gait accepts [rad] (:attr:`limits`;
            the biped refuses a larger command); default ``StepLimits.max_turn``, the range
            the shipped footstep map was identified and bounded on.
        roll_feedback: stance-ankle roll correction per rad of measured pelvis roll [-].
        pitch_feedback: stance-ankle pitch correction per rad of measured pelvis pitch [-].
    """

    step_length: float = 0.10
    step_width: float = 0.20
    single_support: float = 0.30
    double_support: float = 0.09
    start_time: float = 0.5
    pelvis_height: float = 0.80
    swing_height: float = 0.05
    control_dt: float = 0.01
    horizon: float = 1.6
    max_turn: float = StepLimits.max_turn
    roll_feedback: float = 0.5
    pitch_feedback: float = 0.25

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
        for name in ("roll_feedback", "pitch_feedback"):
            v = getattr(self, name)
            check(0 <= v <= 0.8, f"GaitConfig.{name}", v, "must be in [0, 0.8] (1 fell)")
        check(0 < self.max_turn <= 0.6, "GaitConfig.max_turn", self.max_turn, "must be in (0, 0.6]")

    @property
    def step_time(self) -> float:
        """Touchdown-to-touchdown period ``T_ds + T_ss`` [s]."""
        return self.single_support + self.double_support

    @property
    def limits(self) -> StepLimits:
        """What this gait takes in one step (the planner's ``dphi_max`` must stay within)."""
        return StepLimits(max_turn=self.max_turn)  # the other ranges: the measured defaults
