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

from controllers.angles import wrap
from controllers.errors import check
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.paths import PathPoint, PathTracker
from controllers.navigation.problem import ClfRow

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


def walking_line_slope(fmap: FootstepMap, step: Footstep) -> np.ndarray:
    """(2,) slope [m/rad] of the next centre point in ``dphi`` along the walking line.

    The centre moves by ``step_length`` along the new heading plus a half-width lever arm that
    flips sign with the stance foot (:func:`centre_affine`). Over two steps the lever arms
    cancel; a one-step CLF that sees them turns the wrong way every other step when the robot
    walks across the path (docs/fidelity.md). This is the slope without them.
    """
    phi = step.heading + fmap.heading_bias
    return fmap.heading_gain * fmap.step_length * np.array([-math.sin(phi), math.cos(phi)])


def guidance_heading(path_heading: float, error: float, lookahead: float) -> float:
    """Line-of-sight heading ``psi_g = path_heading - atan(e / lookahead)`` [rad].

    The heading that aims at the path point ``lookahead`` [m] ahead of the closest one: it
    points *toward* the path from either side, and along it when ``e = 0``. An unbounded
    ``lookahead`` gives the path's own direction.
    """
    return path_heading - math.atan2(error, lookahead)


@dataclass(frozen=True)
class PathClf:
    """D-CLF row for path following: ``dV + c3 V <= d`` (eq. 28, relaxed as in eq. 30).

    ``V = e^2 + heading_weight * psi^2`` with ``psi = wrap(phi - psi_g(e))`` the heading error
    to the line-of-sight heading :func:`guidance_heading` [rad]. ``heading_weight = 0`` is the
    paper's ``V = e^2``. A positive weight [m^2/rad^2] keeps authority when the robot walks
    across the path, where turning does not change ``e_{k+1}`` to first order and the paper's
    CLF cannot steer it back; the line-of-sight heading makes that term pull toward the path
    rather than merely parallel to it (see docs/fidelity.md).

    Attributes:
        c3: required decrease rate in [0, 1] [-].
        heading_weight: weight of the heading error [m^2/rad^2].
        lookahead: line-of-sight distance ``ell`` [m]; ``math.inf`` is the path's direction.
    """

    c3: float = 0.1
    heading_weight: float = 0.0
    lookahead: float = math.inf

    def __post_init__(self) -> None:
        check(math.isfinite(self.c3) and 0.0 <= self.c3 <= 1.0, "PathClf.c3", self.c3, "in [0, 1]")
        check(
            math.isfinite(self.heading_weight) and self.heading_weight >= 0.0,
            "PathClf.heading_weight",
            self.heading_weight,
            "must be finite and >= 0",
        )
        check(self.lookahead > 0.0, "PathClf.lookahead", self.lookahead, "must be > 0")

    def heading_error(self, heading: float, here: PathPoint) -> float:
        """``psi = wrap(phi - psi_g)`` at a located path point [rad]."""
        return wrap(heading - guidance_heading(here.heading, here.error, self.lookahead))

    def value(self, step: Footstep, fmap: FootstepMap, here: PathPoint) -> float:
        """``V_k = e_k^2 + w psi_k^2`` at stance ``step`` located at ``here`` [m^2]."""
        if self.heading_weight == 0.0:
            return here.error**2
        return here.error**2 + self.heading_weight * self.heading_error(step.heading, here) ** 2

    def values(self, heading: np.ndarray, error: np.ndarray, path_heading: np.ndarray):
        """(n,) ``V = e^2 + w psi^2`` [m^2] at n states: headings [rad], path errors [m] and
        the path's headings where they are measured [rad] (:meth:`value`, vectorized)."""
        if self.heading_weight == 0.0:
            return error * error
        psi = wrap(heading - (path_heading - np.arctan2(error, self.lookahead)))
        return error * error + self.heading_weight * psi * psi

    def rows(
        self,
        step: Footstep,
        fmap: FootstepMap,
        tracker: PathTracker,
        *,
        centre: np.ndarray | None = None,
        line: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> ClfRow:
        """The row at stance ``step``; ``tracker`` must already be updated to this step.

        ``centre`` (``fmap.centre(step)``) and ``line`` (``centre_affine(fmap, step)``) may be
        passed when the caller has them already.

        ``V_{k+1}(dphi) = (e0 + e1 dphi)^2 + w (psi0 + s dphi)^2`` is one square plus a
        constant, which is what :class:`ClfRow` holds. With ``w > 0`` the error slope ``e1``
        is taken along the walking line (:func:`walking_line_slope`); with ``w = 0`` (the
        paper's form) at the next centre point itself. ``psi_{k+1}`` is linearized in dphi
        through the heading gain and, via ``psi_g(e_{k+1})``, through ``e1``:
        ``s = heading_gain + e1 ell / (ell^2 + e0^2)``.
        """
        now = tracker.locate(fmap.centre(step) if centre is None else centre)
        c, g = centre_affine(fmap, step) if line is None else line
        if self.heading_weight > 0.0:
            g = walking_line_slope(fmap, step)
        nxt = tracker.locate(c)
        e0, e1 = float(nxt.error), float(nxt.gradient @ g)
        v_now = self.value(step, fmap, now)
        w = self.heading_weight
        if w == 0.0:
            return ClfRow(e0, e1, (1.0 - self.c3) * v_now, float(now.error))
        ell = self.lookahead
        psi0 = self.heading_error(step.heading + fmap.heading_bias, nxt)
        slope = fmap.heading_gain
        if math.isfinite(ell):
            slope += e1 * ell / (ell * ell + e0 * e0)
        a = e1 * e1 + w * slope * slope  # V_{k+1} = a x^2 + b x + cc
        b = 2.0 * (e0 * e1 + w * psi0 * slope)
        cc = e0 * e0 + w * psi0 * psi0
        root = math.sqrt(a)
        bound = (1.0 - self.c3) * v_now - (cc - b * b / (4.0 * a))
        return ClfRow(b / (2.0 * root), root, bound, float(now.error))
