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


def _from_cvxpy(problem, u, program: CbfClfProgram) -> RawSolution:
    import cvxpy as cp

    status = problem.status
    if status == cp.OPTIMAL:
        return RawSolution(Status.OPTIMAL, np.asarray(u.value, float).reshape(-1), status)
    if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
        return RawSolution(Status.INFEASIBLE, None, status)
    if status == cp.OPTIMAL_INACCURATE and u.value is not None:
        u_val = np.asarray(u.value, float).reshape(-1)
        if _feasible(program, u_val):
            return RawSolution(Status.OPTIMAL, u_val, status)
    return _failure(program, str(status))


def _failure(program: CbfClfProgram, message: str) -> RawSolution:
    """A solver gave up: report infeasible if the box and barrier row certify it, else failure.

    Interior-point methods can hit their iteration limit on infeasible programs instead of
    detecting infeasibility; for one affine row the certificate is exact and cheap.
    """
    if _certified_infeasible(program):
        return RawSolution(Status.INFEASIBLE, None, f"{message} (certified infeasible)")
    return RawSolution(Status.SOLVER_FAILURE, None, message)


def _scaled_clf(program: CbfClfProgram) -> tuple[Array, Array, float, float]:
    """The CLF row and weight with ``d = sigma d'``, ``sigma = 1 + |r|``: (L, q, r, p) scaled.

    ``|L u|^2 + q.u + r <= sigma d'`` divided by sigma, cost ``p sigma^2 d'^2``: the same
    program with the row of order 1. Far from the origin r reaches 1e4, and unscaled, Clarabel
    through cvxpy returned inputs 6e-5 off the exact optimum; scaled, 3e-8.
    """
    clf = program.clf
    sigma = 1.0 + abs(clf.r)
    return clf.L / math.sqrt(sigma), clf.q / sigma, clf.r / sigma, program.p * sigma * sigma


def _formulate(cp, m: int, L, q, r, qb, rb, p, u_min, u_max, *, with_clf: bool = True):
    """Program (14) in cvxpy: ``|L u|^2 + q.u + r <= d`` keeps DPP with L a Parameter.

    With ``p = 0`` the relaxation is free and the CLF row vacuous; it is left out
    (``with_clf=False``) because a free, costless ``d`` leaves interior-point methods unbounded.
    """
    u, d = cp.Variable(m), cp.Variable()
    constraints = [u >= u_min, u <= u_max]
    cost = cp.sum_squares(u)
    if with_clf:
        constraints.append(cp.sum_squares(L @ u) + q @ u + r <= d)
        cost = cost + p * cp.square(d)
    if qb is not None:
        constraints.append(qb @ u + rb <= 0)
    return cp.Problem(cp.Minimize(cost), constraints), u


def _solve_with_clarabel(problem, u, program: CbfClfProgram) -> RawSolution:
    """Solve a cvxpy formulation of ``program`` with Clarabel; a solver error is a failure."""
    import cvxpy as cp

    try:
        with warnings.catch_warnings():
            # "Solution may be inaccurate": _from_cvxpy checks such answers itself.
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exc:
        return _failure(program, str(exc))
    return _from_cvxpy(problem, u, program)


class CvxpyDppSolver:
    """cvxpy + Clarabel, compiled once per problem structure; parameters assigned per step.

    All program data but ``p`` travel in one parameter vector ``theta`` (sliced into L, q, r,
    the barrier row and the bounds): assigning one cvxpy Parameter costs about as much as
    assigning seven, so packing them saves ~0.1-0.3 ms per step.
    """

    def __init__(self, *, n: int, m: int) -> None:
        self.n, self.m = n, m
        self._built: dict[tuple[bool, bool], tuple] = {}

    def _build(self, has_cbf: bool, with_clf: bool, k: int):
        import cvxpy as cp

        m = self.m
        sizes = {"L": k * m, "q": m, "r": 1, "qb": m if has_cbf else 0, "rb": int(has_cbf)}
        sizes |= {"u_min": m, "u_max": m}
        theta = cp.Parameter(sum(sizes.values()))
        part, i = {}, 0
        for name, size in sizes.items():
            part[name] = theta[i : i + size]
            i += size
        p = cp.Parameter(nonneg=True)
        L = cp.reshape(part["L"], (k, m), order="C")
        problem, u = _formulate(
            cp, m, L, part["q"], part["r"][0], part["qb"] if has_cbf else None,
            part["rb"][0] if has_cbf else None, p, part["u_min"], part["u_max"],
            with_clf=with_clf,
        )  # fmt: skip
        assert problem.is_dcp(dpp=True)
        return problem, u, theta, p

    def solve(self, program: CbfClfProgram) -> RawSolution:

        key = (program.cbf is not None, program.p > 0)
        if key not in self._built:
            self._built[key] = self._build(*key, program.clf.L.shape[0])
        problem, u, theta, p = self._built[key]
        L, q, r, p_scaled = _scaled_clf(program)
        values = [L.reshape(-1), q, [r]]
        if program.cbf is not None:
            values += [program.cbf.q, [program.cbf.r]]
        theta.value = np.concatenate([*values, program.u_min, program.u_max])
        p.value = p_scaled
        return _solve_with_clarabel(problem, u, program)


