"""The quadratic D-CLF (Definition 1): its P, its quadratic-in-u row, and the decrease rate c3."""

import numpy as np
import pytest

from controllers.cbf import (
    CbfClfConfig,
    CbfClfController,
    ParameterError,
    QuadraticCLF,
    dare_matrix,
    lyapunov_matrix,
    simulate,
)
from controllers.cbf.paper_examples import A_18, D_18, system_18, system_19


def test_dare_p_is_positive_definite_while_the_papers_lyapunov_p_is_indefinite():
    P_dare = dare_matrix(A_18, D_18, np.eye(2), np.eye(1))
    P_lyap = lyapunov_matrix(A_18, np.eye(2))
    # Both solve their equations ...
    K = np.linalg.solve(np.eye(1) + D_18.T @ P_dare @ D_18, D_18.T @ P_dare @ A_18)
    riccati = A_18.T @ P_dare @ A_18 - A_18.T @ P_dare @ D_18 @ K + np.eye(2)
    np.testing.assert_allclose(riccati, P_dare, atol=1e-9)
    np.testing.assert_allclose(A_18.T @ P_lyap @ A_18 - P_lyap, -np.eye(2), atol=1e-12)
    # ... but only the DARE one is a valid V = x^T P x: A of (18) is not Schur stable.
    assert np.max(np.abs(np.linalg.eigvals(A_18))) > 1
    assert np.linalg.eigvalsh(P_dare)[0] > 0
    eig = np.linalg.eigvalsh(P_lyap)
    assert eig[0] < 0 < eig[1]


def test_lyapunov_p_of_18_is_refused_with_its_eigenvalue_named():
    with pytest.raises(ParameterError) as err:
        QuadraticCLF(lyapunov_matrix(A_18, np.eye(2)), c3=0.1)
    assert str(err.value) == (
        "min eigenvalue of P = -0.085582: expected > 0 (P must be positive definite)"
    )


def test_lyapunov_p_is_positive_definite_for_a_stable_a():
    A = np.array([[0.5, 0.2], [0.0, -0.3]])
    P = lyapunov_matrix(A, np.eye(2))
    assert np.linalg.eigvalsh(P)[0] > 0
    QuadraticCLF(P, c3=0.5)  # accepted


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"P": np.eye(2), "c3": 0.0}, "c3 = 0.0: expected c3 > 0"),
        ({"P": np.eye(2), "c3": -1.0}, "c3 = -1.0: expected c3 > 0"),
        ({"P": [[1.0, 2.0]], "c3": 1.0}, "P = [[1.0, 2.0]]: expected a square matrix"),
        (
            {"P": [[1.0, 2.0], [0.0, 1.0]], "c3": 1.0},
            "P = [[1.0, 2.0], [0.0, 1.0]]: expected a symmetric matrix",
        ),
    ],
)
def test_bad_clf_parameters_are_named(kwargs, message):
    with pytest.raises(ParameterError) as err:
        QuadraticCLF(**kwargs)
    assert str(err.value) == message


@pytest.mark.parametrize("system", [system_18(), system_19()], ids=["eq18", "eq19"])
def test_condition_row_equals_the_clf_condition_evaluated_on_the_step(system):
    clf = QuadraticCLF.from_dare(A_18, D_18, c3=0.3)
    rng = np.random.default_rng(0)
    for _ in range(50):
        x = rng.uniform(-4, 4, 2)
        u = rng.uniform(-5, 5, 1)
        row = clf.condition_row(system, x)
        direct = clf.condition(x, system.step(x, u))
        assert row.value(u) == pytest.approx(direct, rel=1e-12, abs=1e-9)
        np.testing.assert_allclose(row.hessian, system.input_matrix(x).T @ clf.P @ D_18)


def test_papers_q1_needs_the_transpose_of_a():
    """(17) prints q1 = 2 x^T A P D; expanding V(A x + D u) gives 2 x^T A^T P D.

    The two agree for the symmetric A of (18); they differ for a non-symmetric A.
    """
    from controllers.cbf import LinearSystem

    A = np.array([[1.0, 2.0], [0.0, 0.5]])
    system = LinearSystem(A, D_18)
    clf = QuadraticCLF.from_dare(A, D_18, c3=0.3)
    x = np.array([1.0, -2.0])
    row = clf.condition_row(system, x)
    ours = 2 * x @ A.T @ clf.P @ D_18
    printed = 2 * x @ A @ clf.P @ D_18
    np.testing.assert_allclose(row.q, ours, rtol=1e-12)
    assert not np.allclose(row.q, printed, rtol=1e-3)
    # The row is right because it matches the CLF condition evaluated on actual steps.
    for u in (-1.0, 0.0, 2.0):
        direct = clf.condition(x, system.step(x, np.array([u])))
        assert row.value(np.array([u])) == pytest.approx(direct, rel=1e-12)


