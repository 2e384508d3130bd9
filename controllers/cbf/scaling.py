"""Program (14) in scaled variables, shared by the cvxpy, Clarabel and SLSQP paths.

Far from the origin the CLF row's terms reach 1e7 and ``p d^2`` reaches 1e12 and more while
``u^T u`` stays below the box's size; unscaled, interior-point solvers stalled ("inaccurate",
"insufficient progress") on ~20 % of feasible programs with optimal cost >= 1e6, or called
them infeasible. Every path therefore solves the same program in the variables

    u = s_u v,    d = s_d e,    cost / J = w_u |v|^2 + w_d e^2

with ``J`` an estimate of the optimal cost, ``s_u = min(box, max(sqrt(J), 1))`` (so
``|v*| <= 1``; the box is ``max |u_min|, |u_max|``), ``J_eff = max(J, s_u^2)`` and
``s_d = sqrt(J_eff / p)``: then ``w_d = 1``, ``w_u = s_u^2 / J_eff <= 1`` and ``e* <= 1``.
Each row is divided by its largest coefficient (the CLF row by
``max(|L s_u|^2, |q s_u|, |r|, s_d)``, the barrier row by ``max(|q_b s_u|, |r_b|)``), so all
data are O(1). :func:`solve_rescaled` starts from the cheapest of a few candidate inputs' cost
(an upper bound on the optimum when one is feasible) and re-solves with ``J`` = the cost of the
answer while that moves ``J_eff`` by more than :data:`RESCALE_FACTOR` (at most
:data:`MAX_PASSES` solves). Measured with Clarabel: 5 of 1,240 random programs of
``tests/cbf_oracle.py`` (seed 1) needed a second solve, none of ``bench controllers``' 400.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, TypeVar

import numpy as np

from controllers.cbf.problem import CbfClfProgram
from controllers.results import Status

Array = np.ndarray
RESCALE_FACTOR = 4.0
MAX_PASSES = 3


class _Answer(Protocol):
    status: Status


A = TypeVar("A", bound=_Answer)  # a solver's answer (controllers.cbf.solvers.RawSolution)


@dataclass(frozen=True)
class ScaledProgram:
    """Program (14) in ``(v, e)``: minimize ``w_u |v|^2 + w_d e^2`` subject to

    ``|L v|^2 + q.v + r <= c_e e`` (CLF, omitted when ``with_clf`` is False),
    ``q_b.v + r_b <= 0`` (barrier, when ``q_b`` is not None), ``v_min <= v <= v_max``.

    Attributes:
        s_u: Input scale, ``u = s_u v``.
        s_d: Relaxation scale, ``d = s_d e``.
        L: Shape (k, m). q: Shape (m,). r: Constant. c_e: Coefficient of e in the CLF row.
        q_b: Shape (m,) or None. r_b: Constant (0.0 without a barrier).
        v_min, v_max: Shape (m,).
        w_u, w_d: Objective weights.
        with_clf: False for ``p = 0`` (the CLF row is vacuous: d free and costless).
    """

    s_u: float
    s_d: float
    L: Array
    q: Array
    r: float
    c_e: float
    q_b: Array | None
    r_b: float
    v_min: Array
    v_max: Array
    w_u: float
    w_d: float
    with_clf: bool

    def u(self, v: Array) -> Array:
        """The input ``s_u v``, shape (m,)."""
        return self.s_u * np.asarray(v, float).reshape(-1)

    def v(self, u: Array) -> Array:
        """The scaled input ``u / s_u``, shape (m,)."""
        return np.asarray(u, float).reshape(-1) / self.s_u

    def e(self, u: Array, program: CbfClfProgram) -> float:
        """The least scaled relaxation input ``u`` needs, ``max(0, clf(u)) / s_d``."""
        return program.relaxation(u) / self.s_d


def cost(program: CbfClfProgram, u: Array) -> float:
    """``u^T u + p d^2`` with the least ``d`` that ``u`` needs."""
    return program.objective(u, program.relaxation(u))


def candidate_inputs(program: CbfClfProgram) -> list[Array]:
    """A few cheap inputs, each shape (m,): the box point closest to 0 and the box-clipped
    minimizer of the CLF row, each also moved onto the barrier row if it violates it (the
    optimum often lies there), and the max-margin input (feasible whenever any input is)."""
    lo, hi = program.u_min, program.u_max
    centre = np.linalg.lstsq(program.clf.hessian, program.clf.q, rcond=None)[0]
    points = [np.clip(0.0, lo, hi), np.clip(-0.5 * centre, lo, hi)]
    row = program.cbf
    if row is not None and float(row.q @ row.q) > 0.0:
        points += [
            np.clip(u - (row.value(u) / float(row.q @ row.q)) * row.q, lo, hi)
            for u in points
            if row.value(u) > 0.0
        ]
    return [*points, program.max_margin_input()]


def best_candidate(program: CbfClfProgram) -> Array:
    """The cheapest of :func:`candidate_inputs`; only those meeting the barrier row count if
    any does (then its cost bounds the optimum from above)."""
    candidates = candidate_inputs(program)
    if program.cbf is not None:
        feasible = [u for u in candidates if program.cbf.value(u) <= 0.0]
        candidates = feasible or candidates[-1:]
    return min(candidates, key=lambda u: cost(program, u))


def cost_estimate(program: CbfClfProgram) -> float:
    """The cost of :func:`best_candidate`: the first pass's estimate of the optimal cost."""
    return cost(program, best_candidate(program))


