"""Gait building blocks: Bezier virtual constraints (eq. 22) and ZMP preview control."""

import numpy as np
import pytest

from robot.bezier import (
    LIFT_ALPHA,
    bernstein,
    bezier,
    bezier_rate,
    end_of_step,
    end_of_step_scalar,
    fit_bezier,
    lift_scalar,
)
from robot.zmp_preview import PreviewConfig, ZmpPreview


def test_bernstein_basis_is_a_partition_of_unity():
    tau = np.linspace(0, 1, 11)
    np.testing.assert_allclose(bernstein(tau, 5).sum(axis=-1), 1.0, atol=1e-14)


def test_bezier_rate_matches_central_differences():
    alpha = np.array([0.1, -0.4, 0.3, 0.9, 0.2, -0.1])
    tau, h = np.linspace(0.05, 0.95, 7), 1e-6
    fd = (bezier(tau + h, alpha) - bezier(tau - h, alpha)) / (2 * h)
    np.testing.assert_allclose(bezier_rate(tau, alpha), fd, atol=1e-7)


def test_fit_bezier_recovers_coefficients():
    alpha = np.array([[0.0, 1.0], [0.5, -1.0], [0.2, 0.3], [1.0, 0.0]])
    tau = np.linspace(0, 1, 30)
    np.testing.assert_allclose(fit_bezier(tau, bezier(tau, alpha), 3), alpha, atol=1e-12)


@pytest.mark.parametrize("beta", [0.3, -0.05, np.array([0.1, -0.2, 0.05])])
def test_end_of_step_term_of_eq_22(beta):
    beta = np.asarray(beta, dtype=float)
    np.testing.assert_allclose(end_of_step(0.0, beta), 0.0, atol=1e-15)
    np.testing.assert_allclose(end_of_step(1.0, beta), beta, atol=1e-15)
    h = 1e-6
    for tau in (h, 1 - h):  # zero slope at both ends
        slope = (end_of_step(tau + h / 2, beta) - end_of_step(tau - h / 2, beta)) / h
        np.testing.assert_allclose(slope, 0.0, atol=1e-5)


def test_scalar_fast_paths_equal_the_bezier_forms():
    for tau in np.linspace(0, 1, 13):
        assert end_of_step_scalar(tau) == pytest.approx(float(end_of_step(tau, 1.0)), abs=1e-14)
        assert lift_scalar(tau) == pytest.approx(float(bezier(tau, LIFT_ALPHA)), abs=1e-14)
    assert lift_scalar(0.5) == pytest.approx(1.0)


def test_zmp_preview_tracks_a_step_and_settles_the_com_over_it():
    dt = 0.005
    z = ZmpPreview(PreviewConfig(dt=dt, com_height=0.8))
    n = z.n_preview
    total = 800
    ref = np.zeros((total + n + 1, 2))
    ref[200:, 0] = 0.1  # a 0.1 m ZMP step in x at t = 1 s, none in y
    z.reset(np.zeros(2))
    zmp, com = [], []
    for k in range(total):
        z.step(ref[k : k + n + 1])
        zmp.append(z.zmp())
        com.append(z.state[0, 0])
    zmp = np.array(zmp)
    # The preview moves the CoM before the step (anticipation) and settles on it.
    assert com[195] > 0.01
    assert z.state[0, 0] == pytest.approx(0.1, abs=1e-3)
    assert abs(z.state[1, 0]) < 1e-3
    assert np.abs(zmp[:, 1]).max() < 1e-12
    assert np.abs(zmp[-100:, 0] - 0.1).max() < 1e-3
