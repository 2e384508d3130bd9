"""Path error (eq. 27 and signed cross-track distance) against brute force, and the tracker."""

import math

import numpy as np
import pytest

from controllers.errors import ParameterError
from controllers.navigation.paths import FunctionPath, PolylinePath


def brute_force(path: PolylinePath, point: np.ndarray, n: int = 200_001) -> tuple[float, float]:
    """(unsigned distance, arc length) of the closest of n points sampled along the path."""
    s = np.linspace(0.0, path.length, n)
    dist = np.linalg.norm(path.point_at(s) - point, axis=1)
    i = int(np.argmin(dist))
    return float(dist[i]), float(s[i])


def brute_sign(path: PolylinePath, point: np.ndarray, s: float) -> float:
    h = 1e-4
    t = path.point_at(s + h) - path.point_at(s - h)  # wraps when closed, clamps when open
    r = point - path.point_at(s)
    return math.copysign(1.0, t[0] * r[1] - t[1] * r[0])


@pytest.mark.parametrize("kind", ["line", "sine"])
def test_function_path_error_is_eq27_with_its_gradient(kind):
    path = FunctionPath(kind, slope=0.3, offset=-0.2, amplitude=0.5, wavelength=3.0, phase=0.4)
    tr = path.tracker()
    for p in np.random.default_rng(0).uniform(-2, 5, (20, 2)):
        out = tr.locate(p)
        assert out.error == pytest.approx(p[1] - float(path.zeta(p[0])))
        h = 1e-6
        fd = [
            (tr.locate(p + dp).error - tr.locate(p - dp).error) / (2 * h)
            for dp in (np.array([h, 0.0]), np.array([0.0, h]))
        ]
        np.testing.assert_allclose(out.gradient, fd, atol=1e-6)


def test_function_path_length_and_end():
    path = FunctionPath("line", slope=0.75, x_start=1.0, x_end=5.0)
    assert path.length == pytest.approx(4.0 * 1.25)
    tr = path.tracker()
    tr.update(np.array([4.9, 0.0]))
    assert not tr.reached_end
    tr.update(np.array([5.05, 0.0]))
    assert tr.reached_end


@pytest.mark.parametrize("interpolation", ["linear", "spline"])
@pytest.mark.parametrize("closed", [False, True])
def test_signed_cross_track_error_matches_brute_force(interpolation, closed):
    rng = np.random.default_rng(1)
    pts = tuple(map(tuple, np.cumsum(rng.uniform(-1, 1.5, (6, 2)), axis=0)))
    path = PolylinePath(pts, closed=closed, interpolation=interpolation)
    for p in rng.uniform(-2, 6, (60, 2)):
        out = path.project(p, 0.0, path.length * (1 - 1e-12))
        dist, s = brute_force(path, p)
        assert abs(out.error) == pytest.approx(dist, abs=1e-4)
        # where brute force and the projection pick the same point, the sign agrees
        if dist > 1e-2 and np.linalg.norm(path.point_at(s) - out.closest) < 1e-3:
            assert math.copysign(1.0, out.error) == brute_sign(path, p, s)


def test_spline_passes_through_the_points():
    pts = ((0.0, 0.0), (1.0, 0.5), (2.0, -0.3), (2.5, 1.0))
    path = PolylinePath(pts, interpolation="spline")
    for p in pts:
        assert np.min(np.linalg.norm(path.vertices - np.array(p), axis=1)) < 1e-12
    assert path.length > PolylinePath(pts).length


def test_cross_track_gradient_by_finite_differences():
    path = PolylinePath(((0, 0), (2, 0), (3, 1), (3, 3)), interpolation="spline")
    for p in np.random.default_rng(2).uniform(0, 3, (30, 2)):
        out = path.project(p, 0.0, path.length)
        h = 1e-6
        fd = [
            (
                path.project(p + dp, 0, path.length).error
                - path.project(p - dp, 0, path.length).error
            )
            / (2 * h)
            for dp in (np.array([h, 0.0]), np.array([0.0, h]))
        ]
        if abs(out.error) > 1e-3:
            np.testing.assert_allclose(out.gradient, fd, atol=1e-5)


def test_left_is_positive_as_in_eq27():
    path = PolylinePath(((0, 0), (10, 0)))
    assert path.project(np.array([3.0, 0.4]), 0, 10).error == pytest.approx(0.4)
    assert path.project(np.array([3.0, -0.4]), 0, 10).error == pytest.approx(-0.4)


def test_u_turn_tracker_keeps_the_branch():
    # out along y = 0, back along y = 0.6: a walker at y = 0.35 is nearer the way back
    path = PolylinePath(((0, 0), (3, 0), (3, 0.6), (0, 0.6)))
    tr = path.tracker()
    progress = []
    for x in np.arange(0.0, 2.5, 0.1):
        tr.update(np.array([x, 0.35]))
        progress.append(tr.progress)
        assert abs(path.project(np.array([x, 0.35]), 0, path.length).error) < 0.35  # a trap
    np.testing.assert_allclose(progress, np.arange(0.0, 2.5, 0.1), atol=1e-12)
    assert tr.locate(np.array([2.4, 0.35])).error == pytest.approx(0.35)
    assert not tr.reached_end


