"""What the walker can do in one step, as the robot publishes it to the planner.

The planner's box ``|dphi| <= dphi_max`` (eq. 30, Remark 9) must lie within what the walker
takes: a footstep the robot will not take is not worth checking. The robot side publishes a
:class:`StepLimits` (``robot.gait_config.GaitConfig.limits``, ``robot.biped.Biped.limits``);
controllers import no robot, so it reaches the planner as data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from controllers.errors import check
from controllers.navigation.config import PlannerConfig


@dataclass(frozen=True)
class StepLimits:
    """The walker's per-step limits.

    Attributes:
        max_turn: largest heading change per step the walker accepts, either way [rad].

    Only turns are commanded today: the gait's forward step is its nominal ``step_length``
    (a range ``[l_min, l_max]`` with ``l_min = l_max``) and it takes no side step (maximum 0);
    fields for those belong here when the planner commands them.
    """

    max_turn: float

    def __post_init__(self) -> None:
        check(0.0 < self.max_turn < math.inf, "StepLimits.max_turn", self.max_turn, "must be > 0")

    def check_turn(self, turn: float, name: str = "dphi") -> None:
        """Refuse a heading change ``|turn| > max_turn`` [rad], naming both numbers."""
        check(
            abs(turn) <= self.max_turn,
            name,
            turn,
            f"exceeds the walker's max_turn = {self.max_turn!r}",
        )

    def admit(self, config: PlannerConfig, name: str = "PlannerConfig") -> None:
        """Refuse planner parameters that let the planner plan steps the walker will not take
        (``config.dphi_max > max_turn``); ``name`` prefixes the field in the message."""
        self.check_turn(config.dphi_max, f"{name}.dphi_max")
