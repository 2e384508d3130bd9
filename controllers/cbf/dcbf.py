"""Discrete-time control barrier functions on an affine safe set (paper eq. 6, 13, 15, 16).

Two barriers share the safe set ``S = {x : h(x) = H x + F >= 0}``:

* :class:`ExponentialCBF` (Proposition 4, Definition 4): ``B = h``, condition
  ``dB + gamma B >= 0`` with ``0 < gamma <= 1``. For a control-affine step it is affine in u.
* :class:`ReciprocalCBF` (Definitions 2-3): ``B = 1/h``, condition (13) ``dB - gamma / B <= 0``.
  Nonlinear in u, but for affine h and ``h(x_k) > 0`` it is exactly the affine row
  ``h_{k+1} >= h_k / (1 + gamma h_k^2)`` (:meth:`ReciprocalCBF.condition_row`).

Every barrier returns its condition as an :class:`AffineRow` ``q^T u + r <= 0``; the solvers
stack rows and never see which barrier produced them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.cbf.systems import System
from controllers.errors import check
from controllers.rates import check_gamma

Array = np.ndarray


@dataclass(frozen=True)
class AffineRow:
    """An affine constraint on the input, ``q^T u + r <= 0``.

    Attributes:
        q: Shape (m,).
        r: Constant term.
    """

    q: Array
    r: float

    def value(self, u: Array) -> float:
        """``q^T u + r`` at ``u``, shape (m,) (<= 0 is satisfied)."""
        return float(self.q @ np.atleast_1d(u) + self.r)


@dataclass(frozen=True)
class AffineSafeSet:
    """``h(x) = H x + F`` (eq. 15); the safe set is ``h >= 0`` (eq. 6).

    Attributes:
        H: Shape (n,) (the paper's 1 x n row).
        F: Offset.
    """

    H: Array
    F: float

    def __post_init__(self) -> None:
        H = np.array(self.H, dtype=float).reshape(-1)
        check(H.size >= 1 and bool(np.all(np.isfinite(H))), "H", self.H, "expected a finite row")
        check(bool(np.any(H != 0)), "H", self.H, "expected a nonzero row")
        check(np.isfinite(self.F), "F", self.F, "expected a finite offset")
        object.__setattr__(self, "H", H)
        object.__setattr__(self, "F", float(self.F))

    def h(self, x: Array) -> float:
        """h(x) = H x + F (>= 0 inside the safe set)."""
        return float(self.H @ x + self.F)

    def next_row(self, system: System, x: Array) -> AffineRow:
        """``h(x_{k+1})`` as an affine function of u: ``H g(x) u + (H f(x) + F)``."""
        check(system.n == self.H.size, "H", self.H, f"expected {system.n} entries (state size)")
        return AffineRow(
            q=self.H @ system.input_matrix(x), r=float(self.H @ system.drift(x) + self.F)
        )


@dataclass(frozen=True)
class ExponentialCBF:
    """Exponential D-CBF ``B = h`` (Proposition 4): ``B_{k+1} - B_k + gamma B_k >= 0``.

    Along any trajectory that satisfies it, ``B_k >= (1 - gamma)^k B_0``.

    Attributes:
        safe_set: The affine safe set ``h >= 0``.
        gamma: Decay rate, ``0 < gamma <= 1``.
    """

    safe_set: AffineSafeSet
    gamma: float

    def __post_init__(self) -> None:
        check_gamma(self.gamma)

    def barrier(self, x: Array) -> float:
        """B(x) = h(x)."""
        return self.safe_set.h(x)

    def condition(self, x: Array, x_next: Array) -> float:
        """``-(dB + gamma B)`` at the step ``x -> x_next`` (<= 0 is satisfied)."""
        return -(self.barrier(x_next) - (1.0 - self.gamma) * self.barrier(x))

    def condition_row(self, system: System, x: Array) -> AffineRow:
        """Definition 4 as ``q^T u + r <= 0``: ``q = -H g``, ``r = -(H f + F) + (1-gamma) h``.

        For f = A x: ``r = -H (A - (1 - gamma) I) x - gamma F``; the paper's (17) prints
        ``r2 = -H (A + (1 - gamma) I) x - (2 - gamma) F``, a sign slip (docs/fidelity.md).
        """
        nxt = self.safe_set.next_row(system, x)
        return AffineRow(q=-nxt.q, r=-nxt.r + (1.0 - self.gamma) * self.safe_set.h(x))


@dataclass(frozen=True)
class ReciprocalCBF:
    """Reciprocal D-CBF ``B = 1/h`` (Definitions 2-3): ``B_{k+1} - B_k - gamma / B_k <= 0``.

    Defined on the interior of the safe set only (``h > 0``).

    Attributes:
        safe_set: The affine safe set ``h >= 0``.
        gamma: Gain in eq. (13); the paper only asks ``gamma > 0``, stepsafe keeps the package-wide
            range ``0 < gamma <= 1``.
    """

    safe_set: AffineSafeSet
    gamma: float

    def __post_init__(self) -> None:
        check_gamma(self.gamma)

    def barrier(self, x: Array) -> float:
        """B(x) = 1 / h(x); +inf on or outside the boundary."""
        h = self.safe_set.h(x)
        return 1.0 / h if h > 0 else float("inf")

    def bound(self, x: Array) -> float:
        """The least admissible ``h_{k+1}``: ``1 / (1/h_k + gamma h_k) = h_k / (1 + gamma h_k^2)``.

        Requires ``h(x_k) > 0``.
        """
        h = self.safe_set.h(x)
        return h / (1.0 + self.gamma * h * h)

    def condition(self, x: Array, x_next: Array) -> float:
        """Eq. (13), ``1/h_{k+1} - 1/h_k - gamma h_k``, at the step ``x -> x_next``.

        +inf when ``h_{k+1} <= 0``: the raw expression is negative there, which would wrongly
        read as satisfied (the barrier is undefined outside S).
        """
        h, h_next = self.safe_set.h(x), self.safe_set.h(x_next)
        if h <= 0 or h_next <= 0:
            return float("inf")
        return 1.0 / h_next - 1.0 / h - self.gamma * h

    def condition_row(self, system: System, x: Array) -> AffineRow:
        """Eq. (13) exactly, as the affine row ``h_{k+1} >= h_k / (1 + gamma h_k^2)``.

        For ``h_{k+1} > 0`` and ``c = 1/h_k + gamma h_k > 0``: ``1/h_{k+1} <= c`` iff
        ``h_{k+1} >= 1/c``; the row also implies ``h_{k+1} > 0``.
        """
        h = self.safe_set.h(x)
        check(h > 0, "h(x)", h, "the reciprocal barrier needs x strictly inside the safe set")
        nxt = self.safe_set.next_row(system, x)
        return AffineRow(q=-nxt.q, r=-nxt.r + self.bound(x))


Barrier = ExponentialCBF | ReciprocalCBF
