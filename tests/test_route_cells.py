"""The route field's free cells: a cell is free where the robot fits somewhere in it (one of
its 5 x 5 points), checked against a brute force over every point and obstacle, and a channel
narrower than a cell is open (or shut) whatever the grid's offset."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.navigation.distance import signed_distance
from controllers.navigation.obstacles import Ellipse, Obstacle
from controllers.navigation.route import ROUTE_SPACING, UNREACHABLE, RouteField
from controllers.navigation.route_cells import best_in_cells, near_cells

RADIUS = 0.2059  # the biped's half width on its identified map, bound included [m]


def _reference_free(obstacles, xs, ys, radius):
    """(ny, nx) whether the robot fits at one of each cell's 25 points (a lattice a fifth of
    a cell apart about its centre), every point against every obstacle."""
    h = xs[1] - xs[0]
    off = np.array([(i, j) for i in range(-2, 3) for j in range(-2, 3)], float) * h / 5.0
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack((gx, gy), axis=-1)[:, :, None, :] + off  # (ny, nx, 25, 2)
    d = np.full(pts.shape[:3], np.inf)
    for o in obstacles:
        e = o.ellipse
        d = np.minimum(d, signed_distance(pts, np.array(e.center), np.array(e.semi_axes), e.yaw))
    return d.max(axis=2) >= radius


@pytest.mark.parametrize("seed", range(6))
def test_free_cells_are_where_one_of_the_25_points_fits(seed):
    rng = np.random.default_rng(seed)
    obstacles = [
        Obstacle(
            Ellipse(
                tuple(rng.uniform(-1.0, 1.0, 2)),
                tuple(rng.uniform([0.02, 0.02], [0.6, 0.6])),
                float(rng.uniform(-np.pi, np.pi)),
            )
        )
        for _ in range(int(rng.integers(1, 6)))
    ]
    lo = rng.uniform(-1.6, -1.4, 2)
    field = RouteField(obstacles, np.array([[1.4, 1.4]]), lo, lo + 3.0, RADIUS)
    ny, nx = field.shape
    xs = field.origin[0] + ROUTE_SPACING * np.arange(nx)
    ys = field.origin[1] + ROUTE_SPACING * np.arange(ny)
    want = _reference_free(obstacles, xs, ys, RADIUS)
    assert np.array_equal(field.free, want)
    # the centres alone shut some of these cells: the rule is not the centre rule
    centre = np.full(ny * nx, np.inf)
    ci, _, d = near_cells(obstacles, xs, ys, RADIUS)
    np.minimum.at(centre, ci, d)
    assert np.all(field.free.ravel() >= (centre >= RADIUS))


def test_cells_far_from_the_radius_are_not_looked_inside():
    xs = ys = np.arange(-1.0, 1.0, ROUTE_SPACING)
    obstacles = [Obstacle(Ellipse((0.0, 0.0), (0.3, 0.3), 0.0))]
    clear = np.full(len(xs) * len(ys), 5.0)
    pairs = near_cells(obstacles, xs, ys, RADIUS + ROUTE_SPACING)
    assert np.all(best_in_cells(obstacles, xs, ys, clear, RADIUS, pairs) == -np.inf)


def _posts(gap: float, dy: float) -> list[Obstacle]:
    return [Obstacle(Ellipse((0.0, dy + s * (gap / 2 + 1.0)), (0.3, 1.0), 0.0)) for s in (1, -1)]


@pytest.mark.parametrize("spare", [0.015, 0.02])
def test_a_channel_narrower_than_a_cell_is_open_at_every_grid_offset(spare):
    # the walking centre's free band in the gap is ``spare`` wide, less than a cell
    gap = 2 * RADIUS + spare
    for dy in np.linspace(0.0, ROUTE_SPACING, 11):
        field = RouteField(
            _posts(gap, dy),
            np.array([[1.0, dy]]),
            np.array([-1.2, -1.2]),
            np.array([1.2, 1.2]),
            RADIUS,
        )
        before = field.distance(np.array([[-1.0, dy]]))[0]
        assert before < 2.5, (spare, dy, before)  # through the gap, not round a 1 m post


def test_a_channel_the_robot_does_not_fit_stays_shut_at_every_grid_offset():
    gap = 2 * RADIUS - 0.002
    for dy in np.linspace(0.0, ROUTE_SPACING, 11):
        field = RouteField(
            _posts(gap, dy),
            np.array([[1.0, dy]]),
            np.array([-1.2, -1.2]),
            np.array([1.2, 1.2]),
            RADIUS,
        )
        # the box ends before the posts do: no way round either
        assert field.distance(np.array([[-1.0, dy]]))[0] >= UNREACHABLE - 1e-9
