"""The CBF-CLF program (14) / (17) at one state, as data (every row a function of ``u``).

Built by :meth:`controllers.cbf.program.CbfClfController.build_problem` and read by the solvers
of :mod:`controllers.cbf.solvers`; apart from both so that neither imports the other's module
back.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.cbf.dcbf import AffineRow, Barrier, ExponentialCBF, ReciprocalCBF
from controllers.cbf.dclf import QuadraticRow

Array = np.ndarray


@dataclass(frozen=True)
class CbfClfProgram:
    """Program (14) at one state, as data: every row is a function of ``u`` only.

    Attributes:
        clf: The D-CLF row, ``dV + c3 |x|^2`` as a quadratic in u (constraint ``<= d``).
        cbf: The D-CBF row ``q^T u + r <= 0`` (convex form), or None without a barrier.
        h_next: ``h(x_{k+1}) = q^T u + r``, or None without a barrier.
        h: ``h(x_k)``.
        barrier: The barrier object (for its raw condition), or None.
        u_min: Shape (m,).
        u_max: Shape (m,).
        p: Relaxation weight.
    """

    clf: QuadraticRow
    cbf: AffineRow | None
    h_next: AffineRow | None
    h: float
    barrier: Barrier | None
    u_min: Array
    u_max: Array
    p: float

    @property
    def m(self) -> int:
        return self.u_min.size

    @property
    def defined(self) -> bool:
        """False when the reciprocal barrier is undefined at x_k (``h(x_k) <= 0``)."""
        return not (isinstance(self.barrier, ReciprocalCBF) and self.h <= 0)

    def relaxation(self, u: Array) -> float:
        """The smallest admissible ``d`` for input ``u``: ``max(0, dV + c3 |x|^2)``."""
        return max(0.0, self.clf.value(u))

    def objective(self, u: Array, d: float) -> float:
        """``u^T u + p d^2``."""
        u = np.atleast_1d(u)
        return float(u @ u + self.p * d * d)

    def cbf_condition(self, u: Array) -> float:
        """The barrier's own condition at ``u`` (<= 0 satisfied); the raw eq. (13) if reciprocal."""
        if self.barrier is None:
            return -np.inf
        if isinstance(self.barrier, ExponentialCBF):
            return self.cbf.value(u)
        h_next = self.h_next.value(u)
        if self.h <= 0 or h_next <= 0:
            return np.inf
        return 1.0 / h_next - 1.0 / self.h - self.barrier.gamma * self.h

    def max_margin_input(self) -> Array:
        """The fallback: ``argmin q_b^T u`` over the box (maximizes ``h(x_{k+1})``), shape (m,).

        Both barrier rows have ``q_b = -H g(x)``, so this is also the input that maximizes the
        next barrier margin; coordinates with ``q_b = 0`` take the point of the box closest to 0.
        """
        zero = np.clip(0.0, self.u_min, self.u_max)
        if self.h_next is None:
            return zero
        q = self.h_next.q
        return np.where(q > 0, self.u_max, np.where(q < 0, self.u_min, zero))