def test_closed_loop_with_a_crossing_keeps_the_branch_and_ends_after_a_lap():
    t = np.linspace(0.0, 2.0 * math.pi, 400, endpoint=False)
    eight = np.column_stack((2.0 * np.sin(t), np.sin(t) * np.cos(t)))  # crosses itself at 0
    path = PolylinePath(tuple(map(tuple, eight)), closed=True)
    tr = path.tracker()
    step = 0.1
    s_true = np.arange(0.0, path.length + 3 * step, step)
    ends = []
    for s in s_true:
        p = path.point_at(s) + np.array([0.0, 0.05])
        tr.update(p)
        assert tr.progress == pytest.approx(s, abs=0.06)
        ends.append(tr.reached_end)
    first = ends.index(True)
    assert s_true[first] >= path.length - 0.06 and all(ends[first:])
    assert s_true[first - 1] < path.length


def test_open_path_end_detection():
    path = PolylinePath(((0, 0), (1, 0), (1, 1)))
    tr = path.tracker()
    for y in (0.0, 0.5, 0.9):
        tr.update(np.array([1.0, y]))
        assert not tr.reached_end
    tr.update(np.array([1.0, 1.08]))
    assert tr.reached_end
    tr.reset()
    assert tr.progress is None and not tr.reached_end


def test_path_parameters_are_validated():
    with pytest.raises(ParameterError, match=r"must hold at least 2 distinct points$"):
        PolylinePath(((0, 0), (0, 0)))
    with pytest.raises(ParameterError, match=r"must hold at least 3 distinct points$"):
        PolylinePath(((0, 0), (1, 0), (0, 0)), closed=True)
    with pytest.raises(ParameterError, match=r"^FunctionPath.x_end = 0.0: must be > x_start$"):
        FunctionPath("line", x_end=0.0)
    with pytest.raises(
        ParameterError, match=r"^FunctionPath.wavelength = 1e-300: must be in \[0.1, 10000\]$"
    ):
        FunctionPath("sine", wavelength=1e-300)
    with pytest.raises(ParameterError, match=r"^FunctionPath.kind = 'circle': 'line' or 'sine'$"):
        FunctionPath("circle")
    with pytest.raises(ParameterError, match=r"must be shorter than the loop"):
        PolylinePath(((0, 0), (1, 0), (0, 1)), closed=True).tracker(lookahead=5.0)


def _project_all_segments(path: PolylinePath, point: np.ndarray, s_lo: float, s_hi: float):
    """The window search over every segment with a mask (what project did before it searched
    only the window's index range): (error, progress, closest)."""
    _, start, delta, seg, s0, total = path._geometry
    m = len(seg)
    base = math.floor(s_lo / total) * total if path.closed else 0.0
    idx = np.concatenate((np.arange(m), np.arange(m))) if path.closed else np.arange(m)
    offs = np.concatenate((np.full(m, base), np.full(m, base + total))) if path.closed else 0.0
    lo_seg = s0[idx] + offs
    hit = (lo_seg + seg[idx] >= s_lo) & (lo_seg <= s_hi)
    if not hit.any():
        hit = np.zeros(len(idx), bool)
        hit[0 if s_hi < 0.0 else len(idx) - 1] = True
        s_lo, s_hi = -math.inf, math.inf
    idx, lo_seg = idx[hit], lo_seg[hit]
    a, d, length = start[idx], delta[idx], seg[idx]
    t = np.einsum("ij,ij->i", point - a, d) / length**2
    t = np.clip(t, np.clip((s_lo - lo_seg) / length, 0.0, 1.0), 1.0)
    t = np.minimum(t, np.clip((s_hi - lo_seg) / length, 0.0, 1.0))
    q = a + t[:, None] * d
    dist = np.linalg.norm(point - q, axis=1)
    j = int(np.argmin(dist))
    return float(dist[j]), float(lo_seg[j] + t[j] * length[j]), q[j]


@pytest.mark.parametrize("closed", [False, True])
def test_windowed_projection_equals_the_search_over_every_segment(closed):
    rng = np.random.default_rng(3)
    pts = tuple(map(tuple, rng.uniform(-2.0, 2.0, (9, 2)).tolist()))
    path = PolylinePath(pts, closed=closed, interpolation="spline")
    for _ in range(300):
        point = rng.uniform(-2.5, 2.5, 2)
        s_lo = float(rng.uniform(-1.0, 3.0 * path.length if closed else path.length + 1.0))
        s_hi = s_lo + float(rng.uniform(0.0, 0.9 if closed else 2.0) * min(path.length, 3.0))
        out = path.project(point, s_lo, s_hi)
        dist, progress, closest = _project_all_segments(path, point, s_lo, s_hi)
        assert abs(out.error) == dist  # bit for bit: the same segments, the same arithmetic
        assert out.progress == progress
        assert np.array_equal(out.closest, closest)
