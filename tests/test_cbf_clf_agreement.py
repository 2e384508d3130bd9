"""Every solver path of program (14)/(17) agrees with the exact path, and the exact path with a
brute-force oracle, on random programs with |x| <= 1e3 and p <= 1e6 (seeded; see cbf_oracle.py).

Agreement: the same status, and ``|u - u_exact| <= 1e-6 max(1, |u_exact|)``.
"""

import numpy as np
import pytest
from cbf_oracle import (
    ORACLE_TOL,
    PATHS,
    U_TOL,
    Case,
    brute_force,
    disagreement,
    feasible_interval,
    random_case,
    solve_raw,
)

from controllers.cbf import Status
from controllers.cbf.solvers import SOLVERS

PROGRAMS = 250
_RNG = np.random.default_rng(20261215)
CASES = [random_case(_RNG) for _ in range(PROGRAMS)]


@pytest.fixture(scope="module")
def exact_answers():
    exact = SOLVERS["exact"](n=2, m=1)
    return [solve_raw(exact, case.program()) for case in CASES]


def test_the_random_programs_cover_the_range():
    """Far states, large p, infeasible and active-barrier programs are all drawn."""
    radii = [np.hypot(*c.x) for c in CASES]
    assert max(radii) > 500 and min(radii) < 0.2
    assert {c.p for c in CASES} >= {0.0, 1e4, 1e6}
    assert {c.barrier for c in CASES} == {"exponential", "reciprocal", "none"}
    found = {feasible_interval(c.program()) is None for c in CASES}
    assert found == {True, False}


def test_exact_path_matches_the_brute_force_oracle(exact_answers):
    for case, exact in zip(CASES, exact_answers, strict=True):
        ref = brute_force(case.program())
        if ref is None:
            assert exact.status is Status.INFEASIBLE, case
        else:
            assert exact.status is Status.OPTIMAL, case
            assert abs(exact.u[0] - ref) <= ORACLE_TOL * max(1.0, abs(ref)), case


@pytest.mark.parametrize("path", [p for p in PATHS if p != "exact"])
def test_every_path_agrees_with_exact_in_status_and_u(path, exact_answers):
    solver = SOLVERS[path](n=2, m=1)  # one solver for all programs: history must not matter
    bad = []
    for case, exact in zip(CASES, exact_answers, strict=True):
        program = case.program()
        why = disagreement(program, solve_raw(solver, program), exact)
        if why is not None:
            bad.append(f"{case}: {why}")
    assert bad == []


# The issue's concrete programs (each failed on one or more paths before the programs were
# scaled): all paths must give the exact answer.
REGRESSIONS = [
    # dpp / rebuilt: solver_failure (optimal cost 1.3e9); exact, clarabel, nlp: 9.12.
    (Case("eq18", "exponential", 0.5, 1.0, 1e4, -8.0, 12.0, (0.38, -4.28)), 9.12),
    # nlp: "optimal" u = 0 at |x| >= 100 where the optimum is -20.
    (Case("eq18", "none", 0.5, 0.1, 1.0, -20.0, 20.0, (-70.9, 522.8)), -20.0),
    (Case("eq18", "none", 0.5, 0.1, 1e4, -20.0, 20.0, (32.7, 527.4)), -20.0),
    # clarabel: "infeasible" at |x| ~ 900 (no barrier: nothing can be infeasible).
    (Case("eq19", "none", 0.5, 1.0, 100.0, -20.0, 20.0, (-877.4, -137.5)), 20.0),
    (Case("eq18", "none", 0.5, 1.0, 100.0, -20.0, 20.0, (-38.5, -891.5)), 20.0),
    # dpp / rebuilt: "infeasible" at |x| ~ 1500-1700 (beyond the agreement range, kept).
    (Case("eq19", "none", 0.5, 0.1, 1.0, -20.0, 20.0, (889.1, 1151.0)), -20.0),
    (Case("eq18", "none", 0.5, 1.0, 1.0, -20.0, 20.0, (1253.4, 1190.3)), -20.0),
    # nlp: solver_failure ("inequality constraints incompatible") from its first two starts.
    (Case("eq18", "none", 0.42, 0.1, 1e6, -1.0708324102198785, 1.8533609192179632,
          (-23.514380173810654, 26.508982499968685)), -0.8604032),
]  # fmt: skip


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize(("case", "u_star"), REGRESSIONS)
def test_the_issue_programs_are_solved_on_every_path(path, case, u_star):
    result = case.controller(path).solve(np.array(case.x))
    assert result.status is Status.OPTIMAL
    assert result.u[0] == pytest.approx(u_star, abs=U_TOL * max(1.0, abs(u_star)) + 5e-8)
    exact = case.controller("exact").solve(np.array(case.x))
    assert abs(result.u[0] - exact.u[0]) <= U_TOL * max(1.0, abs(exact.u[0]))


@pytest.mark.parametrize("path", ["dpp", "rebuilt", "clarabel", "nlp"])
@pytest.mark.parametrize("barrier", ["reciprocal", "none"])
def test_a_controller_does_not_depend_on_what_it_solved_before(path, barrier):
    """The issue's solve history: (4.83, -5.54) then (5.64, 32). Unscaled and warm-started,
    dpp gave solver_failure (and the fallback) where a fresh controller was optimal."""
    case = Case("eq19", barrier, 0.5, 1.0, 100.0, -8.0, 12.0, (5.64, 32.0))
    used = case.controller(path)
    used.solve(np.array([4.83, -5.54]))
    after = used.solve(np.array(case.x))
    fresh = case.controller(path).solve(np.array(case.x))
    exact = case.controller("exact").solve(np.array(case.x))
    assert after.status is fresh.status is exact.status is Status.OPTIMAL
    assert abs(after.u[0] - exact.u[0]) <= U_TOL * max(1.0, abs(exact.u[0]))
    assert abs(fresh.u[0] - exact.u[0]) <= U_TOL * max(1.0, abs(exact.u[0]))
