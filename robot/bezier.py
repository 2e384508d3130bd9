"""Bezier virtual constraints in the phase variable ``tau`` in [0, 1] (paper Section IV-B).

The desired outputs are ``y^d(tau, alpha) = sum_i alpha_i b_i(tau)`` with the Bernstein basis
``b_i(tau) = C(M, i) tau^i (1 - tau)^(M - i)``, and the end-of-step modification of eq. 22,
``y^b(tau, beta)``, is zero at ``tau = 0``, ``beta`` at ``tau = 1`` and has zero slope at both
ends, so a stride-level change ``beta`` reshapes only how a step ends, never how it starts.
"""

from __future__ import annotations

from math import comb

import numpy as np


def bernstein(tau: float | np.ndarray, degree: int) -> np.ndarray:
    """Bernstein basis ``b_i(tau)``, shape ``(*tau.shape, degree + 1)`` [-]."""
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)[..., None]
    i = np.arange(degree + 1)
    binom = np.array([comb(degree, k) for k in i], dtype=float)
    return binom * t**i * (1.0 - t) ** (degree - i)


def bezier(tau: float | np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """``y^d(tau, alpha)``: the Bezier polynomial with coefficients ``alpha`` (M + 1, ...)."""
    alpha = np.asarray(alpha, dtype=float)
    return np.tensordot(bernstein(tau, alpha.shape[0] - 1), alpha, axes=(-1, 0))


def bezier_rate(tau: float | np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """``d y^d / d tau``: degree M - 1, coefficients ``M (alpha_{i+1} - alpha_i)``."""
    alpha = np.asarray(alpha, dtype=float)
    degree = alpha.shape[0] - 1
    return bezier(tau, degree * np.diff(alpha, axis=0))


def fit_bezier(tau: np.ndarray, y: np.ndarray, degree: int) -> np.ndarray:
    """Least-squares coefficients ``alpha`` (degree + 1, ...) of samples ``y`` (N, ...) at
    ``tau`` (N,)."""
    basis = bernstein(np.asarray(tau, dtype=float), degree)
    y = np.asarray(y, dtype=float)
    flat = y.reshape(y.shape[0], -1)
    alpha, *_ = np.linalg.lstsq(basis, flat, rcond=None)
    return alpha.reshape((degree + 1, *y.shape[1:]))


# y^b's shape: degree 5 with alpha = (0, 0, 0, 1, 1, 1) is 10 t^3 - 15 t^4 + 6 t^5, zero value,
# slope and curvature at tau = 0 and value 1, zero slope and curvature at tau = 1.
_END_SHAPE = np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0])


def end_of_step(tau: float | np.ndarray, beta: np.ndarray | float) -> np.ndarray:
    """``y^b(tau, beta)`` of eq. 22: 0 at ``tau = 0``, ``beta`` at ``tau = 1``, flat at both
    ends; shape ``(*tau.shape, *beta.shape)``."""
    s = bezier(tau, _END_SHAPE)
    return np.multiply.outer(s, np.asarray(beta, dtype=float))


def end_of_step_scalar(tau: float) -> float:
    """The shape of ``y^b`` for ``beta = 1`` at a scalar ``tau`` (the gait's fast path) [-].

    Equal to ``bezier(tau, (0, 0, 0, 1, 1, 1))`` = 10 t^3 - 15 t^4 + 6 t^5.
    """
    t = min(1.0, max(0.0, tau))
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


# The swing-foot lift 16 (t (1 - t))^2 is the degree-4 Bezier with alpha = (0, 0, 16/6, 0, 0):
# b_2(t) = 6 t^2 (1 - t)^2. Apex 1 at t = 1/2, zero height and slope at lift-off and touchdown.
LIFT_ALPHA = np.array([0.0, 0.0, 16.0 / 6.0, 0.0, 0.0])


def lift_scalar(tau: float) -> float:
    """Swing height profile ``bezier(tau, LIFT_ALPHA)`` at a scalar ``tau`` [-]."""
    t = min(1.0, max(0.0, tau))
    u = t * (1.0 - t)
    return 16.0 * u * u
