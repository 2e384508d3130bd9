"""Solver paths for the CBF-CLF program (14) / (17), all on the same
:class:`~controllers.cbf.problem.CbfClfProgram`.

* :class:`CvxpyDppSolver`: cvxpy + Clarabel, compiled once with Parameters (DPP), re-solved
  per step by assigning parameter values.
* :class:`CvxpyRebuiltSolver`: the same program rebuilt from constants every step (baseline).
* :class:`ClarabelSolver`: the program handed to Clarabel's own API as a second-order cone
  program, skipping cvxpy.
* :class:`NlpSolver`: scipy SLSQP on the barrier's *raw* condition (the reciprocal barrier's
  eq. (13) as the paper solves it, a nonlinear program).
* :class:`Exact1DSolver`: for a scalar input, the exact minimizer by a safeguarded Newton method
  on the derivative of the convex 1-D objective (see :func:`minimize_scalar_program`).

Each solver returns a :class:`RawSolution`; :func:`controllers.cbf.program.finish` turns it into a
result (fallback, residuals). cvxpy, clarabel and scipy.optimize are imported lazily.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from controllers.cbf.dcbf import ExponentialCBF
from controllers.cbf.problem import CbfClfProgram
from controllers.cbf.scalar_program import minimize_scalar_program
from controllers.cbf.scaling import ScaledProgram, best_candidate, solve_rescaled
from controllers.results import Status

Array = np.ndarray
# Constraint violation accepted from a solver that reports an inaccurate optimum.
FEAS_TOL = 1e-7


@dataclass(frozen=True)
class RawSolution:
    """A solver's answer before fallback: status, input (shape (m,), None unless optimal)."""

    status: Status
    u: Array | None
    message: str = ""


def _feasible(program: CbfClfProgram, u: Array, tol: float = FEAS_TOL) -> bool:
    in_box = bool(np.all(u >= program.u_min - tol) and np.all(u <= program.u_max + tol))
    return in_box and (program.cbf is None or program.cbf.value(u) <= tol)


def _certified_infeasible(program: CbfClfProgram) -> bool:
    """True iff no input in the box satisfies the barrier row (it is affine: check its best)."""
    return program.cbf is not None and program.cbf.value(program.max_margin_input()) > 0


# Clarabel's stopping tolerances on the scaled program (defaults 1e-8): every datum and the
# optimal cost are O(1) there, so 1e-10 is reachable, and it is what agreement with the exact
# path to 1e-6 in u needs on programs whose u enters the cost with weight w_u << 1.
CLARABEL_TOLERANCES = {
    "tol_gap_abs": 1e-10,
    "tol_gap_rel": 1e-10,
    "tol_feas": 1e-10,
    "tol_infeas_abs": 1e-10,
    "tol_infeas_rel": 1e-10,
}


def _failure(program: CbfClfProgram, message: str) -> RawSolution:
    """A solver gave up: report infeasible if the box and barrier row certify it, else failure.

    Interior-point methods can hit their iteration limit on infeasible programs instead of
    detecting infeasibility; for one affine row the certificate is exact and cheap.
    """
    if _certified_infeasible(program):
        return RawSolution(Status.INFEASIBLE, None, f"{message} (certified infeasible)")
    return RawSolution(Status.SOLVER_FAILURE, None, message)


def _answer(program: CbfClfProgram, status: str, u: Array | None) -> RawSolution:
    """A conic solver's status (cvxpy's or Clarabel's names) and input as a RawSolution."""
    if status in ("optimal", "Solved"):
        return RawSolution(Status.OPTIMAL, u, status)
    if status in (
        "infeasible",
        "infeasible_inaccurate",
        "PrimalInfeasible",
        "AlmostPrimalInfeasible",
    ):
        return RawSolution(Status.INFEASIBLE, None, status)
    inaccurate = status == "optimal_inaccurate" or status.startswith("Almost")
    if inaccurate and u is not None and _feasible(program, u):
        return RawSolution(Status.OPTIMAL, u, status)
    return _failure(program, status)


