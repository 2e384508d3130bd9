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


def wrap(angle: float) -> float:
    """``angle`` [rad] wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class PathClf:
    """D-CLF row for path following: ``dV + c3 V <= d`` (eq. 28, relaxed as in eq. 30).

    ``V = e^2 + heading_weight * psi^2``, ``psi`` the heading error to the path's direction of
    travel [rad]. ``heading_weight = 0`` is the paper's ``V = e^2``; a positive weight
    [m^2/rad^2] keeps authority when the robot walks across the path, where turning does not
    change ``e_{k+1}`` to first order and the paper's CLF cannot steer it back (see
    docs/fidelity.md).

    Attributes:
        c3: required decrease rate in [0, 1] [-].
        heading_weight: weight of the heading error [m^2/rad^2].
    """

    c3: float = 0.1
    heading_weight: float = 0.0

    def __post_init__(self) -> None:
        check(math.isfinite(self.c3) and 0.0 <= self.c3 <= 1.0, "PathClf.c3", self.c3, "in [0, 1]")
        check(
            math.isfinite(self.heading_weight) and self.heading_weight >= 0.0,
            "PathClf.heading_weight",
            self.heading_weight,
            "must be finite and >= 0",
        )

    def rows(self, step: Footstep, fmap: FootstepMap, tracker: PathTracker) -> ClfRow:
        """The row at stance ``step``; ``tracker`` must already be updated to this step.

        ``V_{k+1}(dphi) = (e0 + e1 dphi)^2 + w (psi0 + G dphi)^2`` is one square plus a
        constant, which is what :class:`ClfRow` holds.
        """
        now = tracker.locate(fmap.centre(step))
        c, g = centre_affine(fmap, step)
        nxt = tracker.locate(c)
        e0, e1 = float(nxt.error), float(nxt.gradient @ g)
        v_now = now.error**2
        w = self.heading_weight
        if w == 0.0:
            return ClfRow(e0, e1, (1.0 - self.c3) * v_now, float(now.error))
        psi_now = wrap(step.heading - now.heading)
        psi0 = wrap(step.heading + fmap.heading_bias - nxt.heading)
        gain = fmap.heading_gain
        v_now += w * psi_now**2
        a = e1 * e1 + w * gain * gain  # V_{k+1} = a x^2 + b x + cc
        b = 2.0 * (e0 * e1 + w * psi0 * gain)
        cc = e0 * e0 + w * psi0 * psi0
        root = math.sqrt(a)
        bound = (1.0 - self.c3) * v_now - (cc - b * b / (4.0 * a))
        return ClfRow(b / (2.0 * root), root, bound, float(now.error))
