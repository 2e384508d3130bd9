"""Reference solver of eq. 30 with cvxpy + Clarabel: the barrier rows replaced by tangents.

``B_i(dphi) >= rhs_i`` is a convex function bounded below, which cvxpy rejects as non-DCP. Its
tangent at a point is an inner approximation (:func:`controllers.navigation.problem.tangent_rows`),
so the program with tangent rows is a convex QCQP whose solutions satisfy the true rows. The
tangents are taken at the box-clipped CLF minimizer and, with ``relinearize > 0``, again at each
solution (the previous solution stays feasible, so the objective never increases). One DPP
problem per obstacle count K is compiled once and re-solved with new parameter values.
"""

from __future__ import annotations

import time

import numpy as np

from controllers.errors import check
from controllers.navigation.exact import clf_minimizer
from controllers.navigation.problem import NavProblem, NavSolution, failed, solved, tangent_rows
from controllers.results import Status


class CvxpySolver:
    """Callable ``solver(problem) -> NavSolution`` holding one compiled DPP problem per K."""

    def __init__(self, *, relinearize: int = 0) -> None:
        check(relinearize >= 0, "CvxpySolver.relinearize", relinearize, "must be >= 0")
        self.relinearize = relinearize
        self._programs: dict[int, tuple] = {}

    def program(self, k: int) -> tuple:
        """The compiled problem for ``k`` barrier rows and its variables and parameters."""
        if k not in self._programs:
            import cvxpy as cp

            x, d = cp.Variable(), cp.Variable()
            e0, e1 = cp.Parameter(), cp.Parameter()
            bound, p, dmax = cp.Parameter(), cp.Parameter(nonneg=True), cp.Parameter()
            cons = [cp.square(e0 + e1 * x) - bound <= d, x <= dmax, -x <= dmax]
            slope = cp.Parameter(k) if k else None
            rows = cp.Parameter(k) if k else None
            if k:
                cons.append(cp.multiply(slope, x) >= rows)
            prob = cp.Problem(cp.Minimize(cp.square(x) + p * cp.square(d)), cons)
            assert prob.is_dpp()
            self._programs[k] = (prob, x, d, (e0, e1, bound, p, dmax, slope, rows))
        return self._programs[k]

    def __call__(self, problem: NavProblem) -> NavSolution:
        t0 = time.perf_counter()
        k = problem.n_barriers
        prob, x, _, (e0, e1, bound, p, dmax, slope, rows) = self.program(k)
        e0.value, e1.value = problem.clf.e0, problem.clf.e1
        bound.value, p.value, dmax.value = problem.clf.bound, problem.p, problem.dphi_max
        at = clf_minimizer(problem)
        best = None
        for _ in range(self.relinearize + 1):
            s, r = tangent_rows(problem, at)
            if k:
                slope.value, rows.value = s, r
            try:
                prob.solve(solver="CLARABEL")
            except Exception:  # cvxpy raises SolverError on numerical failure
                return failed(problem, Status.SOLVER_FAILURE, time.perf_counter() - t0)
            if prob.status in ("infeasible", "infeasible_inaccurate"):
                if best is None:
                    return failed(problem, Status.INFEASIBLE, time.perf_counter() - t0)
                break
            if prob.status not in ("optimal", "optimal_inaccurate") or x.value is None:
                return failed(problem, Status.SOLVER_FAILURE, time.perf_counter() - t0)
            best = (float(x.value), s, r)
            at = best[0]
        dphi, s, r = best
        active = s * dphi - r <= 1e-6 * (1.0 + np.abs(r))
        return solved(problem, dphi, active, time.perf_counter() - t0)
