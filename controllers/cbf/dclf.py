"""The discrete-time exponentially stabilizing control Lyapunov function (Definition 1, eq. 3-5).

``V(x) = x^T P x`` with ``P`` symmetric positive definite, so ``c1 |x|^2 <= V <= c2 |x|^2``
(eq. 3) holds with the extreme eigenvalues of P. For a control-affine step
``x+ = f(x) + g(x) u`` the CLF condition (4), ``dV + c3 |x|^2 <= 0``, is a convex quadratic in
``u`` (:meth:`QuadraticCLF.condition_row`).

The paper takes P from the discrete Lyapunov equation ``A^T P A - P = -Q`` (Section II-D). That
P is positive definite only when A is Schur stable; for the paper's own example (18) it is
indefinite (:func:`lyapunov_matrix`). stepsafe uses the DARE / LQR solution instead
(:func:`dare_matrix`), positive definite whenever (A, D) is stabilizable. See docs/fidelity.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from controllers.cbf.systems import System
from controllers.errors import check

Array = np.ndarray


@dataclass(frozen=True)
class QuadraticRow:
    """A quadratic function of the input, ``u^T Q u + q^T u + r`` with ``Q = L^T L``.

    Keeping the factor ``L`` (shape (k, m)) lets a solver write the quadratic term as a sum of
    squares, which is what cvxpy's DPP rules accept with ``L`` as a Parameter.

    Attributes:
        L: Factor of the Hessian, shape (k, m).
        q: Linear term, shape (m,).
        r: Constant term.
    """

    L: Array
    q: Array
    r: float

    @property
    def hessian(self) -> Array:
        """Hessian ``L^T L``, shape (m, m), positive semi-definite."""
        return self.L.T @ self.L

    def value(self, u: Array) -> float:
        """``u^T Q u + q^T u + r`` at ``u``, shape (m,)."""
        Lu = self.L @ np.atleast_1d(u)
        return float(Lu @ Lu + self.q @ np.atleast_1d(u) + self.r)


def lyapunov_matrix(A: Array, Q: Array) -> Array:
    """The P of the paper's Section II-D: solves ``A^T P A - P = -Q``, shape (n, n).

    Indefinite when A has eigenvalues on both sides of the unit circle, as in example (18).
    """
    # scipy solves a X a^T - X + q = 0; transposing A gives the paper's form.
    P = scipy.linalg.solve_discrete_lyapunov(np.asarray(A, float).T, np.asarray(Q, float))
    return 0.5 * (P + P.T)


def dare_matrix(A: Array, D: Array, Q: Array, R: Array) -> Array:
    """The LQR value matrix: solves the discrete algebraic Riccati equation, shape (n, n).

    ``P = A^T P A - A^T P D (R + D^T P D)^{-1} D^T P A + Q``. With the LQR gain the closed loop
    satisfies ``dV = -x^T (Q + K^T R K) x``, so the CLF condition (4) is feasible for any
    ``c3 <= lambda_min(Q)`` when the input is unbounded.
    """
    A = np.asarray(A, float)
    D = np.asarray(D, float).reshape(A.shape[0], -1)
    P = scipy.linalg.solve_discrete_are(A, D, np.asarray(Q, float), np.atleast_2d(R))
    return 0.5 * (P + P.T)


@dataclass(frozen=True)
class QuadraticCLF:
    """``V(x) = x^T P x`` with the exponential decrease rate ``c3`` of eq. (4).

    Attributes:
        P: Symmetric positive definite matrix, shape (n, n).
        c3: Decrease rate in ``dV + c3 |x|^2 <= 0``; must be positive.
    """

    P: Array
    c3: float

    def __post_init__(self) -> None:
        P = np.array(self.P, dtype=float)
        check(P.ndim == 2 and P.shape[0] == P.shape[1], "P", self.P, "expected a square matrix")
        check(bool(np.allclose(P, P.T, atol=1e-9)), "P", self.P, "expected a symmetric matrix")
        P = 0.5 * (P + P.T)
        eig_min = float(np.linalg.eigvalsh(P)[0])
        check(
            eig_min > 0,
            "min eigenvalue of P",
            round(eig_min, 6),
            "expected > 0 (P must be positive definite)",
        )
        check(np.isfinite(self.c3) and self.c3 > 0, "c3", self.c3, "expected c3 > 0")
        object.__setattr__(self, "P", P)
        object.__setattr__(self, "_S", np.linalg.cholesky(P).T)  # P = S^T S

    @classmethod
    def from_dare(
        cls, A: Array, D: Array, *, Q: Array | None = None, R: float | Array = 1.0, c3: float
    ) -> QuadraticCLF:
        """CLF with P from the DARE of (A, D); ``Q`` defaults to I, a scalar ``R`` means R I."""
        A = np.asarray(A, float)
        D = np.asarray(D, float).reshape(A.shape[0], -1)
        Q = np.eye(A.shape[0]) if Q is None else np.asarray(Q, float)
        R = np.asarray(R, float)
        R = R * np.eye(D.shape[1]) if R.ndim == 0 else R
        return cls(dare_matrix(A, D, Q, R), c3)

    def value(self, x: Array) -> float:
        """V(x) = x^T P x."""
        return float(x @ self.P @ x)

    def condition(self, x: Array, x_next: Array) -> float:
        """Left side of eq. (4): ``V(x_{k+1}) - V(x_k) + c3 |x_k|^2`` (<= 0 is satisfied)."""
        return self.value(x_next) - self.value(x) + self.c3 * float(x @ x)

    def condition_row(self, system: System, x: Array) -> QuadraticRow:
        """Eq. (4) as a quadratic in u: ``dV + c3 |x|^2 = u^T Q u + q^T u + r``.

        With ``x+ = f + G u``: ``Q = G^T P G``, ``q = 2 G^T P f``,
        ``r = f^T P f - x^T P x + c3 x^T x``. For f = A x this is the paper's (17) with
        ``q1 = 2 D^T P A x`` (the paper prints ``2 x^T A P D``, missing a transpose).
        """
        x = np.asarray(x, float)
        fx = system.drift(x)
        G = system.input_matrix(x)
        Pf = self.P @ fx
        return QuadraticRow(
            L=self._S @ G,
            q=2.0 * (G.T @ Pf),
            r=float(fx @ Pf - x @ self.P @ x + self.c3 * (x @ x)),
        )