class CvxpyRebuiltSolver:
    """cvxpy + Clarabel with the problem rebuilt from constants every step (the baseline)."""

    def __init__(self, *, n: int, m: int) -> None:
        self.n, self.m = n, m

    def solve(self, program: CbfClfProgram) -> RawSolution:
        import cvxpy as cp

        cbf = program.cbf
        L, q, r, p = _scaled_clf(program)
        problem, u = _formulate(
            cp, self.m, L, q, r, None if cbf is None else cbf.q, None if cbf is None else cbf.r,
            p, program.u_min, program.u_max, with_clf=program.p > 0,
        )  # fmt: skip
        return _solve_with_clarabel(problem, u, program)


class ClarabelSolver:
    """Program (14) as a second-order cone program for Clarabel's API, z = (u, d).

    The CLF row ``|L u|^2 <= t`` with ``t = d - q.u - r`` is the rotated cone written as the
    standard cone ``|(t - 1, 2 L u)| <= t + 1``; box and barrier rows go to the nonnegative cone.
    The CLF row is scaled as in the cvxpy paths (:func:`_scaled_clf`); unscaled, Clarabel hit
    its iteration limit on some well-posed instances with ``|r| ~ 25``.
    """

    def __init__(self, *, n: int, m: int) -> None:
        import clarabel
        import scipy.sparse as sp

        self.n, self.m = n, m
        self._clarabel, self._sp = clarabel, sp
        self._settings = clarabel.DefaultSettings()
        self._settings.verbose = False

    def solve(self, program: CbfClfProgram) -> RawSolution:
        clarabel, sp = self._clarabel, self._sp
        m = self.m
        L, q, r, p = _scaled_clf(program)
        k = L.shape[0]
        eye = np.hstack([np.eye(m), np.zeros((m, 1))])
        rows = [eye, -eye]
        b = [program.u_max, -program.u_min]
        if program.cbf is not None:
            rows.append(np.append(program.cbf.q, 0.0)[None, :])
            b.append([-program.cbf.r])
        n_lin = sum(len(bi) for bi in b)
        cones = [clarabel.NonnegativeConeT(n_lin)]
        if program.p > 0:  # with p = 0 the CLF row is vacuous (d is free and costless)
            clf_row = np.append(q, -1.0)[None, :]
            rows += [clf_row, clf_row, np.hstack([-2.0 * L, np.zeros((k, 1))])]
            b += [[1.0 - r], [-1.0 - r], np.zeros(k)]
            cones.append(clarabel.SecondOrderConeT(k + 2))
        A = sp.csc_matrix(np.vstack(rows))
        P = sp.csc_matrix(np.diag(np.append(np.full(m, 2.0), 2.0 * p)))
        try:
            solver = clarabel.DefaultSolver(
                P, np.zeros(m + 1), A, np.concatenate(b), cones, self._settings
            )
            sol = solver.solve()
        except Exception as exc:  # Clarabel raises plain exceptions from Rust
            return _failure(program, str(exc))
        status = str(sol.status)
        u = np.asarray(sol.x[:m], float)
        if status == "Solved":
            return RawSolution(Status.OPTIMAL, u, status)
        if status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
            return RawSolution(Status.INFEASIBLE, None, status)
        if status.startswith("Almost") and _feasible(program, u):
            return RawSolution(Status.OPTIMAL, u, status)
        return _failure(program, status)