def _formulate(cp, m: int, L, q, r, c_e, qb, rb, w, v_min, v_max, *, with_clf: bool = True):
    """The scaled program (:class:`ScaledProgram`) in cvxpy; DPP with any of the data Parameters.

    With ``p = 0`` the relaxation is free and the CLF row vacuous; it is left out
    (``with_clf=False``) because a free, costless ``d`` leaves interior-point methods unbounded.
    """
    v, e = cp.Variable(m), cp.Variable()
    constraints = [v >= v_min, v <= v_max]
    cost = w[0] * cp.sum_squares(v)
    if with_clf:
        constraints.append(cp.sum_squares(L @ v) + q @ v + r <= c_e * e)
        cost = cost + w[1] * cp.square(e)
    if qb is not None:
        constraints.append(qb @ v + rb <= 0)
    return cp.Problem(cp.Minimize(cost), constraints), v


def _solve_with_clarabel(problem, v, scaled: ScaledProgram, program: CbfClfProgram):
    """Solve a cvxpy formulation with Clarabel: (answer, last iterate), both in units of u.

    ``warm_start=False``: with warm starts cvxpy hands each call to the previous call's Clarabel
    solver through its data update (its solver cache), and the answer depended on what was
    solved before: unscaled, 62 of 192 settings gave ``solver_failure`` at x = (5.64, 32)
    right after a solve at (4.83, -5.54) and optimal from a fresh controller; none without.
    """
    import cvxpy as cp

    try:
        with warnings.catch_warnings():
            # "Solution may be inaccurate": _answer checks such answers itself.
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=cp.CLARABEL, warm_start=False, **CLARABEL_TOLERANCES)
    except cp.error.SolverError as exc:
        return _failure(program, str(exc)), None
    u = None if v.value is None else scaled.u(v.value)
    return _answer(program, str(problem.status), u), u


class CvxpyDppSolver:
    """cvxpy + Clarabel, compiled once per problem structure; parameters assigned per step.

    All scaled program data but the weights travel in one parameter vector ``theta`` (sliced
    into L, q, r, c_e, the barrier row and the bounds): assigning one cvxpy Parameter costs
    about as much as assigning seven, so packing them saves ~0.1-0.3 ms per step.
    """

    def __init__(self, *, n: int, m: int) -> None:
        self.n, self.m = n, m
        self._built: dict[tuple[bool, bool], tuple] = {}

    def _build(self, has_cbf: bool, with_clf: bool, k: int):
        import cvxpy as cp

        m = self.m
        sizes = {"L": k * m, "q": m, "r": 1, "c_e": 1, "qb": m if has_cbf else 0}
        sizes |= {"rb": int(has_cbf), "v_min": m, "v_max": m}
        theta = cp.Parameter(sum(sizes.values()))
        part, i = {}, 0
        for name, size in sizes.items():
            part[name] = theta[i : i + size]
            i += size
        w = cp.Parameter(2, nonneg=True)
        L = cp.reshape(part["L"], (k, m), order="C")
        problem, v = _formulate(
            cp, m, L, part["q"], part["r"][0], part["c_e"][0], part["qb"] if has_cbf else None,
            part["rb"][0] if has_cbf else None, w, part["v_min"], part["v_max"],
            with_clf=with_clf,
        )  # fmt: skip
        assert problem.is_dcp(dpp=True)
        return problem, v, theta, w

    def solve(self, program: CbfClfProgram) -> RawSolution:
        key = (program.cbf is not None, program.p > 0)
        if key not in self._built:
            self._built[key] = self._build(*key, program.clf.L.shape[0])
        problem, v, theta, w = self._built[key]

        def solve_scaled(sp: ScaledProgram):
            values = [sp.L.reshape(-1), sp.q, [sp.r, sp.c_e]]
            if sp.q_b is not None:
                values += [sp.q_b, [sp.r_b]]
            theta.value = np.concatenate([*values, sp.v_min, sp.v_max])
            w.value = np.array([sp.w_u, sp.w_d])
            return _solve_with_clarabel(problem, v, sp, program)

        return solve_rescaled(program, solve_scaled)


class CvxpyRebuiltSolver:
    """cvxpy + Clarabel with the problem rebuilt from constants every step (the baseline)."""

    def __init__(self, *, n: int, m: int) -> None:
        self.n, self.m = n, m

    def solve(self, program: CbfClfProgram) -> RawSolution:
        import cvxpy as cp

        def solve_scaled(sp: ScaledProgram):
            problem, v = _formulate(
                cp, self.m, sp.L, sp.q, sp.r, sp.c_e, sp.q_b, sp.r_b, [sp.w_u, sp.w_d],
                sp.v_min, sp.v_max, with_clf=sp.with_clf,
            )  # fmt: skip
            return _solve_with_clarabel(problem, v, sp, program)

        return solve_rescaled(program, solve_scaled)


