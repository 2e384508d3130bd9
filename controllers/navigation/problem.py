"""The navigation program of one step (paper eq. 30) as plain coefficients, and its solution.

For the scalar heading change ``x = dphi`` [rad] and the CLF slack ``d``::

    minimize   x^2 + p d^2
    subject to (e0 + e1 x)^2 - bound <= d                      (D-CLF row, eq. 28)
               alpha_i x^2 + beta_i x + delta_i >= rhs_i       (D-CBF rows, one per obstacle)
               -dphi_max <= x <= dphi_max

:mod:`controllers.navigation.clf` and :mod:`controllers.navigation.barrier` build the rows;
:mod:`controllers.navigation.exact`, :mod:`controllers.navigation.solver_cvxpy` and
:mod:`controllers.navigation.solver_clarabel`
solve the same :class:`NavProblem`. Eliminating ``d = max(0, clf(x))`` leaves
``J(x) = x^2 + p max(0, clf(x))^2``, convex on all of R.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from controllers.results import Status


class ClfRow(NamedTuple):
    """The D-CLF row: ``dV + c3 V = (e0 + e1 dphi)^2 - bound`` (eq. 28).

    With ``V = e^2`` (the paper's): ``e0``, ``e1`` are the next error linearized in dphi [m],
    [m/rad], and ``bound = (1 - c3) e_k^2`` [m^2]. With a heading term in ``V`` the next
    ``V`` is still one square plus a constant, folded into ``bound`` (which may then be < 0).

    Attributes:
        e0: the square's value at ``dphi = 0`` [m].
        e1: its slope [m/rad].
        bound: ``(1 - c3) V_k`` minus the constant part of ``V_{k+1}`` [m^2].
        error: the current path error ``e_k`` [m].
    """

    e0: float
    e1: float
    bound: float
    error: float


class BarrierRows(NamedTuple):
    """The D-CBF rows ``B_i(p_{k+1}(dphi)) = alpha dphi^2 + beta dphi + delta >= rhs``.

    All (K,). ``rhs = (1 - gamma) B_i(p_k)``; ``alpha > 0`` (B is a convex quadratic in p and
    p_{k+1} is affine in dphi).
    """

    alpha: np.ndarray
    beta: np.ndarray
    delta: np.ndarray
    rhs: np.ndarray

    def margins(self, dphi: float | np.ndarray) -> np.ndarray:
        """(K,) ``B_i(p_{k+1}(dphi)) - rhs_i``: >= 0 where the row holds."""
        return (self.alpha * dphi + self.beta) * dphi + self.delta - self.rhs

    def tangent(self, dphi0: float) -> tuple[np.ndarray, np.ndarray]:
        """``(slope, bound)``, (K,) each: the tangent row ``slope dphi >= bound`` at ``dphi0``."""
        slope = 2.0 * self.alpha * dphi0 + self.beta
        return slope, slope * dphi0 - self.margins(dphi0)


class IntervalRows(Protocol):
    """Barrier rows that find their forbidden intervals themselves (the distance barrier's,
    :class:`controllers.navigation.distance_barrier.DistanceRows`; declared here so the
    program does not import the barrier that builds it)."""

    @property
    def rhs(self) -> np.ndarray:
        """(K,) right-hand sides [m]."""
        ...

    def margins(self, dphi: float | np.ndarray) -> np.ndarray:
        """(K,) left side minus ``rhs``: >= 0 where the row holds."""
        ...

    def tangent(self, dphi0: float) -> tuple[np.ndarray, np.ndarray]:
        """``(slope, bound)``, (K,) each: the tangent row ``slope dphi >= bound`` at ``dphi0``."""
        ...

    def forbidden(self) -> tuple[np.ndarray, np.ndarray]:
        """Open intervals ``(lo, hi)`` [rad] of ``dphi`` where a row fails, sorted by ``lo``."""
        ...


@dataclass(frozen=True)
class NavProblem:
    """One step's program (eq. 30); ``p`` weighs the slack [-], ``dphi_max`` [rad]."""

    clf: ClfRow
    barrier: BarrierRows | IntervalRows
    dphi_max: float
    p: float

    @property
    def n_barriers(self) -> int:
        return len(self.barrier.rhs)

    def clf_value(self, dphi: float | np.ndarray) -> np.ndarray:
        """``dV + c3 V`` at ``dphi`` [m^2]; the slack must be at least this."""
        e0, e1, bound, _ = self.clf
        return (e0 + e1 * np.asarray(dphi)) ** 2 - bound

    def objective(self, dphi: float | np.ndarray) -> np.ndarray:
        """``J(dphi) = dphi^2 + p max(0, clf(dphi))^2`` (the slack eliminated)."""
        d = np.maximum(self.clf_value(dphi), 0.0)
        return np.asarray(dphi) ** 2 + self.p * d**2

    def margins(self, dphi: float) -> np.ndarray:
        """(K,) ``B_i(p_{k+1}(dphi)) - rhs_i``: >= 0 where the D-CBF row holds."""
        return self.barrier.margins(dphi)


@dataclass(frozen=True)
class NavSolution:
    """What a solver returned for a :class:`NavProblem`.

    Attributes:
        dphi: heading change [rad] (NaN unless optimal).
        d: CLF slack [m^2].
        objective: ``dphi^2 + p d^2``.
        status: optimal / infeasible / solver_failure.
        active: (K,) bool, rows holding with equality at the solution (for the cvxpy and
            clarabel references: their tangent rows).
        solve_time: wall time of the solve alone [s].
    """

    dphi: float
    d: float
    objective: float
    status: Status
    active: np.ndarray
    solve_time: float


def failed(problem: NavProblem, status: Status, solve_time: float) -> NavSolution:
    """A solution carrying no input (infeasible or solver failure)."""
    nan = float("nan")
    return NavSolution(nan, nan, nan, status, np.zeros(problem.n_barriers, bool), solve_time)


def solved(problem: NavProblem, dphi: float, active: np.ndarray, solve_time: float) -> NavSolution:
    """An optimal solution at ``dphi`` [rad]: the slack is the CLF row's value (clipped at 0,
    its optimum for ``p > 0``), the objective that of eq. 30."""
    d = max(float(problem.clf_value(dphi)), 0.0)
    objective = dphi * dphi + problem.p * d * d
    return NavSolution(dphi, d, objective, Status.OPTIMAL, active, solve_time)


def tangent_rows(problem: NavProblem, dphi0: float) -> tuple[np.ndarray, np.ndarray]:
    """Tangents of the D-CBF rows at ``dphi0`` [rad]: ``slope_i dphi >= bound_i``, (K,) each.

    Each row's left side (eq. 29's quadratic or the distance barrier) is convex in ``dphi``,
    so it lies above its tangent and the tangent row is an inner (safe) approximation of the
    true row: whatever satisfies it satisfies the row.
    """
    return problem.barrier.tangent(dphi0)