class NlpSolver:
    """scipy SLSQP on program (14) with the barrier's raw condition (eq. 13 for reciprocal).

    Outside the barrier's domain (``h_{k+1}`` below half the admissible bound) ``1/h_{k+1}`` is
    continued by its tangent, which keeps the constraint C^1 and violated there, so SLSQP never
    mistakes ``h_{k+1} < 0`` (where the raw ``1/h`` is negative) for a safe step.
    """

    def __init__(self, *, n: int, m: int, ftol: float = 1e-12, maxiter: int = 200) -> None:
        self.n, self.m = n, m
        self.ftol, self.maxiter = ftol, maxiter

    def solve(self, program: CbfClfProgram) -> RawSolution:
        from scipy.optimize import minimize

        m, p = self.m, program.p
        L, q, r = program.clf.L, program.clf.q, program.clf.r
        Q = L.T @ L
        sc = 1.0 / (1.0 + abs(r))  # the CLF row's terms cancel at the optimum: scale it to O(1)
        constraints = []
        if p > 0:  # with p = 0 the CLF row is vacuous (d is free and costless)
            constraints.append(
                {
                    "type": "ineq",
                    "fun": lambda z: sc * (z[m] - (z[:m] @ Q @ z[:m] + q @ z[:m] + r)),
                    "jac": lambda z: sc * np.append(-(2.0 * Q @ z[:m] + q), 1.0),
                }
            )
        if program.cbf is not None:
            constraints.append(self._barrier_constraint(program))
        bounds = [(lo, hi) for lo, hi in zip(program.u_min, program.u_max, strict=True)]
        best, best_cost, message = None, np.inf, ""
        # Two starts: the input closest to zero, and the one maximizing h_{k+1} (feasible
        # whenever anything is).
        for u0 in (np.clip(0.0, program.u_min, program.u_max), program.max_margin_input()):
            z = np.append(u0, program.relaxation(u0))
            # SLSQP stalls on costs of order 1e5, which a large relaxation d reaches easily, and
            # its ftol is absolute: scale the cost by its value at the start, then restart from
            # the answer with the cost scaled by its value there, until the answer repeats.
            for _ in range(3):
                s = 1.0 / (1.0 + program.objective(z[:m], z[m]))
                res = minimize(
                    lambda z, s=s: s * (z[:m] @ z[:m] + p * z[m] ** 2),
                    z,
                    jac=lambda z, s=s: s * np.append(2.0 * z[:m], 2.0 * p * z[m]),
                    bounds=[*bounds, (None, None)],
                    constraints=constraints,
                    method="SLSQP",
                    options={"ftol": self.ftol, "maxiter": self.maxiter},
                )
                message = res.message
                u = np.asarray(res.x[:m], float)
                ok = program.cbf_condition(u) <= FEAS_TOL and _feasible(program, u, 1e-6)
                # Exit mode 8 ("positive directional derivative in line search") is SLSQP
                # failing to improve a point, typically one already optimal to rounding; the
                # second start and the agreement tests guard against accepting a poor one.
                if not (res.status in (0, 8) and ok):
                    break
                cost = program.objective(u, program.relaxation(u))
                repeat = np.allclose(res.x, z, rtol=1e-10, atol=1e-12)
                if cost < best_cost:
                    best, best_cost = u, cost
                z = res.x
                if repeat:
                    break
        if best is not None:
            return RawSolution(Status.OPTIMAL, best, message)
        return _failure(program, message)

    def _barrier_constraint(self, program: CbfClfProgram) -> dict:
        m = self.m
        if isinstance(program.barrier, ExponentialCBF):
            qb, rb = program.cbf.q, program.cbf.r
            return {
                "type": "ineq",
                "fun": lambda z: -(qb @ z[:m] + rb),
                "jac": lambda z: np.append(-qb, 0.0),
            }
        a, b = program.h_next.q, program.h_next.r
        h, gamma = program.h, program.barrier.gamma
        c = 1.0 / h + gamma * h  # raw (13): 1/h_{k+1} <= c
        e0 = 0.5 / c

        def inv(hn: float) -> tuple[float, float]:
            if hn >= e0:
                return 1.0 / hn, -1.0 / hn**2
            return 1.0 / e0 - (hn - e0) / e0**2, -1.0 / e0**2

        def fun(z):
            return c - inv(a @ z[:m] + b)[0]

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
