"""What the walker can do in one step, as the robot publishes it to the planner.

A step command is ``(dphi, length, side)``: heading change [rad], forward step length along the
new heading [m] (negative: a short step back, 0: in place) and a lateral offset [m] of the
landing foot in the new heading frame (left positive), towards the swing foot's side only, so
the legs never cross (see :class:`~controllers.navigation.footstep_map.FootstepMap` for where
it lands). The planner's box ``|dphi| <= dphi_max`` (eq. 30, Remark 9) and its step lengths
must lie within what the walker takes: a footstep the robot will not take is not worth
checking. The robot side publishes a :class:`StepLimits` (``robot.gait_config.GaitConfig.limits``,
``robot.biped.Biped.limits``, measured by ``stepsafe bench robot``); controllers import no
robot, so it reaches the planner as data. Commands outside the limits are refused with a
message naming the limit, never clamped.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.errors import check
from controllers.navigation.config import PlannerConfig
from controllers.navigation.footstep_map import Side

LIMIT_FIELDS: dict[str, tuple[str, str]] = {
    "max_turn": ("rad", "largest |dphi| up to full_turn_length"),
    "full_turn_length": ("m", "step length up to which max_turn holds"),
    "fast_turn": ("rad", "largest |dphi| at max_length, linear in between"),
    "min_length": ("m", "shortest (most backward) step length"),
    "max_length": ("m", "longest forward step length"),
    "max_length_change": ("m", "largest change of the length from one step to the next"),
    "restart_change": ("m", "the same, from or to length 0"),
    "max_side": ("m", "largest |side| offset, towards the swing foot only"),
    "side_length": ("m", "side steps only at |length| up to this, after a step up to this"),
    "side_turn": ("rad", "side steps only with |dphi| up to this"),
    "settle_steps": ("steps", "a step's turn limit binds the turns of this many steps before it"),
    "first_side_step": ("steps", "no side step before this step from standing, 0 the first"),
    "command_deadline": ("s", "latest time after a touchdown a command sets the next footstep"),
}
"""Unit and meaning of each :class:`StepLimits` field, in display order (:meth:`StepLimits.
describe`)."""


@dataclass(frozen=True)
class StepLimits:
    """The per-step command ranges the walker accepts (the defaults: what the shipped biped was
    measured to hold; the robot publishes its own through ``GaitConfig.limits``).

    Attributes:
        max_turn: largest ``|dphi|`` [rad] for steps up to ``full_turn_length``: the turns
            the footstep map was identified and bounded on (0.77 rad/s at 0.39 s a step; at
            0.4 rad the earlier 0.45 s gait's bound grew from 33.3 to 40.9 mm).
        min_length: shortest (most backward) step length [m] (< 0).
        max_length: longest forward step length [m]: 0.145 m per 0.39 s, ~0.41 m/s. The
            stance foot yaw-slips on long fast steps (a +-0.2 rad/step heading wobble no map
            predicts); torsional sole friction (robot/biped.xml) holds it to 0.145 m at this
            cadence (0.155 m: 42 mrad s.d. slip a step again); at 0.45 s a step it slipped
            from 0.14 m on even with it. ``stepsafe robot identify`` validates on sustained
            runs at this length.
        full_turn_length: step length up to which ``max_turn`` holds [m].
        fast_turn: largest ``|dphi|`` at ``max_length`` [rad]; linear in between (long steps
            with large turns fell; at 0.13 m per 0.45 s, alternating 0.26 rad turns gave a
            149 mm map error, 0.1 rad 34 mm).
        max_length_change: largest change of the step length from one step to the next
            [m/step] (a stop counts as length 0; 0.10 fell under random turns, 1 run in 20 at
            0.45 s a step; at 0.39 s, 0.08 m let a few hard decelerations with side steps or
            turns reach 50-72 mm map error against 36 mm at 0.06 m).
        restart_change: the same for a step from or to length 0 (starting, stopping in place,
            restarting) [m]: the gait's nominal start and stop, 0.10 m.
        max_side: largest ``|side|`` [m].
        first_side_step: the steps from standing before this one (0-based) take no side
            step: the start-up transient with side steps and turns fell on the first step, and
            side steps on the second or third gave map errors of 47-184 mm (none above 31 mm
            from the fourth on; 48 starts).
        side_length: side steps only at ``|length| <= side_length`` [m] (fast side steps with
            turns fell, 1 run in 24), and only after a step of ``|length| <= side_length``:
            a side step right after a longer one slipped the stance foot and fell (the three
            MuJoCo falls of the planner sweeps, sessions 4-5, all alternated 0.145 m steps with
            ~0.09 m side steps of 0.08 m). 0.08, not 0.10: under adversarial in-limit
            commands (the patterns of ``python -m robot.stress``, an earlier version: held
            side steps with turns, spins and restarts, stop-and-go, extremes) side steps at
            0.09-0.10 m and the step after them held 16 of the 19 one-step map errors above
            40 mm in 45,583 steps, and 0.10 fell 3 times in 3,000 runs of 60 steps; at 0.08,
            0 falls in 3,000 fresh runs.
        side_turn: side steps only with ``|dphi| <= side_turn`` [rad]: with larger turns the
            one-step map error reached 37-38 mm (all other steps: 30 mm at most; 0.2 rad: 27 mm;
            9,600 held-out steps).
        settle_steps: a step's turn limit at its length binds the turns of this many steps
            before it too: a long step comes only after the turning has settled. Without it
            the stance foot yaw-slipped on 0.12-0.145 m steps taken within two steps of
            0.2-0.3 rad turns: 4 of 19,200 fresh steps (seeds 25-48) at 59-67 mm map error,
            9 of 39,200 (seeds 0-48) above 40 mm; a rule over the two steps before excludes
            4.5 % of random steps and covers all 4 (one step before: 2 of the 4).
        command_deadline: latest time after a touchdown [s] a command still sets the next
            footstep; later ones apply from the following touchdown on. The swing foot lifts
            after the double support (0.09 s), and the ZMP preview then sees the footstep
            late: accepted until 0.089 s, a command issued 0 / 0.02 / 0.04 / 0.06 / 0.08 s
            after the touchdown gave a one-step map error p99 of 17.6 / 20.0 / 23.1 / 23.1 /
            21.3 mm, max 24.7 / 24.8 / 23.8 / 25.1 / 28.7 mm (``stepsafe bench robot``,
            late_commands); 0.06 s keeps 0.03 s before the lift (with the 0.45 s gait 0 /
            0.06 / 0.09 s gave 18.0 / 18.8 / 20.5 mm p99).
    """

    max_turn: float = 0.3
    min_length: float = -0.07
    max_length: float = 0.145
    full_turn_length: float = 0.10
    fast_turn: float = 0.10
    max_length_change: float = 0.06
    restart_change: float = 0.10
    max_side: float = 0.08
    side_length: float = 0.08
    side_turn: float = 0.2
    command_deadline: float = 0.06
    first_side_step: int = 3
    settle_steps: int = 2

    def __post_init__(self) -> None:
        for name in (
            "max_turn",
            "max_length",
            "fast_turn",
            "max_length_change",
            "restart_change",
            "max_side",
            "side_length",
            "side_turn",
            "command_deadline",
        ):
            v = getattr(self, name)
            check(math.isfinite(v) and v > 0, f"StepLimits.{name}", v, "must be finite and > 0")
        check(
            math.isfinite(self.min_length) and self.min_length <= 0,
            "StepLimits.min_length",
            self.min_length,
            "must be finite and <= 0",
        )
        check(
            0 <= self.full_turn_length < self.max_length,
            "StepLimits.full_turn_length",
            self.full_turn_length,
            f"must be in [0, max_length = {self.max_length})",
        )
        check(
            isinstance(self.first_side_step, int) and 0 <= self.first_side_step <= 100,
            "StepLimits.first_side_step",
            self.first_side_step,
            "must be an integer in [0, 100]",
        )
        check(
            isinstance(self.settle_steps, int) and 0 <= self.settle_steps <= 10,
            "StepLimits.settle_steps",
            self.settle_steps,
            "must be an integer in [0, 10]",
        )
        check(
            self.fast_turn <= self.max_turn,
            "StepLimits.fast_turn",
            self.fast_turn,
            f"must be <= max_turn = {self.max_turn}",
        )

    def describe(self) -> list[str]:
        """One line per limit, ``name = value unit: meaning``, in :data:`LIMIT_FIELDS` order
        (what ``stepsafe scene check`` prints)."""
        return [
            f"{name} = {getattr(self, name)!r} {unit}: {meaning}"
            for name, (unit, meaning) in LIMIT_FIELDS.items()
        ]

    def turn_limit(self, length: float) -> float:
        """Largest ``|dphi|`` [rad] accepted with step length ``length`` [m]."""
        return float(self.turn_limits(np.asarray(length, dtype=float)))

    def turn_limits(self, length: np.ndarray) -> np.ndarray:
        """:meth:`turn_limit` of every step length in ``length`` (any shape) [m] -> [rad]."""
        full = self.full_turn_length
        frac = np.minimum(1.0, (length - full) / (self.max_length - full))
        fast = self.max_turn + frac * (self.fast_turn - self.max_turn)
        return np.where(length <= full, self.max_turn, fast)

    def longest_after(self, turns: Sequence[float]) -> float:
        """The longest step length [m] whose turn limit covers every one of the last
        ``settle_steps`` of ``turns`` (the commanded ``dphi`` of the steps before, most recent
        first) [rad]; ``max_length`` after none or straight ones."""
        worst = max((abs(t) for t in turns[: self.settle_steps]), default=0.0)
        if worst <= self.fast_turn:
            return self.max_length
        frac = (self.max_turn - worst) / (self.max_turn - self.fast_turn)
        return self.full_turn_length + max(0.0, frac) * (self.max_length - self.full_turn_length)

    def check(
        self,
        dphi: float,
        length: float,
        side: float,
        swing: Side,
        previous: float,
        *,
        step: int | None = None,
        turns: Sequence[float] = (),
    ) -> None:
        """Refuse (``ParameterError`` naming the limit) a command for the step whose swing foot
        is ``swing``, after a step of length ``previous`` [m]; ``step``: its index from
        standing (0 the first; ``None``: well after the start, see ``first_side_step``);
        ``turns``: the commanded ``dphi`` [rad] of the steps before, most recent first (the
        first ``settle_steps`` count)."""
        tol = 1e-9
        check(math.isfinite(dphi), "dphi", dphi, "must be finite or None")
        check(math.isfinite(length), "length", length, "must be finite")
        check(math.isfinite(side), "side", side, "must be finite")
        check(
            self.min_length - tol <= length <= self.max_length + tol,
            "length",
            length,
            f"must be in [min_length, max_length] = [{self.min_length}, {self.max_length}] m",
        )
        allowed = (
            max(self.max_length_change, self.restart_change)
            if abs(previous) <= tol or abs(length) <= tol
            else self.max_length_change
        )
        check(
            abs(length - previous) <= allowed + tol,
            "length",
            length,
            f"must be within {allowed:.4g} m of the previous step's {previous:.4g} m "
            f"(max_length_change = {self.max_length_change}, restart_change = "
            f"{self.restart_change} from or to length 0)",
        )
        turn = self.turn_limit(length)
        recent = [float(t) for t in turns[: self.settle_steps]]
        check(
            all(abs(t) <= turn + tol for t in recent),
            "length",
            length,
            f"must be at most {self.longest_after(recent):.4g} m after turns of "
            f"{', '.join(f'{t:.4g}' for t in recent)} rad (the turn limit at a step's length, "
            f"{turn:.4g} rad here, binds the settle_steps = {self.settle_steps} turns before it)",
        )
        check(
            abs(dphi) <= turn + tol,
            "dphi",
            dphi,
            f"must be within the turn limit {turn:.4g} rad at length {length:.4g} m "
            f"(max_turn = {self.max_turn} up to {self.full_turn_length} m, fast_turn = "
            f"{self.fast_turn} at {self.max_length} m)",
        )
        check(
            abs(side) <= self.max_side + tol,
            "side",
            side,
            f"must be within max_side = {self.max_side} m",
        )
        check(
            abs(side) <= tol or abs(length) <= self.side_length + tol,
            "side",
            side,
            f"must be 0 at length {length:.4g} m (side steps up to side_length = "
            f"{self.side_length} m)",
        )
        check(
            abs(side) <= tol or abs(previous) <= self.side_length + tol,
            "side",
            side,
            f"must be 0 after a step of {previous:.4g} m (side steps only after steps up to "
            f"side_length = {self.side_length} m)",
        )
        check(
            abs(side) <= tol or abs(dphi) <= self.side_turn + tol,
            "side",
            side,
            f"must be 0 with dphi = {dphi:.4g} rad (side steps with |dphi| up to side_turn = "
            f"{self.side_turn} rad)",
        )
        check(
            step is None or step >= self.first_side_step or abs(side) <= tol,
            "side",
            side,
            f"must be 0 on step {step} from standing (side steps from step "
            f"first_side_step = {self.first_side_step} on, 0 the first)",
        )
        outward = side <= tol if swing == "right" else side >= -tol
        check(
            outward,
            "side",
            side,
            f"must point towards the swing foot ({swing}: side {'<=' if swing == 'right' else '>='}"
            " 0), the legs never cross",
        )

    def side_allowed(self, length: float, previous: float, step: int | None = None) -> bool:
        """Whether a side step may come with a step of ``length`` [m] after one of
        ``previous`` [m], ``step`` steps from standing (0 the first; ``None``: well after the
        start): ``side_length`` and ``first_side_step``, as :meth:`check` applies them (the
        generators of commands ask this; the turn is ``side_turn``'s business)."""
        calm = abs(length) <= self.side_length and abs(previous) <= self.side_length
        return calm and (step is None or step >= self.first_side_step)

    def check_taken(self, length: float, turns: Sequence[float], name: str) -> None:
        """Refuse (``ParameterError``, ``name`` prefixing the field) a previous step the walker
        cannot have taken: ``length`` [m] outside ``[min_length, max_length]`` or a turn of
        ``turns`` [rad] beyond ``max_turn`` (a planner primed with one would find no command
        the walker takes after it: the horizon search's every sequence refused)."""
        tol = 1e-9
        check(
            math.isfinite(length) and self.min_length - tol <= length <= self.max_length + tol,
            f"{name} length",
            length,
            f"must be a step the walker takes, in [{self.min_length}, {self.max_length}] m",
        )
        check(
            all(math.isfinite(t) and abs(t) <= self.max_turn + tol for t in turns),
            f"{name} turns",
            tuple(turns),
            f"must be turns the walker takes, within max_turn = {self.max_turn} rad",
        )

    def check_turn(self, turn: float, name: str = "dphi") -> None:
        """Refuse a heading change ``|turn| > max_turn`` [rad], naming both numbers."""
        check(
            abs(turn) <= self.max_turn,
            name,
            turn,
            f"exceeds the walker's max_turn = {self.max_turn!r}",
        )

    def reachable(self, previous: float, target: float) -> float:
        """The step length [m] nearest ``target`` that may follow a step of ``previous`` [m]
        (``max_length_change``, ``restart_change`` from or to length 0): a fixed length is
        approached over a few steps from standing or a stop."""
        tol = 1e-9
        allowed = self.max_length_change
        restart = max(allowed, self.restart_change)
        if abs(target) <= tol and abs(previous) <= restart + tol:
            return 0.0  # a stop within restart_change
        if abs(previous) <= tol:
            allowed = restart
        # towards a stop from further away: max_length_change, as check() allows for a step
        # that is not itself length 0
        return min(previous + allowed, max(previous - allowed, target))

    def admit(self, config: PlannerConfig, name: str = "PlannerConfig") -> None:
        """Refuse planner parameters that let the planner plan steps the walker will not take
        (``config.dphi_max > max_turn``, a ``step_length`` outside ``[min_length,
        max_length]`` or whose turn limit is below ``dphi_max``); ``name`` prefixes the field
        in the message."""
        self.check_turn(config.dphi_max, f"{name}.dphi_max")
        length = config.step_length
        if length is None:
            return
        check(
            self.min_length <= length <= self.max_length,
            f"{name}.step_length",
            length,
            f"outside the walker's [min_length, max_length] = [{self.min_length}, "
            f"{self.max_length}] m",
        )
        turn = self.turn_limit(length)
        check(
            config.dphi_max <= turn + 1e-9,
            f"{name}.dphi_max",
            config.dphi_max,
            f"exceeds the walker's turn limit {turn:.4g} rad at step_length = {length!r} m",
        )
