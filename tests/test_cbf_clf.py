"""The CBF-CLF program (14)/(17) in closed loop on the paper's systems (18) and (19)."""

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from controllers.cbf import (
    CbfClfConfig,
    CbfClfController,
    ExponentialCBF,
    Fallback,
    ParameterError,
    QuadraticCLF,
    ReciprocalCBF,
    Status,
    simulate,
)
from controllers.cbf.paper_examples import A_18, D_18, safe_set_18, system_18, system_19

X0S = [(2.0, -1.0), (3.0, 0.0), (1.6, 2.0), (2.5, 1.0), (2.0, 2.0)]
GAMMAS = [0.3, 0.6, 1.0]
STEPS = 100


def make_clf(system):
    """P from the DARE of the system's Jacobian at the origin (A_18 for (18), A_18 + I for (19))."""
    return QuadraticCLF.from_dare(system.jacobian(np.zeros(2)), D_18, c3=0.1)


def make_controller(system, barrier, *, solver="exact", p=100.0):
    config = CbfClfConfig(p=p, u_min=-20.0, u_max=20.0)
    return CbfClfController(system, make_clf(system), barrier, config, solver=solver)


SYSTEMS = {"eq18": system_18(), "eq19": system_19()}


@pytest.mark.parametrize("name", SYSTEMS)
@pytest.mark.parametrize(
    ("gamma", "p", "solver"),
    [(g, p, "exact") for g in GAMMAS for p in (1.0, 100.0)]
    + [(0.3, 100.0, "dpp"), (1.0, 1.0, "dpp")],
)
def test_exponential_cbf_keeps_the_state_safe_at_the_rate_of_proposition_4(name, gamma, p, solver):
    system = SYSTEMS[name]
    ctrl = make_controller(system, ExponentialCBF(safe_set_18(), gamma), p=p, solver=solver)
    active = 0
    for x0 in X0S:
        traj = simulate(ctrl, np.array(x0), STEPS)
        assert set(traj.statuses) == {"optimal"}
        h = traj.x[:, 0] - 1.5
        assert np.all(h >= -1e-9)
        # Proposition 4: B_k >= (1 - gamma)^k B_0.
        assert np.all(h >= (1 - gamma) ** np.arange(STEPS + 1) * h[0] - 1e-9)
        active += sum(abs(r.cbf_residual) < 1e-6 for r in traj.results)
    assert active > 0  # the barrier does work: its row is active on some steps


@pytest.mark.parametrize("name", SYSTEMS)
@pytest.mark.parametrize("gamma", GAMMAS)
def test_reciprocal_cbf_keeps_the_state_strictly_inside(name, gamma):
    system = SYSTEMS[name]
    ctrl = make_controller(system, ReciprocalCBF(safe_set_18(), gamma))
    for x0 in X0S:
        traj = simulate(ctrl, np.array(x0), STEPS)
        assert set(traj.statuses) == {"optimal"}
        h = traj.x[:, 0] - 1.5
        assert np.all(h > 0)
        B = 1 / h
        # Eq. (13): B_{k+1} - B_k - gamma / B_k <= 0, on the simulated states.
        assert np.all(B[1:] - B[:-1] - gamma / B[:-1] <= 1e-9 * B[1:])


@pytest.mark.parametrize("name", SYSTEMS)
def test_the_same_runs_without_the_cbf_leave_the_safe_set(name):
    system = SYSTEMS[name]
    ctrl = make_controller(system, None)
    for x0 in X0S:
        traj = simulate(ctrl, np.array(x0), STEPS)
        assert set(traj.statuses) == {"optimal"}
        assert np.min(traj.x[:, 0] - 1.5) < -0.1


@pytest.mark.parametrize("solver", ["dpp", "rebuilt", "clarabel", "nlp"])
@pytest.mark.parametrize("barrier_cls", [ExponentialCBF, ReciprocalCBF])
def test_every_solver_path_follows_the_same_closed_loop(solver, barrier_cls):
    """Each solver path gives the exact 1-D solver's inputs along a run of (19)."""
    system = system_19()
    barrier = barrier_cls(safe_set_18(), 0.5)
    exact = make_controller(system, barrier, solver="exact")
    other = make_controller(system, barrier, solver=solver)
    x = np.array([2.0, -1.0])
    for _ in range(12):
        a, b = exact.solve(x), other.solve(x)
        assert a.status is b.status is Status.OPTIMAL
        np.testing.assert_allclose(b.u, a.u, rtol=1e-4, atol=1e-5)
        x = system.step(x, a.u)


