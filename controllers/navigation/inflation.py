"""How much the planner grows every obstacle, part by part [m]."""

from __future__ import annotations

from typing import NamedTuple

from controllers.navigation.config import PlannerConfig
from controllers.navigation.footstep_map import FootstepMap


class Inflation(NamedTuple):
    """The parts of the obstacle inflation [m].

    The ellipses the footsteps stay out of are grown by :attr:`total` (made to contain the
    Minkowski sum with a disc of that radius). With ``barrier_point="centre"`` the barriers are
    then taken on those grown again by :attr:`centre_offset` (half the step width; 0 with
    ``"foot"``), which is not part of the total.

    Attributes:
        footprint: radius covering the foot about the footstep point
            (``PlannerConfig.footprint``).
        map_error: the footstep map's error bound (``FootstepMap.error_bound``).
        margin: the user's safety margin (``PlannerConfig.margin``).
        centre_offset: the centre-line barrier's extra growth.
    """

    footprint: float
    map_error: float
    margin: float
    centre_offset: float

    @property
    def total(self) -> float:
        """``footprint + map_error + margin`` [m]."""
        return self.footprint + self.map_error + self.margin

    @classmethod
    def of(cls, config: PlannerConfig, footstep_map: FootstepMap) -> Inflation:
        """The inflation the planner with ``config`` applies on ``footstep_map``."""
        centre = 0.5 * footstep_map.step_width if config.barrier_point == "centre" else 0.0
        return cls(config.footprint, footstep_map.error_bound, config.margin, centre)