class ClarabelSolver:
    """The scaled program (14) as a second-order cone program for Clarabel's API, z = (v, e).

    The CLF row ``|L v|^2 <= t`` with ``t = c_e e - q.v - r`` is the rotated cone written as the
    standard cone ``|(t - 1, 2 L v)| <= t + 1``; box and barrier rows go to the nonnegative cone.
    """

    def __init__(self, *, n: int, m: int) -> None:
        import clarabel
        import scipy.sparse as sp

        self.n, self.m = n, m
        self._clarabel, self._sp = clarabel, sp
        self._settings = clarabel.DefaultSettings()
        self._settings.verbose = False
        for name, value in CLARABEL_TOLERANCES.items():
            setattr(self._settings, name, value)

    def solve(self, program: CbfClfProgram) -> RawSolution:
        return solve_rescaled(program, lambda scaled: self._solve_scaled(scaled, program))

    def _solve_scaled(self, s: ScaledProgram, program: CbfClfProgram):
        clarabel, sp = self._clarabel, self._sp
        m, k = self.m, s.L.shape[0]
        eye = np.hstack([np.eye(m), np.zeros((m, 1))])
        rows = [eye, -eye]
        b = [s.v_max, -s.v_min]
        if s.q_b is not None:
            rows.append(np.append(s.q_b, 0.0)[None, :])
            b.append([-s.r_b])
        n_lin = sum(len(bi) for bi in b)
        cones = [clarabel.NonnegativeConeT(n_lin)]
        if s.with_clf:
            clf_row = np.append(s.q, -s.c_e)[None, :]
            rows += [clf_row, clf_row, np.hstack([-2.0 * s.L, np.zeros((k, 1))])]
            b += [[1.0 - s.r], [-1.0 - s.r], np.zeros(k)]
            cones.append(clarabel.SecondOrderConeT(k + 2))
        A = sp.csc_matrix(np.vstack(rows))
        P = sp.csc_matrix(np.diag(np.append(np.full(m, 2.0 * s.w_u), 2.0 * s.w_d)))
        try:
            solver = clarabel.DefaultSolver(
                P, np.zeros(m + 1), A, np.concatenate(b), cones, self._settings
            )
            sol = solver.solve()
        except Exception as exc:  # Clarabel raises plain exceptions from Rust
            return _failure(program, str(exc)), None
        u = s.u(np.asarray(sol.x[:m], float))
        return _answer(program, str(sol.status), u), u


