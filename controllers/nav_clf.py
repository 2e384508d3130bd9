"""The path-following D-CLF row (paper eqs. 27-28), measured at the walking centre line.

``V(e) = e^2`` with ``e`` the path error (eq. 27, or the signed cross-track distance of a drawn
path). The stance foot alternates ``+-step_width / 2`` about the line the robot walks along, so
the error is taken at that centre line (:meth:`FootstepMap.centre`), not at the stance foot:
measured at the foot, a straight walk on the path would read as an error flipping sign every
step and the CLF would steer the robot into a zig-zag (a departure from eq. 27, recorded in
docs/fidelity.md). The next centre point is affine in ``dphi`` to first order, so ``e_{k+1}``
is too, and ``dV + c3 V`` is a convex quadratic in ``dphi``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.errors import check
from controllers.nav_problem import ClfRow
from controllers.paths import PathTracker
from robot.footstep_map import Footstep, FootstepMap

_J = np.array([[0.0, -1.0], [1.0, 0.0]])  # d R(phi) / d phi = J R(phi)


def centre_affine(
    fmap: FootstepMap, step: Footstep, dphi0: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Next centre-line point ``c + g dphi`` linearized about ``dphi0``: ``(c, g)``, (2,) each.

    The centre is the next footstep plus a rotated half-width offset, so its slope is the
    footstep's slope (eq. 26) plus the offset turned by ``J`` times the heading gain.
    """
    nxt = fmap.next(step, dphi0)
    centre = fmap.centre(nxt)
    _, g_foot = fmap.affine(step, dphi0)
    g = g_foot + fmap.heading_gain * (_J @ (centre - nxt.position))
    return centre - g * dphi0, g


@dataclass(frozen=True)
class PathClf:
    """D-CLF row for path following: ``dV + c3 V <= d`` with ``V = e^2`` (eq. 28, relaxed as
    in eq. 30). ``c3`` in [0, 1] is the required decrease rate [-]."""

    c3: float = 0.1

    def __post_init__(self) -> None:
        check(math.isfinite(self.c3) and 0.0 <= self.c3 <= 1.0, "PathClf.c3", self.c3, "in [0, 1]")

    def rows(self, step: Footstep, fmap: FootstepMap, tracker: PathTracker) -> ClfRow:
        """The row at stance ``step``; ``tracker`` must already be updated to this step."""
        now = tracker.locate(fmap.centre(step))
        c, g = centre_affine(fmap, step)
        nxt = tracker.locate(c)
        return ClfRow(
            e0=float(nxt.error),
            e1=float(nxt.gradient @ g),
            bound=(1.0 - self.c3) * now.error**2,
            error=float(now.error),
        )