@pytest.mark.parametrize("solver", ["exact", "dpp", "rebuilt", "clarabel", "nlp"])
@pytest.mark.parametrize("barrier_cls", [ExponentialCBF, ReciprocalCBF])
def test_an_infeasible_program_says_so_and_applies_the_documented_fallback(solver, barrier_cls):
    """At x = (2, -3), h(x+) = u - 5.5 cannot reach (1-gamma) h = 0.25 with u <= 1."""
    config = CbfClfConfig(p=10.0, u_min=-1.0, u_max=1.0)
    system = system_18()
    ctrl = CbfClfController(
        system, make_clf(system), barrier_cls(safe_set_18(), 0.5), config, solver=solver
    )
    res = ctrl.solve(np.array([2.0, -3.0]))
    assert res.status is Status.INFEASIBLE
    assert res.fallback is Fallback.MAX_BARRIER_MARGIN
    np.testing.assert_array_equal(res.u, [1.0])  # the input maximizing h(x+)
    assert res.h_next == pytest.approx(-4.5)
    assert res.cbf_residual > 0  # the violation is reported, not hidden


def test_reciprocal_barrier_outside_the_safe_set_is_infeasible_not_an_error():
    ctrl = make_controller(system_18(), ReciprocalCBF(safe_set_18(), 0.5))
    res = ctrl.solve(np.array([1.0, 0.0]))
    assert res.status is Status.INFEASIBLE
    assert res.fallback is Fallback.MAX_BARRIER_MARGIN
    assert "undefined" in res.message


def test_result_records_residuals_and_barrier_value():
    system = system_18()
    ctrl = make_controller(system, ExponentialCBF(safe_set_18(), 0.5), solver="dpp")
    x = np.array([2.0, -1.0])
    res = ctrl.solve(x)
    x_next = system.step(x, res.u)
    clf = ctrl.clf
    assert res.fallback is Fallback.NONE
    assert res.h_next == pytest.approx(x_next[0] - 1.5)
    assert res.barrier_next == pytest.approx(res.h_next)
    assert res.d == pytest.approx(max(0.0, clf.condition(x, x_next)))
    assert res.clf_residual <= 1e-9
    assert res.cbf_residual == pytest.approx(-(x_next[0] - 1.5 - 0.5 * (x[0] - 1.5)))
    assert res.solve_time > 0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"p": -1.0, "u_min": -1.0, "u_max": 1.0}, "p = -1.0: expected a finite p >= 0"),
        ({"p": 1.0, "u_min": 2.0, "u_max": 1.0}, "u_min = 2.0: expected u_min <= u_max = [1.]"),
        (
            {"p": 1.0, "u_min": [-1.0, -1.0], "u_max": 1.0},
            "u_max = 1.0: expected shape (2,) like u_min",
        ),
        (
            {"p": 1.0, "u_min": -np.inf, "u_max": 1.0},
            "u_min = -inf: expected finite bounds",
        ),
    ],
)
def test_bad_program_parameters_are_named(kwargs, message):
    with pytest.raises(ParameterError) as err:
        CbfClfConfig(**kwargs)
    assert str(err.value) == message


def test_inconsistent_shapes_are_refused_at_construction():
    system = system_18()
    clf = make_clf(system)
    two_inputs = CbfClfConfig(p=1.0, u_min=[-1.0, -1.0], u_max=[1.0, 1.0])
    with pytest.raises(ParameterError) as err:
        CbfClfController(system, clf, None, two_inputs)
    assert str(err.value) == "u_min.shape = (2,): expected (1,)"
    config = CbfClfConfig(p=1.0, u_min=-1.0, u_max=1.0)
    with pytest.raises(ParameterError) as err:
        CbfClfController(system, QuadraticCLF(np.eye(3), c3=0.1), None, config)
    assert str(err.value) == "P.shape = (3, 3): expected (2, 2)"
    with pytest.raises(ParameterError) as err:
        CbfClfController(system, clf, None, config, solver="fmincon")
    assert str(err.value).startswith("solver = 'fmincon': expected one of ['clarabel', 'dpp'")