def scale(program: CbfClfProgram, J: float) -> ScaledProgram:
    """The scaled form of ``program`` for an optimal-cost estimate ``J >= 0``."""
    s_u, j_eff = _input_scale(program, J)
    p = program.p
    s_d = math.sqrt(j_eff / p) if p > 0.0 else 1.0
    clf = program.clf
    L, q = clf.L * s_u, clf.q * s_u
    rho = max(float(np.sum(L * L)), float(np.max(np.abs(q))), abs(clf.r), s_d)
    q_b, r_b = None, 0.0
    if program.cbf is not None:
        q_b, r_b = program.cbf.q * s_u, program.cbf.r
        nb = max(float(np.max(np.abs(q_b))), abs(r_b)) or 1.0
        q_b, r_b = q_b / nb, r_b / nb
    return ScaledProgram(
        s_u=s_u,
        s_d=s_d,
        L=L / math.sqrt(rho),
        q=q / rho,
        r=clf.r / rho,
        c_e=s_d / rho,
        q_b=q_b,
        r_b=r_b,
        v_min=program.u_min / s_u,
        v_max=program.u_max / s_u,
        w_u=s_u * s_u / j_eff,
        w_d=p * s_d * s_d / j_eff,
        with_clf=p > 0.0,
    )


def solve_rescaled(
    program: CbfClfProgram,
    solve_scaled: Callable[[ScaledProgram], tuple[A, Array | None]],
) -> A:
    """Solve the scaled program, re-scaling with the answer's cost until the scale settles.

    ``solve_scaled`` returns the solver's answer (input in original units) and its last
    iterate in original units (or None), whose cost sets the next pass's scale even when the
    pass failed. Infeasibility ends the passes (the box and barrier rows do not depend on J);
    the latest optimal answer stands if a later pass is not optimal.
    """
    J = cost_estimate(program)
    optimal = None
    for _ in range(MAX_PASSES):
        raw, iterate = solve_scaled(scale(program, J))
        if raw.status is Status.OPTIMAL:
            optimal = raw
        if raw.status is Status.INFEASIBLE or iterate is None or not np.all(np.isfinite(iterate)):
            break
        J_next = cost(program, np.clip(iterate, program.u_min, program.u_max))
        ratio = _input_scale(program, J_next)[1] / _input_scale(program, J)[1]
        if raw.status is Status.OPTIMAL and 1.0 / RESCALE_FACTOR <= ratio <= RESCALE_FACTOR:
            break
        J = J_next
    return raw if optimal is None else optimal


def _input_scale(program: CbfClfProgram, J: float) -> tuple[float, float]:
    """``(s_u, J_eff)`` for the cost estimate J (see the module docstring)."""
    box = float(max(np.max(np.abs(program.u_min)), np.max(np.abs(program.u_max))))
    s_u = min(box, max(math.sqrt(J), 1.0)) if box > 0.0 else 1.0
    return s_u, max(J, s_u * s_u)
