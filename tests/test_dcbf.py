"""The D-CBF rows: exponential (Proposition 4) and reciprocal (eq. 13) on the safe set (15)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers.cbf import AffineSafeSet, ExponentialCBF, ParameterError, ReciprocalCBF
from controllers.cbf.paper_examples import A_18, D_18, F_18, H_18, safe_set_18, system_18, system_19

SYSTEMS = [system_18(), system_19()]
finite = st.floats(-6, 6, allow_nan=False)


@pytest.mark.parametrize("system", SYSTEMS, ids=["eq18", "eq19"])
@pytest.mark.parametrize("gamma", [0.05, 0.5, 1.0])
def test_exponential_row_equals_the_condition_on_the_actual_step(system, gamma):
    cbf = ExponentialCBF(safe_set_18(), gamma)
    rng = np.random.default_rng(1)
    for _ in range(40):
        x, u = rng.uniform(-4, 4, 2), rng.uniform(-5, 5, 1)
        row = cbf.condition_row(system, x)
        x_next = system.step(x, u)
        # dB + gamma B = h(x+) - (1 - gamma) h(x) >= 0  <=>  row <= 0
        direct = -(safe_set_18().h(x_next) - (1 - gamma) * safe_set_18().h(x))
        assert row.value(u) == pytest.approx(direct, abs=1e-12)
        assert cbf.condition(x, x_next) == pytest.approx(direct, abs=1e-12)


def test_papers_r2_has_a_sign_slip_ours_matches_the_definition():
    """(17) prints r2 = -H (A + (1-gamma) I) x - (2-gamma) F; dB + gamma B = h+ - (1-gamma) h
    gives r2 = -H (A - (1-gamma) I) x - gamma F."""
    gamma, x = 0.4, np.array([2.0, -0.7])
    row = ExponentialCBF(safe_set_18(), gamma).condition_row(system_18(), x)
    ours = -H_18 @ (A_18 - (1 - gamma) * np.eye(2)) @ x - gamma * F_18
    printed = -H_18 @ (A_18 + (1 - gamma) * np.eye(2)) @ x - (2 - gamma) * F_18
    assert row.r == pytest.approx(ours, abs=1e-12)
    assert abs(row.r - printed) > 0.5
    np.testing.assert_allclose(row.q, -H_18 @ D_18)  # q2 = -H D as printed


@settings(max_examples=200, deadline=None)
@given(x1=st.floats(1.5 + 1e-3, 8), x2=finite, u=st.floats(-20, 20), gamma=st.floats(1e-3, 1))
def test_reciprocal_row_is_exactly_the_raw_condition(x1, x2, u, gamma):
    """For h(x_k) > 0: the affine row holds iff h(x_{k+1}) > 0 and 1/h+ - 1/h - gamma h <= 0."""
    system, cbf = system_19(), ReciprocalCBF(safe_set_18(), gamma)
    x = np.array([x1, x2])
    u = np.array([u])
    x_next = system.step(x, u)
    h, h_next = cbf.safe_set.h(x), cbf.safe_set.h(x_next)
    row_value = cbf.condition_row(system, x).value(u)
    raw_ok = h_next > 0 and 1 / h_next - 1 / h - gamma * h <= 0
    margin = abs(h_next - cbf.bound(x))
    if margin > 1e-9 * max(1.0, abs(h_next)):  # away from the boundary of the row
        assert (row_value <= 0) == raw_ok
    if row_value < -1e-9:
        assert cbf.condition(x, x_next) <= 0


def test_reciprocal_raw_condition_is_not_fooled_by_negative_h_next():
    """1/h+ < 0 for h+ < 0 would satisfy (13) as written; the condition reports +inf there."""
    cbf = ReciprocalCBF(safe_set_18(), 0.5)
    x = np.array([2.0, 0.0])
    x_unsafe = np.array([1.0, 0.0])
    assert 1 / cbf.safe_set.h(x_unsafe) - 1 / cbf.safe_set.h(x) - 0.5 * cbf.safe_set.h(x) < 0
    assert cbf.condition(x, x_unsafe) == np.inf
    row = cbf.condition_row(system_18(), x)
    u_unsafe = np.array([1.0 - 2.0])  # x+ = (x1 + 2 x2 + u, ...) = (1, ...)
    assert row.value(u_unsafe) > 0


@pytest.mark.parametrize("gamma", [0.0, -0.1, 1.5, float("nan")])
@pytest.mark.parametrize("cls", [ExponentialCBF, ReciprocalCBF])
def test_gamma_outside_0_1_is_refused(cls, gamma):
    with pytest.raises(ParameterError) as err:
        cls(safe_set_18(), gamma)
    assert str(err.value) == f"gamma = {gamma!r}: must be in (0, 1]"


def test_bad_safe_sets_are_refused():
    with pytest.raises(ParameterError) as err:
        AffineSafeSet([0.0, 0.0], 1.0)
    assert str(err.value) == "H = [0.0, 0.0]: expected a nonzero row"
    with pytest.raises(ParameterError) as err:
        AffineSafeSet([1.0, 0.0], float("inf"))
    assert str(err.value) == "F = inf: expected a finite offset"
    with pytest.raises(ParameterError) as err:
        AffineSafeSet([1.0, 0.0, 0.0], 1.0).next_row(system_18(), np.zeros(2))
    assert str(err.value) == "H = array([1., 0., 0.]): expected 2 entries (state size)"
