"""The walker's foot as the planner sees it: a rectangular sole about the footstep point.

The numbers are the robot's (``robot.mjcf.foot_geometry`` reads them from ``robot/biped.xml``);
controllers import no robot, so the robot side hands a :class:`FootGeometry` over as data.
:data:`BIPED_FOOT` is the shipped biped's, the default of ``PlannerConfig.footprint``
(``tests/test_foot.py`` ties it to the MJCF).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.errors import check

_SIGNS = np.array([(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)])  # counter-clockwise


@dataclass(frozen=True)
class FootGeometry:
    """A box foot's sole, centred on the footstep point.

    Attributes:
        length: sole extent along the foot's yaw [m].
        width: sole extent across it [m].
    """

    length: float
    width: float

    def __post_init__(self) -> None:
        for name in ("length", "width"):
            value = getattr(self, name)
            check(0.0 < value < math.inf, f"FootGeometry.{name}", value, "must be finite and > 0")

    @property
    def radius(self) -> float:
        """Half-diagonal of the sole [m]: a disc of this radius about the footstep covers it."""
        return 0.5 * math.hypot(self.length, self.width)

    def local_corners(self) -> np.ndarray:
        """(4, 2) sole corners in the foot frame [m], counter-clockwise from the front left."""
        return _SIGNS * (0.5 * np.array([self.length, self.width]))

    def corners(self, x: float, y: float, yaw: float) -> np.ndarray:
        """(4, 2) corners [m] of the sole centred at ``(x, y)`` [m], yawed by ``yaw`` [rad]
        (counter-clockwise: a polygon)."""
        c, s = math.cos(yaw), math.sin(yaw)
        return self.local_corners() @ np.array([[c, s], [-s, c]]) + np.array([x, y])


BIPED_FOOT = FootGeometry(length=0.24, width=0.13)
"""The shipped biped's sole (``robot/biped.xml``'s foot box, half extents 0.12 x 0.065 m)."""
