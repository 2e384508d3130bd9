"""Exact signed distances to ellipses (points, discs, rectangles) against dense sampling, and
the distance D-CBF rows' forbidden intervals and the exact solver on them against brute force."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from controllers.navigation.distance import (
    distance_and_normal,
    ellipse_distance,
    offset_boundary,
    rectangle_corners,
    rectangle_distance,
    signed_distance,
)
from controllers.navigation.distance_barrier import DistanceBarrier, DistanceRows
from controllers.navigation.exact import solve
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.obstacles import Ellipse, Obstacle
from controllers.navigation.problem import ClfRow, NavProblem
from controllers.results import Status


def reference_distance(e: Ellipse, p: np.ndarray) -> float:
    """Dense boundary sampling, refined by a bracketed 1-D minimization; sign from eq. 29."""
    a, b = e.semi_axes
    c, s = math.cos(e.yaw), math.sin(e.yaw)

    def gap(t: float | np.ndarray) -> np.ndarray:
        x, y = a * np.cos(t), b * np.sin(t)
        return np.hypot(c * x - s * y + e.center[0] - p[0], s * x + c * y + e.center[1] - p[1])

    th = np.linspace(0.0, 2.0 * math.pi, 200_001)
    j = int(np.argmin(gap(th)))
    best = minimize_scalar(gap, bracket=(th[j - 1], th[j], th[j + 1]), tol=1e-14).fun
    best = min(best, float(gap(th[j])))
    return -best if float(e.barrier(p)) < 0.0 else best


def random_ellipse(rng: np.random.Generator) -> Ellipse:
    kind = rng.integers(4)
    axes = {0: (3.0, 0.08), 1: (0.08, 3.0), 2: (0.5, 0.5)}.get(kind, tuple(rng.uniform(0.02, 2, 2)))
    return Ellipse(tuple(rng.normal(0.0, 1.0, 2)), axes, float(rng.uniform(-4.0, 4.0)))


@pytest.mark.parametrize("seed", range(3))
def test_point_distance_matches_dense_sampling(seed):
    rng = np.random.default_rng(seed)
    for _ in range(80):
        e = random_ellipse(rng)
        scale = max(e.semi_axes) * rng.choice([0.01, 0.3, 1.0, 3.0])
        p = np.asarray(e.center) + rng.normal(0.0, 1.0, 2) * scale
        assert float(ellipse_distance(e, p)) == pytest.approx(reference_distance(e, p), abs=1e-9)


def test_signs_axes_centre_and_boundary():
    e = Ellipse((1.0, 2.0), (3.0, 0.08), 0.7)
    c, s = math.cos(0.7), math.sin(0.7)
    on_axis = [np.array([1.0, 2.0]) + t * np.array([c, s]) for t in (0.0, 1.0, 2.95, 3.5)]
    got = ellipse_distance(e, np.array(on_axis))
    # centre: the nearest boundary is the minor-axis vertex; beyond the tip, along the axis
    assert got[0] == pytest.approx(-0.08, abs=2e-12)  # the centre moved by _TINY
    assert got[1] < 0.0 and got[2] < 0.0 and got[3] == pytest.approx(0.5, abs=1e-12)
    boundary = e.sample(50)
    assert np.abs(ellipse_distance(e, boundary)).max() < 1e-12
    # a circle: centre distance minus the radius
    ring = Ellipse((0.0, 0.0), (0.4, 0.4))
    pts = np.random.default_rng(1).normal(0.0, 1.0, (200, 2))
    np.testing.assert_allclose(
        ellipse_distance(ring, pts), np.hypot(*pts.T) - 0.4, rtol=0.0, atol=1e-12
    )


def test_broadcasting_matches_one_at_a_time():
    rng = np.random.default_rng(2)
    pts = rng.normal(0.0, 1.0, (7, 1, 2))
    es = [random_ellipse(rng) for _ in range(5)]
    grid = signed_distance(
        pts,
        np.array([e.center for e in es])[None],
        np.array([e.semi_axes for e in es])[None],
        np.array([e.yaw for e in es])[None],
    )
    assert grid.shape == (7, 5)
    for j, e in enumerate(es):
        np.testing.assert_array_equal(grid[:, j], ellipse_distance(e, pts[:, 0]))


def test_normal_is_the_gradient():
    rng = np.random.default_rng(3)
    for _ in range(50):
        e = random_ellipse(rng)
        p = np.asarray(e.center) + rng.normal(0.0, 1.0, 2) * max(e.semi_axes)
        d, n = distance_and_normal(p, e.center, e.semi_axes, e.yaw)
        if abs(float(d)) < 1e-3:
            continue
        h = 1e-6
        fd = [
            (float(ellipse_distance(e, p + h * u)) - float(ellipse_distance(e, p - h * u))) / 2 / h
            for u in np.eye(2)
        ]
        if np.linalg.norm(fd) > 0.999:  # away from the medial axis, where it is not smooth
            np.testing.assert_allclose(n, fd, atol=1e-5)


def test_offset_boundary_is_at_the_distance():
    e = Ellipse((0.3, -0.2), (3.0, 0.08), 1.1)
    pts = offset_boundary(e, 0.25)
    np.testing.assert_allclose(ellipse_distance(e, pts), 0.25, atol=1e-12)


def test_rectangle_distance_matches_sampled_rectangle():
    rng = np.random.default_rng(4)
    size = (0.24, 0.13)
    for _ in range(25):
        e = random_ellipse(rng)
        centre = np.asarray(e.center) + rng.normal(0.0, 1.0, 2) * max(e.semi_axes) * 0.8
        heading = float(rng.uniform(-4.0, 4.0))
        got = rectangle_distance(e, centre, heading, size)
        u = np.linspace(-0.5, 0.5, 241)
        local = np.stack(np.meshgrid(u * size[0], u * size[1]), axis=-1).reshape(-1, 2)
        c, s = math.cos(heading), math.sin(heading)
        pts = centre + local @ np.array([[c, s], [-s, c]])
        sampled = float(ellipse_distance(e, pts).min())
        assert got <= sampled + 1e-12  # the minimum over the rectangle
        assert got >= sampled - 1e-3  # the sampling's spacing (1-Lipschitz)
        assert (got < 0.0) == bool(e.contains(pts).any() or got < -1e-3)
    corners = rectangle_corners(np.zeros(2), 0.0, size)
    assert corners.max(axis=0) == pytest.approx([0.12, 0.065])


def random_rows(rng: np.random.Generator, k: int) -> DistanceRows:
    es = [random_ellipse(rng) for _ in range(k)]
    c = rng.normal(0.0, 1.0, 2)
    g = rng.normal(0.0, 1.0, 2) * rng.uniform(0.1, 3.0)
    return DistanceRows(
        c,
        g,
        np.array([e.center for e in es]).reshape(-1, 2),
        np.array([e.semi_axes for e in es]).reshape(-1, 2),
        np.array([e.yaw for e in es]),
        rng.uniform(0.0, 0.3, k),
        rng.uniform(-0.6, 0.6, k),  # also rho = radius + rhs < 0: deep inside
    )


def test_forbidden_intervals_are_exactly_where_rows_fail():
    rng = np.random.default_rng(5)
    xs = np.linspace(-3.0, 3.0, 6001)
    for _ in range(60):
        rows = random_rows(rng, 1)
        values = rows.margins(xs)[:, 0]
        lo, hi = rows.forbidden()
        if not len(lo):
            assert values.min() >= -1e-9
            continue
        inside = (xs > lo[0] + 1e-9) & (xs < hi[0] - 1e-9)
        assert np.all(values[inside] < 1e-9) and np.all(values[~inside] >= -1e-9)
        for end in (lo[0], hi[0]):
            if np.isfinite(end):
                assert rows.margins(end)[0] == pytest.approx(0.0, abs=1e-8)


@pytest.mark.parametrize("seed", range(2))
def test_exact_solver_on_distance_rows_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    grid = np.linspace(-0.3, 0.3, 6001)
    for _ in range(60):
        k = int(rng.integers(0, 5))
        rows = random_rows(rng, k)
        clf = ClfRow(rng.normal(0.0, 0.3), rng.normal(0.0, 0.2), abs(rng.normal(0.0, 0.05)), 0.0)
        problem = NavProblem(clf, rows, 0.3, float(rng.choice([1.0, 10.0, 100.0])))
        sol = solve(problem)
        ok = rows.margins(grid).min(axis=1, initial=0.0) >= 0.0
        if not ok.any():
            assert sol.status == Status.INFEASIBLE or problem.margins(sol.dphi).min() >= -1e-9
            continue
        assert sol.status == Status.OPTIMAL and abs(sol.dphi) <= 0.3
        assert problem.margins(sol.dphi).min(initial=0.0) >= -1e-9
        best = float(problem.objective(grid[ok]).min())
        assert sol.objective <= best + 1e-12
        assert sol.objective >= best - 1e-3 * (1.0 + best)  # the grid's resolution


def test_tangent_rows_are_inner_approximations():
    rng = np.random.default_rng(6)
    for _ in range(40):
        rows = random_rows(rng, 3)
        x0 = float(rng.uniform(-0.3, 0.3))
        slope, bound = rows.tangent(x0)
        for x in np.linspace(-0.3, 0.3, 31):
            holds = slope * x >= bound
            assert np.all(rows.margins(x)[holds] >= -1e-9)


def test_the_barrier_never_says_safe_where_the_sampled_footprint_overlaps():
    rng = np.random.default_rng(7)
    obstacles = [Obstacle(random_ellipse(rng)) for _ in range(6)]
    bar = DistanceBarrier(obstacles, radius=0.15, gamma=0.3)
    ring = 0.15 * np.column_stack(
        (np.cos(np.linspace(0, 2 * math.pi, 720)), np.sin(np.linspace(0, 2 * math.pi, 720)))
    )
    ring = np.vstack((ring, 0.5 * ring, [[0.0, 0.0]]))  # the disc: rings and the centre
    points = rng.normal(0.0, 1.5, (300, 2))
    h = bar.values_grid(points, 0.0)
    for i, p in enumerate(points):
        for j, o in enumerate(obstacles):
            overlaps = bool(o.ellipse.contains(p + ring).any())
            if overlaps:
                assert h[i, j] < 0.0
            elif h[i, j] < -1e-3:  # the disc misses the ellipse only between samples
                pytest.fail(f"h = {h[i, j]} but no sample overlaps")


def test_distance_rows_are_the_barrier_of_the_linearized_footstep():
    fmap = FootstepMap(step_length=0.1, step_width=0.2, step_time=0.4)
    rng = np.random.default_rng(8)
    obstacles = [Obstacle(random_ellipse(rng)) for _ in range(4)]
    bar = DistanceBarrier(obstacles, radius=0.2, gamma=0.3, point="centre")
    step = Footstep(0.1, -0.3, 0.4, "left")
    rows = bar.rows(step, fmap, 0.0)
    c, g = bar.affine(step, fmap)
    for x in (-0.2, 0.0, 0.1):
        np.testing.assert_allclose(
            rows.margins(x), bar.values(c + g * x, fmap.step_time) - rows.rhs, atol=1e-12
        )
    np.testing.assert_allclose(rows.rhs, 0.7 * bar.values(fmap.centre(step), 0.0))
