"""The CBF-CLF program (paper eq. 14 / 17) and the controller that solves it every step.

At state ``x_k`` the program is, with ``U = (u, d)``::

    minimize    u^T u + p d^2                              (P_0 = diag(I_m, p))
    subject to  u^T Q u + q^T u + r <= d                   (D-CLF, eq. 4 relaxed by d)
                q_b^T u + r_b <= 0                         (D-CBF row, exponential or reciprocal)
                u_min <= u <= u_max                        (eq. 14)

:meth:`CbfClfController.build_problem` returns that program as data
(:class:`~controllers.cbf.problem.CbfClfProgram`);
:meth:`CbfClfController.solve` hands it to one of the solvers in
:mod:`controllers.cbf.solvers` and wraps the answer in a :class:`CbfClfResult`. An
infeasible or failed program is never answered silently: the result's ``status`` says so, and
the documented fallback (the input within the bounds that maximizes the barrier margin) is
applied and recorded in ``fallback``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from controllers.cbf.dcbf import Barrier, ReciprocalCBF
from controllers.cbf.dclf import QuadraticCLF
from controllers.cbf.problem import CbfClfProgram
from controllers.cbf.solvers import SOLVERS, RawSolution
from controllers.cbf.systems import System
from controllers.errors import check
from controllers.results import Fallback, Status

Array = np.ndarray
SolverName = Literal["dpp", "rebuilt", "nlp", "exact", "clarabel"]


@dataclass(frozen=True)
class CbfClfConfig:
    """Options of program (14) that belong to neither the CLF nor the barrier.

    Attributes:
        p: Weight of the CLF relaxation ``d`` in the cost ``u^T u + p d^2``; ``p >= 0``.
        u_min: Lower input bound, shape (m,) (a scalar is read as shape (1,)).
        u_max: Upper input bound, shape (m,); ``u_min <= u_max`` element-wise.
    """

    p: float = field(kw_only=True)
    u_min: Array = field(kw_only=True)
    u_max: Array = field(kw_only=True)

    def __post_init__(self) -> None:
        check(np.isfinite(self.p) and self.p >= 0, "p", self.p, "expected a finite p >= 0")
        lo = np.atleast_1d(np.array(self.u_min, dtype=float))
        hi = np.atleast_1d(np.array(self.u_max, dtype=float))
        check(lo.ndim == 1, "u_min", self.u_min, "expected a scalar or a 1-D array")
        check(hi.shape == lo.shape, "u_max", self.u_max, f"expected shape {lo.shape} like u_min")
        check(bool(np.all(np.isfinite(lo))), "u_min", self.u_min, "expected finite bounds")
        check(bool(np.all(np.isfinite(hi))), "u_max", self.u_max, "expected finite bounds")
        check(bool(np.all(lo <= hi)), "u_min", self.u_min, f"expected u_min <= u_max = {hi}")
        object.__setattr__(self, "u_min", lo)
        object.__setattr__(self, "u_max", hi)

    @property
    def m(self) -> int:
        return self.u_min.size


@dataclass(frozen=True)
class CbfClfResult:
    """One solve of program (14).

    Attributes:
        u: Applied input, shape (m,): the program's solution, or the fallback.
        d: CLF relaxation, ``max(0, dV + c3 |x|^2)`` at ``u`` (the least ``d`` that ``u`` needs).
        status: What the solver found.
        fallback: Which substitute input was applied (``Fallback.NONE`` when optimal).
        clf_residual: ``dV + c3 |x|^2 - d`` at ``u`` (<= 0 satisfied).
        cbf_residual: The barrier condition at ``u`` (<= 0 satisfied; raw eq. (13) for the
            reciprocal barrier, ``-(dB + gamma B)`` for the exponential one; -inf without one).
        h_next: Predicted ``h(x_{k+1})`` under ``u`` (nan without a barrier).
        barrier_next: Predicted ``B(x_{k+1})`` under ``u`` (nan without a barrier).
        solve_time: Wall time of the solver call [s].
        solver: Name of the solver path.
        message: The solver's own status text.
    """

    u: Array
    d: float
    status: Status
    fallback: Fallback
    clf_residual: float
    cbf_residual: float
    h_next: float
    barrier_next: float
    solve_time: float
    solver: str
    message: str = ""


@dataclass
class CbfClfController:
    """Solves program (14) at each state for a control-affine system.

    Attributes:
        system: The plant, ``x+ = f(x) + g(x) u``.
        clf: The quadratic D-CLF.
        barrier: An exponential or reciprocal D-CBF, or None for the CLF-only program (5).
        config: Relaxation weight and input bounds.
        solver: ``"dpp"`` (cvxpy with Parameters, compiled once), ``"rebuilt"`` (cvxpy problem
            rebuilt every step), ``"nlp"`` (scipy SLSQP on the barrier's raw condition),
            ``"exact"`` (closed-form 1-D method, m = 1 only) or ``"clarabel"`` (Clarabel API).
    """

    system: System
    clf: QuadraticCLF
    barrier: Barrier | None
    config: CbfClfConfig
    solver: SolverName = field(default="dpp", kw_only=True)

    def __post_init__(self) -> None:
        n, m = self.system.n, self.system.m
        check(self.clf.P.shape == (n, n), "P.shape", self.clf.P.shape, f"expected {(n, n)}")
        check(self.config.m == m, "u_min.shape", self.config.u_min.shape, f"expected ({m},)")
        if self.barrier is not None:
            H = self.barrier.safe_set.H
            check(H.size == n, "H", H, f"expected {n} entries (state size)")
        check(self.solver in SOLVERS, "solver", self.solver, f"expected one of {sorted(SOLVERS)}")
        self._solver = SOLVERS[self.solver](n=n, m=m)

    def build_problem(self, x: Array) -> CbfClfProgram:
        """Program (14) at state ``x`` (shape (n,)) as rows in u."""
        x = np.asarray(x, dtype=float)
        cbf = h_next = None
        h = np.nan
        if self.barrier is not None:
            h = self.barrier.safe_set.h(x)
            h_next = self.barrier.safe_set.next_row(self.system, x)
            reciprocal_undefined = isinstance(self.barrier, ReciprocalCBF) and h <= 0
            if not reciprocal_undefined:
                cbf = self.barrier.condition_row(self.system, x)
        return CbfClfProgram(
            clf=self.clf.condition_row(self.system, x),
            cbf=cbf,
            h_next=h_next,
            h=h,
            barrier=self.barrier,
            u_min=self.config.u_min,
            u_max=self.config.u_max,
            p=self.config.p,
        )

    def solve(self, x: Array) -> CbfClfResult:
        """Build and solve program (14) at ``x``; apply the fallback if it has no solution."""
        program = self.build_problem(x)
        start = time.perf_counter()
        if program.defined:
            raw = self._solver.solve(program)
        else:
            raw = RawSolution(Status.INFEASIBLE, None, "h(x) <= 0: reciprocal barrier undefined")
        elapsed = time.perf_counter() - start
        return finish(program, raw, solve_time=elapsed, solver=self.solver)


def _onto_barrier_row(program: CbfClfProgram, u: Array) -> Array:
    """Clip ``u`` to the box and, if it misses the barrier row by a solver tolerance, project it.

    Interior-point solutions meet ``q_b^T u + r_b <= 0`` only to ~1e-8; the row is affine, so a
    step of ``-viol q_b / |q_b|^2`` (then the box again) makes the applied input safe to
    rounding, changing it by no more than the solver's own error.
    """
    u = np.clip(u, program.u_min, program.u_max)
    if program.cbf is None:
        return u
    q = program.cbf.q
    viol, qq = program.cbf.value(u), float(q @ q)
    if 0.0 < viol <= 1e-6 * max(1.0, abs(program.cbf.r)) and qq > 0.0:
        u = np.clip(u - (viol / qq) * q, program.u_min, program.u_max)
    return u


def finish(
    program: CbfClfProgram, raw: RawSolution, *, solve_time: float, solver: str
) -> CbfClfResult:
    """Wrap a solver's answer: apply the fallback if needed and evaluate the residuals."""
    if raw.status is Status.OPTIMAL:
        u, fallback = _onto_barrier_row(program, raw.u), Fallback.NONE
    elif program.barrier is None:
        u, fallback = program.max_margin_input(), Fallback.CLOSEST_TO_ZERO
    else:
        u, fallback = program.max_margin_input(), Fallback.MAX_BARRIER_MARGIN
    d = program.relaxation(u)
    h_next = barrier_next = np.nan
    if program.h_next is not None:
        h_next = program.h_next.value(u)
        if isinstance(program.barrier, ReciprocalCBF):
            barrier_next = 1.0 / h_next if h_next > 0 else np.inf
        else:
            barrier_next = h_next
    return CbfClfResult(
        u=u,
        d=d,
        status=raw.status,
        fallback=fallback,
        clf_residual=program.clf.value(u) - d,
        cbf_residual=program.cbf_condition(u),
        h_next=h_next,
        barrier_next=barrier_next,
        solve_time=solve_time,
        solver=solver,
        message=raw.message,
    )
