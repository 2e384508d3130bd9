"""How much the planner grows every obstacle, part by part [m]."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

from controllers.navigation.config import PlannerConfig
from controllers.navigation.footprint import obstacle_speed
from controllers.navigation.footstep_map import FootstepMap
from controllers.navigation.obstacles import Obstacle


class Inflation(NamedTuple):
    """The parts of the obstacle inflation [m].

    Every footstep keeps a disc of radius :attr:`total` about it clear of the obstacles: with
    ``barrier="distance"`` exactly (``dist(p, E) >= total``), with ``"containment"`` by staying
    out of ellipses containing the Minkowski sum with that disc. With ``barrier_point="centre"``
    the barriers are then taken with :attr:`centre_offset` more (half the step width; 0 with
    ``"foot"``), and with ``barrier="distance"`` a moving obstacle's radius is grown by its
    speed x ``step_time`` (:attr:`motion`: the largest such), so that a footstep is clear of
    where the obstacle goes from the start of the step that places it to the end of the next.
    Neither is part of the total.

    Attributes:
        footprint: radius covering the foot about the footstep point
            (``PlannerConfig.footprint``).
        map_error: the footstep map's error bound (``FootstepMap.error_bound``).
        margin: the user's safety margin (``PlannerConfig.margin``).
        centre_offset: the centre-line barrier's extra growth.
        motion: the distance barrier's growth for the fastest moving obstacle (0 with
            ``barrier="containment"`` or no moving obstacle).
    """

    footprint: float
    map_error: float
    margin: float
    centre_offset: float
    motion: float = 0.0

    @property
    def total(self) -> float:
        """``footprint + map_error + margin`` [m]."""
        return self.footprint + self.map_error + self.margin

    @classmethod
    def of(
        cls,
        config: PlannerConfig,
        footstep_map: FootstepMap,
        obstacles: Sequence[Obstacle] = (),
    ) -> Inflation:
        """The inflation the planner with ``config`` applies on ``footstep_map`` among
        ``obstacles``."""
        centre = 0.5 * footstep_map.step_width if config.barrier_point == "centre" else 0.0
        motion = 0.0
        if config.barrier == "distance":
            speed = max((obstacle_speed(o) for o in obstacles), default=0.0)
            motion = footstep_map.step_time * speed
        return cls(config.footprint, footstep_map.error_bound, config.margin, centre, motion)

    def parts(self) -> dict[str, float]:
        """Every part and the total by name [m] (a trace summary's ``inflation_m``)."""
        return {**self._asdict(), "total": self.total}
