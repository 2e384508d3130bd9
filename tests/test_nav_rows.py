"""The D-CLF and D-CBF rows against the footstep map they linearize (eqs. 26-29)."""

import math

import numpy as np
import pytest

from controllers.errors import ParameterError
from controllers.navigation.barrier import EllipseBarrier
from controllers.navigation.clf import PathClf, centre_affine
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle
from controllers.navigation.paths import FunctionPath, PolylinePath

FMAP = FootstepMap(step_length=0.12, step_width=0.2, heading_gain=1.05, heading_bias=0.01)
STEPS = [Footstep(0.3, -0.2, 0.4, "left"), Footstep(-1.0, 0.5, -2.0, "right")]


@pytest.mark.parametrize("step", STEPS)
def test_centre_affine_matches_central_differences(step):
    for dphi0 in (0.0, 0.25):
        c, g = centre_affine(FMAP, step, dphi0)
        h = 1e-6
        fd = (FMAP.centre(FMAP.next(step, dphi0 + h)) - FMAP.centre(FMAP.next(step, dphi0 - h))) / (
            2 * h
        )
        np.testing.assert_allclose(g, fd, atol=1e-8)
        np.testing.assert_allclose(c + g * dphi0, FMAP.centre(FMAP.next(step, dphi0)), atol=1e-12)


@pytest.mark.parametrize("point", ["foot", "centre"])
@pytest.mark.parametrize("step", STEPS)
def test_barrier_rows_are_the_barrier_of_the_linearized_footstep(point, step):
    obstacles = [
        Obstacle(Ellipse((0.6, 0.1), (0.3, 0.1), 0.3)),
        Obstacle(Ellipse((-0.8, 0.9), (0.2, 0.5), -1.0), ConstantVelocity((0.3, -0.2))),
    ]
    bar = EllipseBarrier(obstacles, gamma=0.25, point=point)
    t = 1.7
    for dphi0 in (0.0, -0.2):
        rows = bar.rows(step, FMAP, t, dphi0)
        if point == "foot":
            c, g = FMAP.affine(step, dphi0)
            now = step.position
        else:
            c, g = centre_affine(FMAP, step, dphi0)
            now = FMAP.centre(step)
        for x in (-0.3, 0.0, 0.17):
            expected = [o.ellipse_at(t + FMAP.step_time).barrier(c + g * x) for o in obstacles]
            np.testing.assert_allclose((rows.alpha * x + rows.beta) * x + rows.delta, expected)
        np.testing.assert_allclose(
            rows.rhs, [0.75 * o.ellipse_at(t).barrier(now) for o in obstacles]
        )
        assert np.all(rows.alpha > 0.0)


def test_moving_obstacle_rows_use_the_next_touchdown_pose():
    o = Obstacle(Ellipse((1.0, 0.0), (0.3, 0.3)), ConstantVelocity((-1.0, 0.0)))
    bar = EllipseBarrier([o], gamma=1.0)
    step = Footstep(0.0, 0.0, 0.0, "left")
    rows = bar.rows(step, FMAP, 0.0)
    nxt = FMAP.next(step, 0.0).position
    assert rows.delta[0] == pytest.approx(float(o.ellipse_at(FMAP.step_time).barrier(nxt)))
    assert rows.delta[0] != pytest.approx(float(o.ellipse.barrier(nxt)))


@pytest.mark.parametrize(
    "path",
    [
        FunctionPath("sine", amplitude=0.4, wavelength=3.0, x_start=-3.0),
        PolylinePath(((-2, -1), (0, 0.2), (1, 1), (2, 0)), interpolation="spline"),
    ],
)
@pytest.mark.parametrize("step", [STEPS[0], Footstep(0.1, 0.3, -0.3, "right")])
def test_clf_row_is_the_linearized_centre_error(path, step):
    tr = path.tracker() if isinstance(path, FunctionPath) else path.tracker(start=None)
    tr.update(FMAP.centre(step))
    row = PathClf(c3=0.2).rows(step, FMAP, tr)
    err = lambda x: tr.locate(FMAP.centre(FMAP.next(step, x))).error  # noqa: E731
    assert row.error == pytest.approx(tr.locate(FMAP.centre(step)).error)
    assert row.bound == pytest.approx(0.8 * row.error**2)
    assert row.e0 == pytest.approx(err(0.0))
    h = 1e-6
    assert row.e1 == pytest.approx((err(h) - err(-h)) / (2 * h), abs=1e-6)


def test_centre_error_does_not_zig_zag_on_a_straight_walk():
    fmap = FootstepMap()
    path = FunctionPath("line")
    step = Footstep(0.0, 0.1, 0.0, "left")
    for _ in range(6):
        tr = path.tracker()
        tr.update(fmap.centre(step))
        assert PathClf().rows(step, fmap, tr).error == pytest.approx(0.0, abs=1e-15)
        assert abs(step.y) == pytest.approx(0.1)  # the foot itself is off by half a width
        step = fmap.next(step, 0.0)


def test_bad_rows_parameters_are_named():
    with pytest.raises(ParameterError, match=r"^gamma = 0.0: must be in \(0, 1\]$"):
        EllipseBarrier([], gamma=0.0)
    with pytest.raises(ParameterError, match=r"^PathClf.c3 = 1.5: in \[0, 1\]$"):
        PathClf(c3=1.5)
    assert math.isfinite(EllipseBarrier([], gamma=0.5).values(np.zeros(2), 0.0).sum())


@pytest.mark.parametrize("point", ["foot", "centre"])
def test_next_points_and_grid_values_match_the_footstep_map(point):
    obstacles = [Obstacle(Ellipse((0.6, 0.1), (0.3, 0.1), 0.3)), Obstacle(Ellipse((1, 1), (1, 2)))]
    bar = EllipseBarrier(obstacles, gamma=0.5, point=point)
    step = STEPS[0]
    dphis = np.linspace(-0.4, 0.4, 9)
    pts = bar.next_points(step, FMAP, dphis)
    expected = [bar.where(FMAP.next(step, float(x)), FMAP) for x in dphis]
    np.testing.assert_allclose(pts, expected, atol=1e-12)
    grid = bar.values_grid(pts, 0.3)
    np.testing.assert_allclose(grid, [bar.values(p, 0.3) for p in pts], atol=1e-12)


def test_centres_of_mixed_motions_match_each_obstacle():
    from controllers.navigation.obstacles import Waypoints

    obstacles = [
        Obstacle(Ellipse((0.0, 0.0), (0.2, 0.2))),
        Obstacle(Ellipse((1.0, 0.0), (0.2, 0.2)), ConstantVelocity((0.1, -0.3))),
        Obstacle(Ellipse((2.0, 1.0), (0.2, 0.2)), Waypoints(((2, 1), (3, 1), (3, 2)), 0.5, True)),
        Obstacle(Ellipse((-1.0, 0.5), (0.2, 0.2)), ConstantVelocity((-0.2, 0.0))),
    ]
    bar = EllipseBarrier(obstacles, gamma=0.5)
    for t in (0.0, 1.3, 7.9):
        np.testing.assert_allclose(bar.centres(t), [o.center_at(t) for o in obstacles])
