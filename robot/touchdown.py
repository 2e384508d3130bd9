"""What the biped reports when a foot lands: footstep k as measured in the simulation."""

from __future__ import annotations

from dataclasses import dataclass

from controllers.navigation.footstep_map import Footstep, Side


@dataclass(frozen=True)
class Touchdown:
    """Footstep k landed: its foot ``side`` is the new stance foot.

    Attributes:
        side: the foot that just landed.
        x, y: its sole centre [m] (measured).
        yaw: its yaw [rad] (measured).
        heading: the measured walking heading [rad]: the landed foot's yaw less the gait's
            left/right yaw offset, unwrapped.
        time: simulation time [s].
        step_index: k.
    """

    side: Side
    x: float
    y: float
    yaw: float
    heading: float
    time: float
    step_index: int

    @property
    def footstep(self) -> Footstep:
        return Footstep(self.x, self.y, self.heading, self.side)
