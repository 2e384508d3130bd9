"""Ellipse barriers (eq. 29), conservative inflation, and obstacle motion."""

import math

import numpy as np
import pytest

from controllers.errors import ParameterError
from controllers.navigation.obstacles import (
    ConstantVelocity,
    Ellipse,
    Obstacle,
    Static,
    Waypoints,
    inflation_eps,
)


def offset_curve(e: Ellipse, r: float, n: int = 2000) -> np.ndarray:
    """(n, 2) boundary of the Minkowski sum of ``e`` and a disc of radius ``r``."""
    t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    a, b = e.semi_axes
    c, s = math.cos(e.yaw), math.sin(e.yaw)
    rot = np.array([[c, -s], [s, c]])
    x = np.column_stack((a * np.cos(t), b * np.sin(t))) @ rot.T
    normal = x @ e.matrix  # gradient of the barrier, outward (M is symmetric)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    return x + r * normal + np.asarray(e.center)


def test_barrier_is_eq29_for_an_axis_aligned_ellipse():
    e = Ellipse((1.0, -2.0), (0.5, 0.25))
    p = np.array([[1.3, -2.1], [0.0, 0.0], [1.5, -2.0]])
    expected = (p[:, 0] - 1.0) ** 2 / 0.25 + (p[:, 1] + 2.0) ** 2 / 0.0625 - 1.0
    np.testing.assert_allclose(e.barrier(p), expected)
    np.testing.assert_array_equal(e.contains(p), expected < 0)


def test_rotated_ellipse_boundary_and_axis_direction():
    e = Ellipse((0.2, 0.1), (1.0, 0.3), yaw=0.7)
    np.testing.assert_allclose(e.barrier(e.sample(50)), 0.0, atol=1e-12)
    tip = np.asarray(e.center) + 1.0 * np.array([math.cos(0.7), math.sin(0.7)])
    assert e.barrier(tip) == pytest.approx(0.0, abs=1e-12)
    side = np.asarray(e.center) + 0.9 * np.array([-math.sin(0.7), math.cos(0.7)])
    assert e.barrier(side) > 0.0


@pytest.mark.parametrize(
    ("axes", "yaw", "r"),
    [
        ((1.0, 0.05), 0.0, 0.3),
        ((0.3, 0.3), 0.0, 0.2),
        ((2.0, 0.4), 1.1, 0.14),
        ((0.1, 0.9), -0.4, 1.5),
    ],
)
def test_inflated_contains_the_minkowski_sum(axes, yaw, r):
    e = Ellipse((0.5, -0.3), axes, yaw)
    assert np.all(e.inflated(r).barrier(offset_curve(e, r)) <= 1e-12)


def test_growing_the_semi_axes_is_not_enough_for_a_thin_ellipse():
    e, r = Ellipse((0.0, 0.0), (1.0, 0.05)), 0.3
    naive = Ellipse(e.center, (1.0 + r, 0.05 + r))
    assert np.any(naive.barrier(offset_curve(e, r)) > 1e-3)


def test_inflation_eps_minimizes_the_area():
    rng = np.random.default_rng(0)
    t = np.linspace(-12.0, 12.0, 100_001)
    for a, b, r in rng.uniform(0.01, 3.0, (200, 3)):
        eps = np.exp(t)
        area = ((1 + eps) * a * a + (1 + 1 / eps) * r * r) * (
            (1 + eps) * b * b + (1 + 1 / eps) * r * r
        )
        e = Ellipse((0, 0), (a, b)).inflated(r)
        assert e.semi_axes[0] * e.semi_axes[1] <= math.sqrt(area.min()) * (1 + 1e-9)
        assert inflation_eps(a, b, r) > 0.0


def test_inflating_a_circle_is_exact():
    e = Ellipse((1.0, 2.0), (0.4, 0.4)).inflated(0.25)
    np.testing.assert_allclose(e.semi_axes, (0.65, 0.65), rtol=1e-12)
    assert Ellipse((0, 0), (1, 2)).inflated(0.0) == Ellipse((0, 0), (1, 2))


