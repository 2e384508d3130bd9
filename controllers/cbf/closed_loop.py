"""Closed-loop rollouts: apply a controller's input at every step of its own system."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.cbf.program import CbfClfController, CbfClfResult
from controllers.errors import check


@dataclass(frozen=True)
class Trajectory:
    """A closed-loop run of K steps.

    Attributes:
        x: States x_0 .. x_K, shape (K + 1, n).
        results: The controller's result at x_0 .. x_{K-1}, length K.
    """

    x: np.ndarray
    results: tuple[CbfClfResult, ...]

    @property
    def u(self) -> np.ndarray:
        """Applied inputs, shape (K, m)."""
        return np.array([r.u for r in self.results])

    @property
    def d(self) -> np.ndarray:
        """CLF relaxations, shape (K,)."""
        return np.array([r.d for r in self.results])

    @property
    def statuses(self) -> list[str]:
        return [str(r.status) for r in self.results]

    @property
    def solve_times(self) -> np.ndarray:
        """Solver wall times [s], shape (K,)."""
        return np.array([r.solve_time for r in self.results])


def simulate(controller: CbfClfController, x0: np.ndarray, steps: int) -> Trajectory:
    """Run ``x_{k+1} = f(x_k) + g(x_k) u_k`` with ``u_k = controller.solve(x_k).u``."""
    check(steps >= 0, "steps", steps, "expected steps >= 0")
    x = np.asarray(x0, dtype=float)
    check(x.shape == (controller.system.n,), "x0", x0, f"expected shape ({controller.system.n},)")
    xs, results = [x], []
    for _ in range(steps):
        res = controller.solve(x)
        x = controller.system.step(x, res.u)
        xs.append(x)
        results.append(res)
    return Trajectory(np.array(xs), tuple(results))