class NlpSolver:
    """scipy SLSQP on the scaled program (14) with the barrier's raw condition (eq. 13).

    The reciprocal condition ``1/h_{k+1} <= c`` (``c = 1/h_k + gamma h_k``) is kept raw, only
    multiplied by ``1/c`` to read ``1/h' <= 1`` with ``h' = c h_{k+1}``. Outside the barrier's
    domain (``h' < 1/2``) ``1/h'`` is continued by its tangent, which keeps the constraint C^1
    and violated there, so SLSQP never mistakes ``h_{k+1} < 0`` (where the raw ``1/h`` is
    negative) for a safe step.
    """

    def __init__(self, *, n: int, m: int, ftol: float = 1e-12, maxiter: int = 200) -> None:
        self.n, self.m = n, m
        self.ftol, self.maxiter = ftol, maxiter

    def solve(self, program: CbfClfProgram) -> RawSolution:
        return solve_rescaled(program, lambda scaled: self._solve_scaled(scaled, program))

    def _solve_scaled(self, s: ScaledProgram, program: CbfClfProgram):
        from scipy.optimize import minimize

        m = self.m
        Q = s.L.T @ s.L
        constraints = []
        if s.with_clf:
            constraints.append(
                {
                    "type": "ineq",
                    "fun": lambda z: s.c_e * z[m] - (z[:m] @ Q @ z[:m] + s.q @ z[:m] + s.r),
                    "jac": lambda z: np.append(-(2.0 * Q @ z[:m] + s.q), s.c_e),
                }
            )
        if program.cbf is not None:
            constraints.append(self._barrier_constraint(s, program))
        bounds = [(lo, hi) for lo, hi in zip(s.v_min, s.v_max, strict=True)]
        best, best_cost, best_message, message, last = None, np.inf, "", "", None
        # Three starts: the cheapest candidate input (near the optimum when the relaxation
        # dominates the cost; from the other two alone SLSQP found its linearized constraints
        # incompatible on such a program), the input closest to zero and the one maximizing
        # h_{k+1} (feasible whenever anything is).
        starts = [best_candidate(program), np.clip(0.0, program.u_min, program.u_max)]
        starts.append(program.max_margin_input())
        for i, u0 in enumerate(starts):
            if any(np.array_equal(u0, other) for other in starts[:i]):
                continue
            res = minimize(
                lambda z: s.w_u * (z[:m] @ z[:m]) + s.w_d * z[m] ** 2,
                np.append(s.v(u0), s.e(u0, program)),
                jac=lambda z: np.append(2.0 * s.w_u * z[:m], 2.0 * s.w_d * z[m]),
                bounds=[*bounds, (None, None)],
                constraints=constraints,
                method="SLSQP",
                options={"ftol": self.ftol, "maxiter": self.maxiter},
            )
            message, u = res.message, s.u(res.x[:m])
            last = u if last is None else last
            ok = program.cbf_condition(u) <= FEAS_TOL and _feasible(program, u, 1e-6)
            # Exit mode 8 ("positive directional derivative in line search") is SLSQP
            # failing to improve a point, typically one already optimal to rounding; the
            # second start and the agreement tests guard against accepting a poor one.
            if res.status in (0, 8) and ok:
                c = program.objective(u, program.relaxation(u))
                if c < best_cost:
                    best, best_cost, best_message = u, c, message
        if best is not None:
            return RawSolution(Status.OPTIMAL, best, best_message), best
        return _failure(program, message), last

    def _barrier_constraint(self, s: ScaledProgram, program: CbfClfProgram) -> dict:
        m = self.m
        if isinstance(program.barrier, ExponentialCBF):
            return {
                "type": "ineq",
                "fun": lambda z: -(s.q_b @ z[:m] + s.r_b),
                "jac": lambda z: np.append(-s.q_b, 0.0),
            }
        h, gamma = program.h, program.barrier.gamma
        c = 1.0 / h + gamma * h  # raw (13): 1/h_{k+1} <= c, read as 1/h' <= 1, h' = c h_{k+1}
        a, b = c * s.s_u * program.h_next.q, c * program.h_next.r

        def inv(hn: float) -> tuple[float, float]:
            if hn >= 0.5:
                return 1.0 / hn, -1.0 / hn**2
            return 2.0 - 4.0 * (hn - 0.5), -4.0

        def fun(z):
            return 1.0 - inv(a @ z[:m] + b)[0]

        def jac(z):
            return np.append(-inv(a @ z[:m] + b)[1] * a, 0.0)

        return {"type": "ineq", "fun": fun, "jac": jac}


class Exact1DSolver:
    """The exact minimizer of program (14) for a scalar input (m = 1).

    The barrier row and the box leave an interval ``[lo, hi]`` of inputs (empty: infeasible);
    eliminating ``d = max(0, clf(u))`` leaves the convex 1-D problem of
    :func:`minimize_scalar_program`.
    """

    def __init__(self, *, n: int, m: int) -> None:
        from controllers.errors import check

        check(m == 1, "m", m, "the exact 1-D solver needs a scalar input (m = 1)")
        self.n, self.m = n, m

    def solve(self, program: CbfClfProgram) -> RawSolution:
        lo, hi = float(program.u_min[0]), float(program.u_max[0])
        if program.cbf is not None:
            qb, rb = float(program.cbf.q[0]), program.cbf.r
            if qb > 0.0:
                hi = min(hi, -rb / qb)
            elif qb < 0.0:
                lo = max(lo, -rb / qb)
            elif rb > 0.0:
                return RawSolution(Status.INFEASIBLE, None, "barrier row 0 u + r <= 0 with r > 0")
            if lo > hi:
                return RawSolution(Status.INFEASIBLE, None, f"empty interval [{lo:.6g}, {hi:.6g}]")
        L = program.clf.L[:, 0]
        a2 = float(L @ L)
        u = minimize_scalar_program(a2, float(program.clf.q[0]), program.clf.r, program.p, lo, hi)
        if not math.isfinite(u):
            return RawSolution(Status.SOLVER_FAILURE, None, "non-finite minimizer")
        return RawSolution(Status.OPTIMAL, np.array([u]), "exact")


SOLVERS = {
    "dpp": CvxpyDppSolver,
    "rebuilt": CvxpyRebuiltSolver,
    "clarabel": ClarabelSolver,
    "nlp": NlpSolver,
    "exact": Exact1DSolver,
}