def test_constant_velocity_moves_the_centre_only():
    o = Obstacle(Ellipse((1.0, 0.0), (0.3, 0.2), 0.5), ConstantVelocity((0.2, -0.1)))
    e = o.ellipse_at(2.5)
    np.testing.assert_allclose(e.center, (1.5, -0.25))
    assert (e.semi_axes, e.yaw) == (o.ellipse.semi_axes, o.ellipse.yaw)
    assert o.ellipse_at(0.0) == o.ellipse
    assert Obstacle(o.ellipse).ellipse_at(100.0) == o.ellipse


def test_waypoints_without_loop_stop_at_the_end():
    w = Waypoints(((0.0, 0.0), (1.0, 0.0), (1.0, 2.0)), speed=0.5)
    o = Obstacle(Ellipse((0.0, 0.0), (0.2, 0.2)), w)
    np.testing.assert_allclose(o.center_at(0.0), (0.0, 0.0))
    np.testing.assert_allclose(o.center_at(1.0), (0.5, 0.0))
    np.testing.assert_allclose(o.center_at(3.0), (1.0, 0.5))
    np.testing.assert_allclose(o.center_at(6.0), (1.0, 2.0))
    np.testing.assert_allclose(o.center_at(60.0), (1.0, 2.0))
    assert w.route_length == pytest.approx(3.0)


def test_waypoints_with_loop_come_back_and_repeat():
    w = Waypoints(((0.0, 0.0), (1.0, 0.0), (1.0, 1.0)), speed=1.0, loop=True)
    period = 2.0 + math.sqrt(2.0)
    assert w.route_length == pytest.approx(period)
    o = Obstacle(Ellipse((0.0, 0.0), (0.2, 0.2)), w)
    np.testing.assert_allclose(o.center_at(2.0 + math.sqrt(2.0) / 2), (0.5, 0.5), atol=1e-12)
    for t in (0.3, 1.7, 2.9):
        np.testing.assert_allclose(o.center_at(t + 3 * period), o.center_at(t), atol=1e-9)


def test_waypoints_must_start_at_the_ellipse_centre():
    w = Waypoints(((1.0, 1.0), (2.0, 1.0)), speed=1.0)
    with pytest.raises(
        ParameterError,
        match=r"^Obstacle.ellipse.center = \(0.0, 0.0\): must equal the first waypoint \(1.0, 1",
    ):
        Obstacle(Ellipse((0.0, 0.0), (0.2, 0.2)), w)


def test_bad_parameters_are_named():
    with pytest.raises(ParameterError, match=r"^Ellipse.semi_axes\[1\] = -0.1: must be >= 0.01$"):
        Ellipse((0, 0), (1.0, -0.1))
    with pytest.raises(ParameterError, match=r"^Ellipse.semi_axes\[0\] = 1e-170: must be >= 0.01$"):
        Ellipse((0, 0), (1e-170, 1.0))  # 1 / a^2 would overflow
    with pytest.raises(
        ParameterError, match=r"^ConstantVelocity.velocity\[1\] = 101.0: must be in \[-100, 100\]$"
    ):
        ConstantVelocity((0.0, 101.0))
    with pytest.raises(ParameterError, match=r"^Ellipse.center = \(0, nan\): must be finite$"):
        Ellipse((0, float("nan")), (1, 1))
    with pytest.raises(ParameterError, match=r"^Waypoints.speed = -1.0: must be in \[0, 100\]$"):
        Waypoints(((0, 0), (1, 0)), speed=-1.0)
    with pytest.raises(
        ParameterError, match=r"^Waypoints.points = .*: must hold at least 2 points$"
    ):
        Waypoints(((0, 0),), speed=1.0)
    with pytest.raises(ParameterError, match=r"^Obstacle.motion = 3: must be Static\(\)"):
        Obstacle(Ellipse((0, 0), (1, 1)), 3)
    with pytest.raises(ParameterError, match=r"^Ellipse.inflated margin = -0.1: must be finite"):
        Ellipse((0, 0), (1, 1)).inflated(-0.1)
    assert not Obstacle(Ellipse((0, 0), (1, 1)), Static()).moving
