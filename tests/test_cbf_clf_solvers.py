"""Independent solver paths agree on random instances of program (14) (hypothesis)."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from controllers.cbf import (
    AffineRow,
    CbfClfConfig,
    CbfClfController,
    CbfClfProgram,
    ExponentialCBF,
    QuadraticCLF,
    QuadraticRow,
    ReciprocalCBF,
    Status,
)
from controllers.cbf.paper_examples import D_18, safe_set_18, system_18, system_19
from controllers.cbf.scalar_program import minimize_scalar_program
from controllers.cbf.solvers import (
    ClarabelSolver,
    CvxpyDppSolver,
    Exact1DSolver,
    NlpSolver,
)

EXACT = Exact1DSolver(n=2, m=1)
DPP = CvxpyDppSolver(n=2, m=1)
CLARABEL = ClarabelSolver(n=2, m=1)
NLP = NlpSolver(n=2, m=1)


def phi(program: CbfClfProgram, u: float) -> float:
    """The program's cost with d eliminated: u^2 + p max(0, clf(u))^2."""
    return program.objective(np.array([u]), program.relaxation(np.array([u])))


@st.composite
def programs(draw):
    """A random program (14) with m = 1: a convex quadratic CLF row, one affine row, a box.

    Entries are multiples of 1/256, so no sub-normal numbers (3e-124) reach the solvers.
    """

    def num(bound: float) -> st.SearchStrategy[float]:
        return st.integers(-int(256 * bound), int(256 * bound)).map(lambda i: i / 256)

    L = np.array([[draw(num(5))], [draw(num(5))]])
    q = np.array([draw(num(50))])
    r = draw(num(50))
    qb = np.array([draw(num(3))])
    rb = draw(num(10))
    lo = -draw(num(10).map(abs))
    # Interior-point solvers need a box with an interior (u_min = u_max stalls them).
    hi = lo + 1 / 16 + draw(num(20).map(abs))
    p = draw(st.sampled_from([0.0, 0.1, 1.0, 10.0, 1e3]))
    return CbfClfProgram(
        clf=QuadraticRow(L, q, r),
        cbf=AffineRow(qb, rb),
        h_next=AffineRow(-qb, -rb),
        h=1.0,
        barrier=ExponentialCBF(safe_set_18(), 1.0),
        u_min=np.array([lo]),
        u_max=np.array([hi]),
        p=p,
    )


def feasible_interval(program):
    """The inputs allowed by the box and the barrier row, or None if there are none."""
    lo, hi = program.u_min[0], program.u_max[0]
    qb, rb = program.cbf.q[0], program.cbf.r
    if qb > 0:
        hi = min(hi, -rb / qb)
    elif qb < 0:
        lo = max(lo, -rb / qb)
    elif rb > 0:
        return None
    return (lo, hi) if lo <= hi else None


@settings(max_examples=150, deadline=None)
@given(program=programs())
def test_exact_solver_matches_brute_force(program):
    interval = feasible_interval(program)
    sol = EXACT.solve(program)
    if interval is None:
        assert sol.status is Status.INFEASIBLE
        return
    assert sol.status is Status.OPTIMAL
    lo, hi = interval
    u = sol.u[0]
    assert lo - 1e-12 <= u <= hi + 1e-12
    grid = np.linspace(lo, hi, 4001)
    best = min(phi(program, g) for g in grid)
    assert phi(program, u) <= best * (1 + 1e-12) + 1e-12


@settings(max_examples=100, deadline=None)
@given(program=programs())
def test_exact_solver_matches_cvxpy_and_clarabel(program):
    interval = feasible_interval(program)
    # Interior-point solvers decide feasibility to ~1e-8: skip instances at the edge of it.
    assume(abs(program.cbf.value(program.max_margin_input())) > 1e-6)
    assume(interval is None or interval[1] - interval[0] > 1e-6)
    exact = EXACT.solve(program)
    for other in (DPP.solve(program), CLARABEL.solve(program)):
        assert other.status is exact.status
        if exact.status is Status.OPTIMAL:
            # Interior-point solutions are feasible only to ~1e-8 (costs can have slopes of
            # 1e8 here): move them into the feasible interval before comparing costs.
            u_other = float(np.clip(other.u[0], *interval))
            assert abs(u_other - other.u[0]) <= 1e-6 * max(1.0, abs(u_other))
            f_exact, f_other = phi(program, exact.u[0]), phi(program, u_other)
            assert f_exact <= f_other * (1 + 1e-12) + 1e-12
            assert f_other <= f_exact * (1 + 1e-5) + 1e-6
            if program.p > 0:
                assert other.u[0] == pytest.approx(exact.u[0], rel=1e-3, abs=1e-3)


def test_scalar_minimizer_on_an_analytic_case():
    # p = 0: the minimizer of u^2 on [lo, hi] is the point closest to 0.
    assert minimize_scalar_program(1.0, 0.0, 5.0, 0.0, 2.0, 3.0) == 2.0
    assert minimize_scalar_program(1.0, 0.0, 5.0, 0.0, -1.0, 3.0) == 0.0
    # c(u) = u + 1 (linear), p = 1: phi = u^2 + (u + 1)^2 for u > -1 -> u* = -1/2.
    assert minimize_scalar_program(0.0, 1.0, 1.0, 1.0, -10.0, 10.0) == pytest.approx(-0.5)


@settings(max_examples=60, deadline=None)
@given(
    x1=st.floats(1.6, 6),
    x2=st.floats(-4, 4),
    gamma=st.floats(0.05, 1.0),
    p=st.sampled_from([0.5, 10.0, 300.0]),
    u_max=st.floats(2.0, 30.0),
    nonlinear=st.booleans(),
)
def test_reciprocal_nlp_on_raw_eq13_equals_the_convex_reformulation(
    x1, x2, gamma, p, u_max, nonlinear
):
    """The paper's way (SLSQP on 1/h_{k+1} - 1/h_k - gamma h_k <= 0) and the affine row
    h_{k+1} >= h_k / (1 + gamma h_k^2) solved exactly give the same input."""
    system = system_19() if nonlinear else system_18()
    clf = QuadraticCLF.from_dare(system.jacobian(np.zeros(2)), D_18, c3=0.1)
    config = CbfClfConfig(p=p, u_min=-u_max, u_max=u_max)
    barrier = ReciprocalCBF(safe_set_18(), gamma)
    program = CbfClfController(system, clf, barrier, config, solver="exact").build_problem(
        np.array([x1, x2])
    )
    exact, nlp = EXACT.solve(program), NLP.solve(program)
    if exact.status is Status.INFEASIBLE:
        assert nlp.status is Status.INFEASIBLE
        return
    assert nlp.status is Status.OPTIMAL
    assert program.cbf_condition(nlp.u) <= 1e-7  # the raw condition (13) holds
    f_exact, f_nlp = phi(program, exact.u[0]), phi(program, nlp.u[0])
    # SLSQP meets constraints to ~1e-7 only, so it may undercut the exact cost by that much.
    assert f_exact <= f_nlp * (1 + 1e-6) + 1e-9
    assert f_nlp <= f_exact * (1 + 1e-5) + 1e-6
    assert nlp.u[0] == pytest.approx(exact.u[0], rel=1e-4, abs=1e-4)
