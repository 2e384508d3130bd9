"""The stride-to-stride (event-based) controller of paper Section IV-C, eqs. 21-24.

Poincare section: touchdown. Reduced state ``x_k = (e_k, s_k)`` with ``e_k`` the heading error
(measured walking heading minus the desired one) [rad] and ``s_k = sum_{j<=k} e_j`` its sum
[rad]; input ``beta_k`` the landing-yaw offset of the next footstep [rad], which the swing foot
realizes through the end-of-step term ``y^b(tau, beta)`` of eq. 22. Near the periodic gait the
map ``x_{k+1} = P(x_k, beta_k)`` (eq. 21) is ``e_{k+1} = a e_k + b beta_k + c`` and
``s_{k+1} = s_k + e_{k+1}``, so (eq. 23)

    A = [[a, 0], [a, 1]],   B = [[b], [b]].

``a`` and ``b`` come from central finite differences of the MuJoCo simulation
(:func:`linearize_stride_map`), ``K`` from the discrete algebraic Riccati equation (DLQR), and
``beta_k = -K x_k`` (eq. 24; the desired heading already carries the commanded ``dphi``, which
is the paper's ``x_d(dphi)``). The sum removes the steady turning bias of the servo-tracked
robot (it turns ~15 % more than commanded at 0.3 rad/step without it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from controllers.angles import wrap
from controllers.errors import check


@dataclass(frozen=True)
class StrideConfig:
    """DLQR weights and limits.

    Attributes:
        q_error: weight on the heading error ``e``.
        q_sum: weight on its running sum ``s``.
        r_beta: weight on the landing-yaw offset ``beta``.
        max_beta: saturation of ``|beta|`` [rad].
        max_sum: anti-windup bound on ``|s|`` [rad].
        foothold_gain: next-footstep shift per metre of capture-point error at touchdown [-].
        state_blend: fraction of the CoM state error the preview adopts at touchdown [-].
        dead_band: capture-point error below which neither correction acts [m].
    """

    q_error: float = 1.0
    q_sum: float = 0.05
    r_beta: float = 0.5
    max_beta: float = 0.25
    max_sum: float = 2.0
    foothold_gain: float = 0.5
    state_blend: float = 0.5
    dead_band: float = 0.03

    def __post_init__(self) -> None:
        for name in ("q_error", "q_sum", "r_beta", "max_beta", "max_sum"):
            v = getattr(self, name)
            check(math.isfinite(v) and v > 0, f"StrideConfig.{name}", v, "must be finite and > 0")
        check(
            0 <= self.dead_band <= 0.2,
            "StrideConfig.dead_band",
            self.dead_band,
            "must be in [0, 0.2]",
        )
        for name in ("foothold_gain", "state_blend"):
            v = getattr(self, name)
            check(0 <= v <= 1, f"StrideConfig.{name}", v, "must be in [0, 1]")


@dataclass(frozen=True)
class StrideModel:
    """Linearized touchdown-to-touchdown heading map (eq. 23) ``e' = a e + b beta + c``.

    Attributes:
        a: d e_{k+1} / d e_k [-].
        b: d e_{k+1} / d beta_k [-].
        c: e_{k+1} at e_k = beta_k = 0 [rad] (the turning bias the sum state removes).
        capture_offset: nominal capture-point error at touchdown (stance heading frame, y
            mirrored on right touchdowns) of the undisturbed gait [m].
        side_offset: landed-foot yaw minus walking heading on left touchdowns at the periodic
            gait (minus it on right ones) [rad]: the period-two fixed point ``x*``.
        source: how the numbers were obtained.
    """

    a: float = 1.0
    b: float = 1.0
    c: float = 0.0
    side_offset: float = 0.0
    capture_offset: tuple[float, float] = (0.0, 0.0)
    source: str = "nominal"

    def __post_init__(self) -> None:
        for name in ("a", "b", "c", "side_offset"):
            v = getattr(self, name)
            check(math.isfinite(v), f"StrideModel.{name}", v, "must be finite")
        check(abs(self.b) > 1e-3, "StrideModel.b", self.b, "must be nonzero (beta must act)")
        check(
            len(self.capture_offset) == 2 and all(math.isfinite(v) for v in self.capture_offset),
            "StrideModel.capture_offset",
            self.capture_offset,
            "must be two finite numbers [m]",
        )

    @property
    def A(self) -> np.ndarray:  # noqa: N802
        """(2, 2) state Jacobian of eq. 23."""
        return np.array([[self.a, 0.0], [self.a, 1.0]])

    @property
    def B(self) -> np.ndarray:  # noqa: N802
        """(2, 1) input Jacobian of eq. 23."""
        return np.array([[self.b], [self.b]])


def dlqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Discrete LQR gain ``K`` (m, n) minimizing sum x'Qx + u'Ru for x' = Ax + Bu (eq. 24)."""
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


class StrideController:
    """Event-based heading controller: call :meth:`touchdown` at each touchdown, then
    :meth:`landing_yaw` for the next footstep (idempotent until the next touchdown)."""

    def __init__(self, model: StrideModel | None = None, config: StrideConfig | None = None):
        self.model = model or StrideModel()
        self.config = cfg = config or StrideConfig()
        Q = np.diag([cfg.q_error, cfg.q_sum])
        R = np.array([[cfg.r_beta]])
        self.K = dlqr(self.model.A, self.model.B, Q, R)
        self.closed_loop = self.model.A - self.model.B @ self.K
        self.reset(0.0)

    @property
    def spectral_radius(self) -> float:
        """Largest |eigenvalue| of ``A - B K``: below 1 means Schur-stable."""
        return float(np.max(np.abs(np.linalg.eigvals(self.closed_loop))))

    def reset(self, heading: float) -> None:
        """Start with desired heading ``heading`` [rad] and no error."""
        self.desired = heading
        self.error = 0.0
        self.sum = 0.0
        self.forced_beta: float | None = None

    def touchdown(self, measured_heading: float, next_desired: float) -> None:
        """Poincare-section update: footstep k landed with ``measured_heading`` [rad] where the
        desired heading was ``next_desired`` [rad]."""
        self.desired = next_desired
        self.error = wrap(measured_heading - next_desired)
        bound = self.config.max_sum
        self.sum = min(bound, max(-bound, self.sum + self.error))

    def beta(self) -> float:
        """``beta_k = -K x_k`` (eq. 24), saturated [rad]; ``forced_beta`` overrides it (used
        by the finite differences of the open-loop map)."""
        if self.forced_beta is not None:
            return self.forced_beta
        raw = -float(self.K[0, 0] * self.error + self.K[0, 1] * self.sum)
        limit = self.config.max_beta
        return min(limit, max(-limit, raw))

    def state(self) -> tuple[float, float, float, float | None]:
        return (self.desired, self.error, self.sum, self.forced_beta)

    def set_state(self, state: tuple[float, float, float, float | None]) -> None:
        self.desired, self.error, self.sum, self.forced_beta = state
