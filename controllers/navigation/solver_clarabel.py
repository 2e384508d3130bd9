"""Reference solver of eq. 30 through clarabel's Python API directly (no cvxpy).

The same tangent rows as :mod:`controllers.navigation.solver_cvxpy`. Variables ``(dphi, d)``; the
objective
``dphi^2 + p d^2`` is ``1/2 x^T P x`` with ``P = diag(2, 2p)``; the rows ``A x + s = b`` are the
box and the tangent rows (``s >= 0``) and the CLF row ``u^2 <= d + bound`` with
``u = e0 + e1 dphi`` as the second-order cone ``||(2u, d + bound - 1)|| <= d + bound + 1``.
"""

from __future__ import annotations

import time

import numpy as np

from controllers.navigation.exact import clf_minimizer
from controllers.navigation.problem import NavProblem, NavSolution, failed, solved, tangent_rows
from controllers.results import Status


class ClarabelSolver:
    """Callable ``solver(problem) -> NavSolution``; a fresh clarabel solver per call."""

    def __init__(self) -> None:
        import clarabel

        self._clarabel = clarabel
        self._settings = clarabel.DefaultSettings()
        self._settings.verbose = False

    def build(self, problem: NavProblem, dphi0: float) -> tuple:
        """``(P, q, A, b, cones)`` with the barrier rows linearized at ``dphi0`` [rad]."""
        from scipy import sparse

        cl = self._clarabel
        e0, e1, bound, _ = problem.clf
        slope, r = tangent_rows(problem, dphi0)
        k = len(slope)
        a = np.zeros((k + 5, 2))
        b = np.empty(k + 5)
        a[0, 0], a[1, 0] = 1.0, -1.0
        b[0] = b[1] = problem.dphi_max
        a[2 : 2 + k, 0] = -slope
        b[2 : 2 + k] = -r
        a[k + 2, 1], b[k + 2] = -1.0, bound + 1.0
        a[k + 3, 0], b[k + 3] = -2.0 * e1, 2.0 * e0
        a[k + 4, 1], b[k + 4] = -1.0, bound - 1.0
        p = sparse.csc_matrix(np.diag([2.0, 2.0 * problem.p]))
        cones = [cl.NonnegativeConeT(k + 2), cl.SecondOrderConeT(3)]
        return p, np.zeros(2), sparse.csc_matrix(a), b, cones

    def __call__(self, problem: NavProblem) -> NavSolution:
        t0 = time.perf_counter()
        at = clf_minimizer(problem)
        p, q, a, b, cones = self.build(problem, at)
        try:
            sol = self._clarabel.DefaultSolver(p, q, a, b, cones, self._settings).solve()
        except Exception:
            return failed(problem, Status.SOLVER_FAILURE, time.perf_counter() - t0)
        status = str(sol.status)
        if "Infeasible" in status:
            return failed(problem, Status.INFEASIBLE, time.perf_counter() - t0)
        if not status.endswith("Solved"):  # Solved or AlmostSolved
            return failed(problem, Status.SOLVER_FAILURE, time.perf_counter() - t0)
        dphi = float(sol.x[0])
        k = problem.n_barriers
        slack = b[2 : 2 + k] - a[2 : 2 + k] @ np.array(sol.x)
        active = slack <= 1e-6 * (1.0 + np.abs(b[2 : 2 + k]))
        return solved(problem, dphi, active, time.perf_counter() - t0)
