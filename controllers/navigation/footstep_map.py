"""The footstep map the planner plans with (paper eqs. 25-26).

A :class:`Footstep` is a touchdown: where the new stance foot is, the walking heading, and which
foot it is. :class:`FootstepMap` predicts the next touchdown from the current one and the
commanded heading change ``dphi``::

    phi_{k+1} = phi_k + heading_gain * dphi + heading_bias
    p_{k+1}   = p_k + R(phi_{k+1}) @ [step_length, -/+ step_width]

(``-`` when the current stance foot is the left one: the next foot lands to its right). The
parameters are identified from the MuJoCo closed loop (``robot.identify``); the defaults are the
nominal gait's, i.e. the purely kinematic map. ``affine`` gives the linearization in ``dphi``
used by the planner, the paper's ``p_{k+1} = A~ p_k + B~ dphi`` with ``A~ = I`` plus the affine
term and the left/right lateral offset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from controllers.errors import check

Side = Literal["left", "right"]


def other_side(side: Side) -> Side:
    return "right" if side == "left" else "left"


@dataclass(frozen=True)
class Footstep:
    """A touchdown: stance-foot position ``x, y`` [m], walking heading [rad], stance side."""

    x: float
    y: float
    heading: float
    side: Side

    @property
    def position(self) -> np.ndarray:
        """(2,) stance-foot position [m]."""
        return np.array([self.x, self.y])


def _rot(phi: float) -> np.ndarray:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class FootstepMap:
    """Touchdown-to-touchdown map of the closed-loop biped (eq. 25).

    Attributes:
        step_length: forward advance per step along the new heading [m].
        step_width: lateral distance between consecutive footsteps [m].
        heading_gain: realized heading change per commanded ``dphi`` [-].
        heading_bias: realized heading change at ``dphi = 0`` [rad/step].
        step_time: time between consecutive touchdowns [s].
        error_bound: largest measured distance between predicted and simulated footsteps [m];
            the planner inflates obstacles by it.
        source: where the numbers come from (``"kinematic"`` or an identification record).
    """

    step_length: float = 0.10
    step_width: float = 0.20
    heading_gain: float = 1.0
    heading_bias: float = 0.0
    step_time: float = 0.45
    error_bound: float = 0.0
    source: str = "kinematic"

    def __post_init__(self) -> None:
        for name in (
            "step_length",
            "step_width",
            "heading_gain",
            "heading_bias",
            "step_time",
            "error_bound",
        ):
            value = getattr(self, name)
            check(math.isfinite(value), f"FootstepMap.{name}", value, "must be finite")
        check(self.step_length >= 0.0, "FootstepMap.step_length", self.step_length, "must be >= 0")
        check(self.step_width >= 0.0, "FootstepMap.step_width", self.step_width, "must be >= 0")
        check(self.heading_gain > 0.0, "FootstepMap.heading_gain", self.heading_gain, "must be > 0")
        check(self.step_time > 0.0, "FootstepMap.step_time", self.step_time, "must be > 0")
        check(self.error_bound >= 0.0, "FootstepMap.error_bound", self.error_bound, "must be >= 0")

    def with_(self, **changes: object) -> FootstepMap:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def offset(self, side: Side, stop: bool) -> np.ndarray:
        """(2,) the next footstep from stance foot ``side`` in the new heading frame [m]:
        ``[step_length, -/+ step_width]`` (forward 0 when ``stop``, stepping in place)."""
        lateral = -self.step_width if side == "left" else self.step_width
        return np.array([0.0 if stop else self.step_length, lateral])

    def next(self, step: Footstep, dphi: float, *, stop: bool = False) -> Footstep:
        """The predicted next touchdown after commanding ``dphi`` [rad] (eq. 25).

        ``stop=True`` is stepping in place: the heading is held and the foot lands beside the
        stance foot.
        """
        phi = step.heading if stop else step.heading + self.heading_gain * dphi + self.heading_bias
        p = step.position + _rot(phi) @ self.offset(step.side, stop)
        return Footstep(float(p[0]), float(p[1]), float(phi), other_side(step.side))

    def turn_in_place(self, step: Footstep, dphi: float) -> Footstep:
        """The predicted touchdown of stepping in place while turning by ``dphi`` [rad].

        The foot lands beside the stance foot, ``step_width`` across the *new* heading
        ``phi + heading_gain * dphi`` (no ``heading_bias``: it was identified on forward
        steps), so the walking centre turns about the stance foot. ``dphi = 0`` is
        ``next(step, 0, stop=True)``.
        """
        phi = step.heading + self.heading_gain * dphi
        p = step.position + _rot(phi) @ self.offset(step.side, True)
        return Footstep(float(p[0]), float(p[1]), float(phi), other_side(step.side))

    def affine(self, step: Footstep, dphi0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Linearization of the next footstep position in ``dphi`` about ``dphi0`` (eq. 26).

        Returns ``(c, g)``, both (2,) [m] and [m/rad], with
        ``p_{k+1}(dphi) ~= c + g * dphi``.
        """
        phi = step.heading + self.heading_gain * dphi0 + self.heading_bias
        o = self.offset(step.side, False)
        r = _rot(phi)
        dr = np.array([[-r[1, 0], -r[0, 0]], [r[0, 0], -r[1, 0]]])  # d R / d phi
        g = self.heading_gain * (dr @ o)
        p0 = step.position + r @ o
        return p0 - g * dphi0, g

    def centre(self, step: Footstep) -> np.ndarray:
        """(2,) point on the walking centre line beside the stance foot [m]."""
        return step.position + _rot(step.heading) @ self.offset(step.side, True) * 0.5

    def rollout(self, step: Footstep, dphis: np.ndarray) -> list[Footstep]:
        """The touchdowns after commanding each of ``dphis`` (N,) [rad] in turn."""
        out = []
        for dphi in np.asarray(dphis, dtype=float):
            step = self.next(step, float(dphi))
            out.append(step)
        return out
