"""ZMP preview control of a linear inverted pendulum (Kajita et al., ICRA 2003).

The centre of mass at constant height ``z_c`` obeys the cart-table model with jerk input ``u``::

    x_{k+1} = A x_k + B u_k,   x = (c, c', c''),   p_k = C x_k = c - z_c / g c''

and the integral-augmented LQR (a discrete algebraic Riccati equation) plus a preview of the
future ZMP reference ``p^ref_{k+1..k+N}`` gives the jerk that makes the ZMP ``p`` track the
reference. x and y are independent with the same gains, so the state is a (3, 2) array.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from controllers.errors import check

GRAVITY = 9.81


@dataclass(frozen=True)
class PreviewConfig:
    """Preview controller options.

    Attributes:
        dt: sample time [s].
        com_height: constant CoM height ``z_c`` [m].
        horizon: preview length [s].
        q_error: weight on the integrated ZMP error.
        r_jerk: weight on the jerk input.
    """

    dt: float = 0.005
    com_height: float = 0.75
    horizon: float = 1.6
    q_error: float = 1.0
    r_jerk: float = 1e-6

    def __post_init__(self) -> None:
        check(self.dt > 0, "PreviewConfig.dt", self.dt, "must be > 0")
        check(self.com_height > 0, "PreviewConfig.com_height", self.com_height, "must be > 0")
        check(self.horizon >= self.dt, "PreviewConfig.horizon", self.horizon, "must be >= dt")
        check(self.q_error > 0, "PreviewConfig.q_error", self.q_error, "must be > 0")
        check(self.r_jerk > 0, "PreviewConfig.r_jerk", self.r_jerk, "must be > 0")


class ZmpPreview:
    """Integral-augmented ZMP preview controller with state ``(3, 2)`` (x and y columns)."""

    def __init__(self, config: PreviewConfig | None = None) -> None:
        self.config = cfg = config or PreviewConfig()
        dt = cfg.dt
        self.A = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        self.B = np.array([dt**3 / 6, dt * dt / 2, dt])
        self.C = np.array([1.0, 0.0, -cfg.com_height / GRAVITY])
        self.n_preview = round(cfg.horizon / dt)
        # Augmented system in increments: (e_k, dx_k) with e = p - p^ref.
        At = np.zeros((4, 4))
        At[0, 0] = 1.0
        At[0, 1:] = self.C @ self.A
        At[1:, 1:] = self.A
        Bt = np.concatenate([[self.C @ self.B], self.B])[:, None]
        Q = np.zeros((4, 4))
        Q[0, 0] = cfg.q_error
        R = np.array([[cfg.r_jerk]])
        P = scipy.linalg.solve_discrete_are(At, Bt, Q, R)
        S = np.linalg.inv(R + Bt.T @ P @ Bt)
        K = S @ Bt.T @ P @ At
        self.gain_integral = float(K[0, 0])
        self.gain_state = K[0, 1:].copy()
        # Preview gains G_p(j), j = 1..N (Katayama et al. 1985).
        Ac = At - Bt @ K
        I1 = np.array([[1.0], [0.0], [0.0], [0.0]])
        X = -Ac.T @ P @ I1
        gains = np.empty(self.n_preview)
        gains[0] = -self.gain_integral
        for j in range(1, self.n_preview):
            gains[j] = (S @ Bt.T @ X)[0, 0]
            X = Ac.T @ X
        self.gain_preview = gains
        self.state = np.zeros((3, 2))
        self.error_sum = np.zeros(2)

    def reset(self, com: np.ndarray) -> None:
        """Start at rest with the CoM (2,) [m] over the ZMP."""
        self.state = np.zeros((3, 2))
        self.state[0] = com
        self.error_sum = np.zeros(2)

    def zmp(self) -> np.ndarray:
        """(2,) current ZMP of the model [m]."""
        return self.C @ self.state

    def step(self, zmp_ref: np.ndarray) -> np.ndarray:
        """Advance one sample given the reference (N + 1, 2) for samples k..k+N [m].

        Returns the new (3, 2) state (CoM position, velocity, acceleration).
        """
        # Scalar arithmetic on the 3 x 2 state: numpy's per-call overhead dominated here.
        (c0, c1), (v0, v1), (a0, a1) = self.state.tolist()
        h = self.C[2]
        e0 = self.error_sum[0] + c0 + h * a0 - zmp_ref[0, 0]
        e1 = self.error_sum[1] + c1 + h * a1 - zmp_ref[0, 1]
        self.error_sum = np.array([e0, e1])
        p0, p1 = (self.gain_preview @ zmp_ref[1:]).tolist()
        gi, (gc, gv, ga) = self.gain_integral, self.gain_state.tolist()
        u0 = -gi * e0 - gc * c0 - gv * v0 - ga * a0 - p0
        u1 = -gi * e1 - gc * c1 - gv * v1 - ga * a1 - p1
        dt = self.config.dt
        b0, b1, b2 = dt**3 / 6, dt * dt / 2, dt
        self.state = np.array(
            [
                [c0 + dt * v0 + b1 * a0 + b0 * u0, c1 + dt * v1 + b1 * a1 + b0 * u1],
                [v0 + dt * a0 + b1 * u0, v1 + dt * a1 + b1 * u1],
                [a0 + b2 * u0, a1 + b2 * u1],
            ]
        )
        return self.state
