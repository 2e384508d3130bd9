"""The exact 1-D solver against brute force, and against the cvxpy and clarabel references."""

import numpy as np
import pytest

from controllers.navigation.exact import clf_minimizer, forbidden_intervals, solve
from controllers.navigation.problem import BarrierRows, ClfRow, NavProblem
from controllers.navigation.solver_clarabel import ClarabelSolver
from controllers.navigation.solver_cvxpy import CvxpySolver
from controllers.results import Status

GRID = np.linspace(-0.3, 0.3, 120_001)


def random_problem(rng: np.random.Generator, k: int, dphi_max: float = 0.3) -> NavProblem:
    """Rows whose forbidden intervals fall in and around the box."""
    a = rng.uniform(0.05, 5.0, k)
    r1 = rng.uniform(-0.5, 0.4, k)
    w = rng.uniform(0.0, 0.35, k)
    rhs = rng.uniform(-1.0, 1.0, k)
    rows = BarrierRows(a, -a * (2 * r1 + w), a * r1 * (r1 + w) + rhs, rhs)
    e0, e1 = rng.normal(0.0, 0.3), rng.normal(0.0, 0.2)
    clf = ClfRow(e0, e1, abs(rng.normal(0.0, 0.05)), 0.0)
    return NavProblem(clf, rows, dphi_max, float(rng.choice([1.0, 10.0, 100.0])))


def grid_optimum(problem: NavProblem) -> float | None:
    a, b, c, rhs = problem.barrier
    ok = np.all((a[:, None] * GRID + b[:, None]) * GRID + (c - rhs)[:, None] >= 0.0, axis=0)
    return float(problem.objective(GRID[ok]).min()) if ok.any() else None


@pytest.mark.parametrize("seed", range(4))
def test_exact_solver_matches_a_brute_force_grid(seed):
    rng = np.random.default_rng(seed)
    for _ in range(150):
        problem = random_problem(rng, int(rng.integers(0, 7)))
        sol = solve(problem)
        best = grid_optimum(problem)
        if best is None:
            assert sol.status == Status.INFEASIBLE
            continue
        assert sol.status == Status.OPTIMAL
        assert abs(sol.dphi) <= problem.dphi_max
        assert problem.margins(sol.dphi).min(initial=0.0) >= -1e-9
        assert sol.objective <= best + 1e-12
        assert sol.objective >= best - 1e-4 * (1.0 + best)  # the grid resolution
        assert sol.d == pytest.approx(max(float(problem.clf_value(sol.dphi)), 0.0))


def test_unconstrained_minimizer_is_the_grid_minimizer_of_the_convex_objective():
    rng = np.random.default_rng(7)
    for _ in range(200):
        problem = random_problem(rng, 0)
        x = clf_minimizer(problem)
        j = problem.objective(GRID)
        assert problem.objective(x) <= j.min() + 1e-12
        assert np.all(np.diff(np.sign(np.diff(j))) >= 0)  # convex: slope sign changes once


def test_forbidden_intervals_are_where_the_row_fails():
    a, b, c = np.array([1.0, 2.0, 1.0]), np.array([0.0, -1.0, 0.0]), np.array([-0.04, 0.0, 1.0])
    lo, hi = forbidden_intervals(a, b, c)
    np.testing.assert_allclose(lo, [-0.2, 0.0], atol=1e-9)
    np.testing.assert_allclose(hi, [0.2, 0.5], atol=1e-9)


def test_infeasible_when_the_box_is_covered():
    rows = BarrierRows(np.array([1.0]), np.array([0.0]), np.array([-1.0]), np.array([0.0]))
    problem = NavProblem(ClfRow(0.1, 0.1, 0.0, 0.1), rows, 0.3, 10.0)
    sol = solve(problem)
    assert sol.status == Status.INFEASIBLE and np.isnan(sol.dphi)
    assert CvxpySolver()(problem).status == Status.INFEASIBLE
    assert ClarabelSolver()(problem).status == Status.INFEASIBLE


def test_thousand_rows_against_brute_force():
    rng = np.random.default_rng(11)
    for _ in range(5):
        problem = random_problem(rng, 1000, dphi_max=1.0)
        a, b, c, rhs = problem.barrier
        # shrink the intervals so that the union leaves gaps
        problem = NavProblem(
            problem.clf, BarrierRows(a * 40, b * 40, c * 40 + rhs * 0, rhs * 0), 1.0, problem.p
        )
        sol = solve(problem)
        grid = np.linspace(-1.0, 1.0, 200_001)
        a, b, c, _ = problem.barrier
        ok = np.ones_like(grid, bool)
        for i in range(0, 1000, 100):
            ok &= np.all(
                (a[i : i + 100, None] * grid + b[i : i + 100, None]) * grid + c[i : i + 100, None]
                >= 0.0,
                axis=0,
            )
        if not ok.any():
            assert sol.status == Status.INFEASIBLE
            continue
        assert sol.status == Status.OPTIMAL
        assert problem.margins(sol.dphi).min() >= -1e-9
        assert sol.objective <= float(problem.objective(grid[ok]).min()) + 1e-12


@pytest.mark.parametrize("reference", [CvxpySolver, ClarabelSolver])
def test_exact_is_never_worse_than_the_tangent_references_and_agrees_when_inactive(reference):
    rng = np.random.default_rng(3)
    solver = reference()
    agreed = compared = 0
    for _ in range(120):
        problem = random_problem(rng, int(rng.integers(0, 4)))
        exact, ref = solve(problem), solver(problem)
        if ref.status == Status.OPTIMAL:
            compared += 1
            assert exact.status == Status.OPTIMAL  # the tangent rows are an inner approximation
            assert problem.margins(ref.dphi).min(initial=0.0) >= -1e-7
            assert abs(ref.dphi) <= problem.dphi_max + 1e-7
            assert exact.objective <= ref.objective + 1e-9
            if not exact.active.any():
                agreed += 1
                assert ref.dphi == pytest.approx(exact.dphi, abs=1e-5)
        if exact.status == Status.INFEASIBLE:
            assert ref.status == Status.INFEASIBLE
    assert compared > 60 and agreed > 20


def test_cvxpy_relinearization_never_increases_the_objective():
    rng = np.random.default_rng(5)
    once, again = CvxpySolver(), CvxpySolver(relinearize=3)
    for _ in range(40):
        problem = random_problem(rng, 3)
        a, b = once(problem), again(problem)
        if a.status == Status.OPTIMAL:
            assert b.status == Status.OPTIMAL
            assert b.objective <= a.objective + 1e-7
            assert problem.margins(b.dphi).min() >= -1e-7


def test_cvxpy_program_is_compiled_once_per_obstacle_count_and_is_dpp():
    solver = CvxpySolver()
    rng = np.random.default_rng(9)
    first = solver.program(3)
    for _ in range(3):
        solver(random_problem(rng, 3))
    assert solver.program(3) is first and first[0].is_dpp()
    assert set(solver._programs) == {3}