@pytest.mark.parametrize("solver", ["exact", "dpp"])
@pytest.mark.parametrize("x0", [(2.0, -1.0), (-3.0, 1.0), (0.5, 2.5)])
def test_clf_alone_decreases_v_at_rate_c3(x0, solver):
    """Without a barrier and with a large p, d stays tiny and V_{k+1} - V_k <= -c3 |x_k|^2 + d_k."""
    c3 = 0.5
    system = system_18()
    clf = QuadraticCLF.from_dare(A_18, D_18, c3=c3)
    config = CbfClfConfig(p=1e4, u_min=-100.0, u_max=100.0)
    traj = simulate(CbfClfController(system, clf, None, config, solver=solver), np.array(x0), 25)
    assert set(traj.statuses) == {"optimal"}
    for k in range(25):
        x, x_next, d = traj.x[k], traj.x[k + 1], traj.d[k]
        decrease = clf.value(x_next) - clf.value(x)
        assert decrease <= -c3 * (x @ x) + d + 1e-7 * max(1.0, clf.value(x))
        assert d <= 1e-2 * c3 * (x @ x) + 1e-12
    # Exponential convergence: V_k <= (1 - 0.99 c3 / lambda_max(P))^k V_0.
    rate = 1 - 0.99 * c3 / np.linalg.eigvalsh(clf.P)[-1]
    v = np.array([clf.value(x) for x in traj.x])
    bound = rate ** np.arange(26) * v[0] * (1 + 1e-9) + 1e-12
    assert np.all(v <= bound)


def test_clf_rate_holds_on_steps_where_the_barrier_is_inactive():
    """On every step of a CBF-CLF run where the barrier row is slack, V drops at rate c3 (up to
    the relaxation d, which a large p keeps below 1% of c3 |x|^2)."""
    from controllers.cbf import AffineSafeSet, ExponentialCBF

    c3 = 0.5
    system = system_18()
    clf = QuadraticCLF.from_dare(A_18, D_18, c3=c3)
    # A far-away safe set, h = x1 + 30 >= 0: the barrier is slack along these runs.
    barrier = ExponentialCBF(AffineSafeSet([1.0, 0.0], 30.0), gamma=0.5)
    config = CbfClfConfig(p=1e4, u_min=-100.0, u_max=100.0)
    ctrl = CbfClfController(system, clf, barrier, config, solver="exact")
    checked = 0
    for x0 in [(2.0, -1.0), (1.0, 1.0), (-2.0, 0.3)]:
        traj = simulate(ctrl, np.array(x0), 20)
        for k, res in enumerate(traj.results):
            if res.cbf_residual < -1e-6:
                x, x_next = traj.x[k], traj.x[k + 1]
                assert clf.value(x_next) - clf.value(x) <= -c3 * (x @ x) + res.d + 1e-9
                assert res.d <= 1e-2 * c3 * (x @ x) + 1e-12
                checked += 1
    assert checked == 60


def test_d_is_zero_and_the_rate_exact_where_the_drift_alone_decreases_v():
    """A stable A: where u = 0 already meets (4), the program returns u = 0, d = 0."""
    from controllers.cbf import LinearSystem

    A = np.array([[0.3, 0.2], [-0.1, 0.4]])
    system = LinearSystem(A, D_18)
    clf = QuadraticCLF(lyapunov_matrix(A, np.eye(2)), c3=0.5)
    config = CbfClfConfig(p=10.0, u_min=-5.0, u_max=5.0)
    ctrl = CbfClfController(system, clf, None, config, solver="exact")
    traj = simulate(ctrl, np.array([2.0, -1.0]), 10)
    np.testing.assert_array_equal(traj.d, 0.0)
    np.testing.assert_array_equal(traj.u, 0.0)
    for k in range(10):
        x = traj.x[k]
        assert clf.value(traj.x[k + 1]) - clf.value(x) <= -0.5 * (x @ x) + 1e-12
