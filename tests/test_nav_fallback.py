"""The fallbacks' fast paths against the plain computations they replace, bit for bit."""

import numpy as np
import pytest

from controllers.navigation.barrier import EllipseBarrier
from controllers.navigation.distance_barrier import DistanceBarrier
from controllers.navigation.fallback import best_turn_in_place, heading_grid, two_step_scores
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle, Waypoints
from controllers.navigation.turns import barrier_points, next_barrier_points, turned_in_place

FMAP = FootstepMap(step_length=0.12, step_width=0.2, heading_gain=1.05, heading_bias=0.01)


def _obstacles(rng, k: int, half: float = 1.5) -> list[Obstacle]:
    out = []
    for i, c in enumerate(rng.uniform(-half, half, (k, 2))):
        ellipse = Ellipse(tuple(c), tuple(rng.uniform(0.05, 0.4, 2)), float(rng.uniform(-3, 3)))
        motion = ConstantVelocity(tuple(rng.uniform(-0.2, 0.2, 2))) if i % 3 == 1 else None
        if i % 7 == 2:
            motion = Waypoints((tuple(c), tuple(c + 1.0)), 0.3, loop=True)
        out.append(Obstacle(ellipse) if motion is None else Obstacle(ellipse, motion))
    return out


@pytest.mark.parametrize("k", [0, 1, 7, 40, 3000])
def test_grid_values_equal_the_values_at_each_point(k):
    rng = np.random.default_rng(k)
    bar = EllipseBarrier(_obstacles(rng, k), gamma=0.4)
    points = rng.uniform(-2.0, 2.0, (37, 2))
    for t in (0.0, 0.45, 3.1):
        grid = bar.values_grid(points, t)
        assert grid.shape == (37, k)
        expected = np.array([bar.values(p, t) for p in points]).reshape(37, k)
        assert np.array_equal(grid, expected)


def test_kept_obstacle_centres_equal_fresh_ones_and_are_read_only():
    rng = np.random.default_rng(5)
    bar = EllipseBarrier(_obstacles(rng, 30), gamma=0.4)
    times = rng.uniform(-2.0, 9.0, 40)
    for t in np.concatenate((times, times[::-1], times)):
        got = bar.centres(float(t))
        assert np.array_equal(got, bar._centres_at(float(t)))
        assert np.array_equal(got, [o.center_at(float(t)) for o in bar.obstacles])
        with pytest.raises(ValueError, match="read-only"):
            got[0, 0] = 0.0


def _turn_by_every_candidate(bar, fmap, step, time, dphi_max):
    """best_turn_in_place as first written: every in-place turn of the grid, in order."""
    grid = heading_grid(dphi_max)
    turns = np.delete(grid, len(grid) // 2)
    now = (1.0 - bar.gamma) * bar.values(bar.where(step, fmap), time)
    later = time + fmap.step_time
    best, best_key = None, None
    for t in turns:
        turned = fmap.turn_in_place(step, float(t))
        b_turned = bar.values(bar.where(turned, fmap), later)
        if (b_turned - now).min() < 0.0:
            continue
        forward = bar.values_grid(bar.next_points(turned, fmap, grid), later + fmap.step_time)
        score = float((forward - (1.0 - bar.gamma) * b_turned).min(axis=1).max())
        ok, small = score >= 0.0, -abs(float(t))
        key = (ok, small if ok else score, score if ok else small)
        if best_key is None or key > best_key:
            best, best_key = float(t), key
    return best


@pytest.mark.parametrize("point", ["foot", "centre"])
def test_turn_in_place_equals_the_search_over_every_turn(point):
    rng = np.random.default_rng(11)
    kinds = {"none passes": 0, "found": 0}
    for trial in range(60):
        k = int(rng.choice([1, 3, 12, 300]))
        bar = EllipseBarrier(_obstacles(rng, k, half=0.8), gamma=0.3, point=point)
        step = Footstep(*rng.uniform(-0.3, 0.3, 2), float(rng.uniform(-3, 3)), "left")
        time = float(rng.uniform(0.0, 3.0))
        if bar.values(bar.where(step, FMAP), time).min() <= 0.0:
            continue
        dphi_max = float(rng.choice([0.3, 0.8]))
        got = best_turn_in_place(bar, FMAP, step, time, dphi_max=dphi_max)
        assert got == _turn_by_every_candidate(bar, FMAP, step, time, dphi_max), trial
        kinds["none passes" if got is None else "found"] += 1
    assert min(kinds.values()) > 0, kinds  # both outcomes were exercised


@pytest.mark.parametrize("point", ["foot", "centre"])
@pytest.mark.parametrize("side", ["left", "right"])
def test_batched_turns_are_the_footstep_maps_floats(point, side):
    rng = np.random.default_rng(2)
    bar = EllipseBarrier([], gamma=0.3, point=point)
    dphis = heading_grid(0.7)
    for _ in range(20):
        step = Footstep(*rng.uniform(-5.0, 5.0, 2), float(rng.uniform(-7.0, 7.0)), side)
        turns = rng.uniform(-1.0, 1.0, 9)
        heading, position = turned_in_place(FMAP, step, turns)
        turned = [FMAP.turn_in_place(step, float(t)) for t in turns]
        assert np.array_equal(heading, [s.heading for s in turned])
        assert np.array_equal(position, [s.position for s in turned])
        other = turned[0].side
        points = barrier_points(bar, FMAP, heading, position, other)
        assert np.array_equal(points, [bar.where(s, FMAP) for s in turned])
        forward = next_barrier_points(bar, FMAP, heading, position, other, dphis)
        assert np.array_equal(forward, [bar.next_points(s, FMAP, dphis) for s in turned])


@pytest.mark.parametrize("k", [5, 64, 65, 500])
@pytest.mark.parametrize("kind", ["containment", "distance"])
def test_bounded_two_step_scores_equal_the_full_max_min(k, kind):
    # the distance barrier's broad phase skips exact distances: the same floats all the same
    rng = np.random.default_rng(k)
    obstacles = _obstacles(rng, k, half=1.0)
    if kind == "distance":
        bar = DistanceBarrier(obstacles, radius=rng.uniform(0.0, 0.3, k), gamma=0.3)
    else:
        bar = EllipseBarrier(obstacles, gamma=0.3)
    points = rng.uniform(-1.2, 1.2, (6, 121, 2))
    b_now = bar.values_grid(rng.uniform(-1.2, 1.2, (6, 2)), 0.2)
    full = bar.values_grid(points.reshape(-1, 2), 0.65).reshape(6, 121, k)
    expected = (full - 0.7 * b_now[:, None, :]).min(axis=2).max(axis=1).tolist()
    assert two_step_scores(bar, points, b_now, 0.65) == expected
