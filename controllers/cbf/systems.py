"""Discrete-time control systems ``x_{k+1} = f(x_k) + g(x_k) u_k`` (paper eq. 2).

Both classes expose the same interface: ``n`` and ``m`` (state and input sizes), ``drift(x)``
(f(x), shape (n,)), ``input_matrix(x)`` (g(x), shape (n, m)) and ``step(x, u)``. Controllers
only ever see that interface, so a linear and a nonlinear plant are interchangeable.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from controllers.errors import check

Array = np.ndarray


def _as_matrix(name: str, value: object) -> Array:
    arr = np.array(value, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    check(arr.ndim == 2, name, value, "expected a 2-D matrix")
    check(bool(np.all(np.isfinite(arr))), name, value, "expected finite entries")
    return arr


@dataclass(frozen=True)
class LinearSystem:
    """``x_{k+1} = A x_k + D u_k`` (paper Section II-D).

    Attributes:
        A: State matrix, shape (n, n).
        D: Input matrix, shape (n, m); a 1-D array is read as one column (m = 1).
    """

    A: Array
    D: Array

    def __post_init__(self) -> None:
        A = _as_matrix("A", self.A)
        D = _as_matrix("D", self.D)
        check(A.shape[0] == A.shape[1], "A", self.A, "expected a square matrix")
        check(D.shape[0] == A.shape[0], "D", self.D, f"expected {A.shape[0]} rows like A")
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "D", D)

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def m(self) -> int:
        return self.D.shape[1]

    def drift(self, x: Array) -> Array:
        """f(x) = A x, shape (n,)."""
        return self.A @ x

    def input_matrix(self, x: Array) -> Array:
        """g(x) = D, shape (n, m)."""
        return self.D

    def step(self, x: Array, u: Array) -> Array:
        """x_{k+1} = A x_k + D u_k, shape (n,)."""
        return self.A @ x + self.D @ np.atleast_1d(u)

    def jacobian(self, x: Array) -> Array:
        """d x_{k+1} / d x_k = A, shape (n, n)."""
        return self.A


@dataclass(frozen=True)
class ControlAffineSystem:
    """``x_{k+1} = f(x_k) + g(x_k) u_k`` with user-supplied f and g (paper eq. 2).

    Attributes:
        f: Drift, maps shape (n,) to (n,).
        g: Input matrix, maps shape (n,) to (n, m).
        n: State size.
        m: Input size.
        jacobian_f: Optional analytic df/dx, maps (n,) to (n, n); central differences otherwise.
    """

    f: Callable[[Array], Array]
    g: Callable[[Array], Array]
    n: int
    m: int
    jacobian_f: Callable[[Array], Array] | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        check(self.n >= 1, "n", self.n, "expected a positive state size")
        check(self.m >= 1, "m", self.m, "expected a positive input size")
        x = np.zeros(self.n)
        fx = np.asarray(self.f(x), dtype=float)
        gx = np.asarray(self.g(x), dtype=float)
        check(fx.shape == (self.n,), "f(0).shape", fx.shape, f"expected ({self.n},)")
        check(gx.shape == (self.n, self.m), "g(0).shape", gx.shape, f"expected {(self.n, self.m)}")

    def drift(self, x: Array) -> Array:
        """f(x), shape (n,)."""
        return np.asarray(self.f(x), dtype=float)

    def input_matrix(self, x: Array) -> Array:
        """g(x), shape (n, m)."""
        return np.asarray(self.g(x), dtype=float)

    def step(self, x: Array, u: Array) -> Array:
        """x_{k+1} = f(x_k) + g(x_k) u_k, shape (n,)."""
        return self.drift(x) + self.input_matrix(x) @ np.atleast_1d(u)

    def jacobian(self, x: Array, *, eps: float = 1e-6) -> Array:
        """df/dx at ``x``, shape (n, n): analytic if given, else central differences."""
        if self.jacobian_f is not None:
            return np.asarray(self.jacobian_f(x), dtype=float)
        x = np.asarray(x, dtype=float)
        J = np.empty((self.n, self.n))
        for i in range(self.n):
            e = np.zeros(self.n)
            e[i] = eps
            J[:, i] = (self.drift(x + e) - self.drift(x - e)) / (2 * eps)
        return J


System = LinearSystem | ControlAffineSystem