def test_exact_solver_needs_a_scalar_input():
    from controllers.cbf import LinearSystem

    system = LinearSystem(A_18, np.eye(2))
    config = CbfClfConfig(p=1.0, u_min=[-1.0, -1.0], u_max=[1.0, 1.0])
    clf = QuadraticCLF.from_dare(A_18, np.eye(2), c3=0.1)
    with pytest.raises(ParameterError) as err:
        CbfClfController(system, clf, None, config, solver="exact")
    assert str(err.value) == "m = 2: the exact 1-D solver needs a scalar input (m = 1)"


def test_a_solver_failure_is_reported_and_the_fallback_recorded():
    from controllers.cbf.program import finish
    from controllers.cbf.solvers import RawSolution

    ctrl = make_controller(system_18(), ExponentialCBF(safe_set_18(), 0.5))
    program = ctrl.build_problem(np.array([2.0, -1.0]))
    res = finish(
        program, RawSolution(Status.SOLVER_FAILURE, None, "stalled"), solve_time=1e-3, solver="x"
    )
    assert res.status is Status.SOLVER_FAILURE
    assert res.fallback is Fallback.MAX_BARRIER_MARGIN
    np.testing.assert_array_equal(res.u, [20.0])  # H g = 1 > 0: the top of the box
    assert res.message == "stalled"
    no_barrier = make_controller(system_18(), None).build_problem(np.array([2.0, -1.0]))
    res = finish(no_barrier, RawSolution(Status.SOLVER_FAILURE, None), solve_time=0.0, solver="x")
    assert res.fallback is Fallback.CLOSEST_TO_ZERO
    np.testing.assert_array_equal(res.u, [0.0])


@settings(max_examples=60, deadline=None)
@given(
    x1=st.floats(1.5, 5.0),
    x2=st.floats(-3.0, 3.0),
    gamma=st.floats(0.05, 1.0),
    p=st.floats(0.0, 1e3),
    u_max=st.floats(0.5, 30.0),
    nonlinear=st.booleans(),
)
def test_exponential_cbf_invariance_while_feasible_property(x1, x2, gamma, p, u_max, nonlinear):
    """Random initial states in S, gammas, weights and bounds: as long as the program is
    feasible the run stays in S at Proposition 4's rate; once it is not, the status says so."""
    system = system_19() if nonlinear else system_18()
    config = CbfClfConfig(p=p, u_min=-u_max, u_max=u_max)
    barrier = ExponentialCBF(safe_set_18(), gamma)
    ctrl = CbfClfController(system, make_clf(system), barrier, config, solver="exact")
    x = np.array([x1, x2])
    h0 = x1 - 1.5
    for k in range(15):
        res = ctrl.solve(x)
        if res.status is not Status.OPTIMAL:
            event("became infeasible")
            assert res.status is Status.INFEASIBLE
            assert res.fallback is Fallback.MAX_BARRIER_MARGIN
            assert res.cbf_residual > 0
            break
        x = system.step(x, res.u)
        h = x[0] - 1.5
        assert h >= -1e-9 * max(1.0, abs(x[0]))
        assert h >= (1 - gamma) ** (k + 1) * h0 - 1e-9 * max(1.0, abs(x[0]))


def test_jacobian_of_19_matches_central_differences_and_is_a_plus_i_at_the_origin():
    from controllers.cbf import ControlAffineSystem

    sys19 = system_19()
    numeric = ControlAffineSystem(f=sys19.f, g=sys19.g, n=2, m=1)  # no analytic Jacobian
    rng = np.random.default_rng(3)
    for x in [np.zeros(2), *rng.uniform(-3, 3, (5, 2))]:
        np.testing.assert_allclose(numeric.jacobian(x), sys19.jacobian(x), atol=1e-8)
    np.testing.assert_allclose(sys19.jacobian(np.zeros(2)), A_18 + np.eye(2))
