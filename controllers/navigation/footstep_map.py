"""The footstep map the planner plans with (paper eqs. 25-26).

A :class:`Footstep` is a touchdown: where the new stance foot is, the walking heading, and which
foot it is. :class:`FootstepMap` predicts the next touchdown from the current one and the step
command: heading change ``dphi`` [rad], step length ``l`` [m] and side offset ``s`` [m]::

    phi_{k+1} = phi_k + heading_gain * dphi + heading_bias
    p_{k+1}   = p_k + R(phi_{k+1}) @ [step_length + length_gain (l - nominal_length),
                                      -/+ step_width + side_gain s]

(``-`` when the current stance foot is the left one: the next foot lands to its right). At the
nominal command ``l = nominal_length, s = 0`` it is the paper's heading-only map. The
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

from controllers.ranges import Range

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


MAP_RANGES: dict[str, Range] = {
    "step_length": Range(ge=0.0, le=10.0),  # [m]
    "step_width": Range(ge=0.0, le=10.0),  # [m]
    # [-]: below 1e-3 a commanded turn does nothing and the planner divides by it (clf.py).
    "heading_gain": Range(ge=1.0e-3, le=10.0),
    "heading_bias": Range(ge=-1.0, le=1.0),  # [rad/step]
    # [s]: a step shorter than 10 ms is no gait, and a duration / step_time steps run must stay
    # a bounded number of steps.
    "step_time": Range(ge=0.01, le=100.0),
    "error_bound": Range(ge=0.0, le=10.0),  # [m]
}
"""Allowed values of :class:`FootstepMap`'s fields (the scene format reads them too)."""

COMMAND_MAP_RANGES: dict[str, Range] = {
    "nominal_length": Range(ge=-1.0, le=10.0),  # [m] the commanded length step_length is at
    "length_gain": Range(ge=0.0, le=10.0),  # [-] advance per commanded length
    "side_gain": Range(ge=0.0, le=10.0),  # [-] lateral shift per commanded side offset
}
"""Allowed values of the map's step-length and side-step terms (identified on the biped; not
in the scene format yet: scenes command the nominal step)."""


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
        nominal_length: the commanded step length ``step_length`` was measured at [m].
        length_gain: realized forward advance per metre of commanded length [-].
        side_gain: realized lateral shift per metre of commanded side offset [-].
        source: where the numbers come from (``"kinematic"`` or an identification record).
    """

    step_length: float = 0.10
    step_width: float = 0.20
    heading_gain: float = 1.0
    heading_bias: float = 0.0
    step_time: float = 0.45
    error_bound: float = 0.0
    source: str = "kinematic"
    nominal_length: float = 0.10
    length_gain: float = 1.0
    side_gain: float = 1.0

    def __post_init__(self) -> None:
        for name, rng in (*MAP_RANGES.items(), *COMMAND_MAP_RANGES.items()):
            rng.check(f"FootstepMap.{name}", getattr(self, name))

    def with_(self, **changes: object) -> FootstepMap:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def at_length(self, length: float | None) -> FootstepMap:
        """This map with ``length`` [m] as its nominal command (``None``: this map): its
        ``next(step, dphi)`` is this map's ``next(step, dphi, length=length)``, so code that
        plans with the nominal step plans with ``length``."""
        if length is None:
            return self
        return self.with_(step_length=self.forward(length), nominal_length=length)

    def forward(self, length: float | None) -> float:
        """Predicted forward advance [m] for the commanded step ``length`` [m] (``None``:
        nominal)."""
        if length is None:
            return self.step_length
        return self.step_length + self.length_gain * (length - self.nominal_length)

    def offset(
        self, side: Side, stop: bool, length: float | None = None, lateral: float = 0.0
    ) -> np.ndarray:
        """(2,) the next footstep from stance foot ``side`` in the new heading frame [m]:
        ``[forward(length), -/+ step_width + side_gain * lateral]`` (forward 0 when ``stop``,
        stepping in place)."""
        base = -self.step_width if side == "left" else self.step_width
        return np.array([0.0 if stop else self.forward(length), base + self.side_gain * lateral])

    def next(
        self,
        step: Footstep,
        dphi: float,
        *,
        stop: bool = False,
        length: float | None = None,
        side: float = 0.0,
    ) -> Footstep:
        """The predicted next touchdown after commanding ``dphi`` [rad], step ``length`` [m]
        (``None``: nominal) and ``side`` offset [m] (eq. 25).

        ``stop=True`` is stepping in place: the heading is held and the foot lands beside the
        stance foot.
        """
        phi = step.heading if stop else step.heading + self.heading_gain * dphi + self.heading_bias
        p = step.position + _rot(phi) @ self.offset(step.side, stop, length, side)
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

    def affine(
        self,
        step: Footstep,
        dphi0: float = 0.0,
        *,
        length: float | None = None,
        side: float = 0.0,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Linearization of the next footstep position in ``dphi`` about ``dphi0`` (eq. 26),
        at the step ``length`` and ``side`` of :meth:`next`.

        Returns ``(c, g)``, both (2,) [m] and [m/rad], with
        ``p_{k+1}(dphi) ~= c + g * dphi``.
        """
        phi = step.heading + self.heading_gain * dphi0 + self.heading_bias
        o = self.offset(step.side, False, length, side)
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
