"""Shutting the route field's tight channel where the detour search found no way along it
(``RouteCache.shut``): exactly the tight cells in the disc are blocked, the field's way then
goes round (or is gone), the field it was made from is untouched, and the cache keeps the
shut channel in every field it builds until it is cleared."""

from __future__ import annotations

import numpy as np

from controllers.navigation.local_path import LocalPath
from controllers.navigation.obstacles import Ellipse, Obstacle
from controllers.navigation.paths import FunctionPath
from controllers.navigation.route import ROUTE_MARGIN, TIGHT_COST, UNREACHABLE, RouteField
from controllers.navigation.route_cache import SHUT_RADIUS, RouteCache

RADIUS = 0.2059  # the biped's half width on its identified map, bound included [m]


def _posts(gap: float) -> list[Obstacle]:
    """Two 0.6 x 2 m posts across the x axis at x = 0, ``gap`` [m] apart."""
    return [Obstacle(Ellipse((0.0, s * (gap / 2 + 1.0)), (0.3, 1.0), 0.0)) for s in (1, -1)]


def _field(gap: float, half: float = 2.0) -> RouteField:
    return RouteField(
        _posts(gap),
        np.array([[1.5, 0.0]]),
        np.array([-1.5, -half]),
        np.array([1.5, half]),
        RADIUS,
        margin=ROUTE_MARGIN,
        tight_cost=TIGHT_COST,
    )


def test_the_tight_cells_in_the_disc_are_blocked_and_nothing_else():
    field = _field(2 * RADIUS + 0.03)  # a channel of tight cells through the gap
    disc = np.array([-0.1, 0.0, SHUT_RADIUS])
    shut = field.shut_tight(disc)
    assert shut is not None
    ny, nx = field.shape
    xs = field.origin[0] + field.spacing * np.arange(nx)
    ys = field.origin[1] + field.spacing * np.arange(ny)
    inside = (xs[None, :] - disc[0]) ** 2 + (ys[:, None] - disc[1]) ** 2 <= disc[2] ** 2
    closed = field.free & ~shut.free
    assert closed.any()
    assert np.array_equal(closed, field.tight & inside)
    assert not np.any(shut.free & ~field.free)  # nothing opened
    assert np.array_equal(shut.tight, field.tight & shut.free)
    # the field it was made from is as it was
    assert np.array_equal(field.free, _field(2 * RADIUS + 0.03).free)
    assert [d.tolist() for d in shut.shut] == [disc.tolist()]


def test_the_way_goes_round_once_the_channel_is_shut():
    field = _field(2 * RADIUS + 0.03, half=2.5)  # room round the posts' ends
    start = np.array([[-1.0, 0.0]])
    through = float(field.distance(start)[0])
    assert through < 3.5  # through the gap (tight cells cost 5x: 2.5 m straight)
    shut = field.shut_tight(np.array([-0.1, 0.0, SHUT_RADIUS]))
    round_ = float(shut.distance(start)[0])
    assert through < round_ < UNREACHABLE  # round a post's end, 2 m away
    # without room round the posts the way is gone
    boxed = _field(2 * RADIUS + 0.03).shut_tight(np.array([-0.1, 0.0, SHUT_RADIUS]))
    assert float(boxed.distance(start)[0]) >= UNREACHABLE - 1e-9


def test_nothing_to_shut_where_no_tight_cell_is_near():
    field = _field(2 * RADIUS + 0.03)
    assert field.shut_tight(np.array([-1.2, 0.0, 0.2])) is None  # open ground before the gap
    plain = RouteField(
        _posts(2 * RADIUS + 0.03),
        np.array([[1.5, 0.0]]),
        np.array([-1.5, -2.0]),
        np.array([1.5, 2.0]),
        RADIUS,
    )
    assert plain.shut_tight(np.array([0.0, 0.0, SHUT_RADIUS])) is None  # (no tight band)


def test_the_cache_keeps_the_shut_channel_until_cleared():
    posts = _posts(2 * RADIUS + 0.03)
    path = FunctionPath("line", x_end=12.0)
    centre = np.array([-1.0, 0.0])

    def build(cache: RouteCache, s0: float) -> RouteField:
        local = LocalPath.around(path, s0, behind=0.5, ahead=5.0)
        return cache.field(posts, local, s0, centre, 1.3, RADIUS, path=path)

    # the path starts at x = 0: the posts stand at s = 0, the robot at s = -1 (before it)
    cache = RouteCache()
    first = build(cache, 0.0)
    assert cache.shut(np.array([-0.1, 0.0])) is not None
    assert cache.shut(np.array([-0.1, 0.0])) is None  # (already shut: nothing changes)
    kept = build(cache, 0.0)  # the same goal and box: the shut copy is the field now
    assert kept is not first and len(kept.shut) == 1
    assert np.array_equal(kept.free, first.shut_tight(kept.shut[0]).free)
    rebuilt = build(cache, 1.0)  # the goal moved on: a new field, the channel still shut
    assert rebuilt is not kept and len(rebuilt.shut) == 1
    cache.clear()
    fresh = build(cache, 1.0)  # forgotten: the same field without the shut channel
    assert fresh.shut == () and np.array_equal(fresh.origin, rebuilt.origin)
    assert np.array_equal(rebuilt.free, fresh.shut_tight(rebuilt.shut[0]).free)
    assert fresh.free.sum() > rebuilt.free.sum()


def test_reopen_forgets_the_channels_shut_after_a_mark():
    # (the web preview's decision shuts nothing for good: HorizonPlanner.preview)
    posts = _posts(2 * RADIUS + 0.03)
    path = FunctionPath("line", x_end=12.0)
    local = LocalPath.around(path, 0.0, behind=0.5, ahead=5.0)
    cache = RouteCache()
    first = cache.field(posts, local, 0.0, np.array([-1.0, 0.0]), 1.3, RADIUS, path=path)
    mark = cache.shut_count
    cache.reopen(mark)  # nothing shut since: the field is kept
    assert cache.field(posts, local, 0.0, np.array([-1.0, 0.0]), 1.3, RADIUS) is first
    assert cache.shut(np.array([-0.1, 0.0])) is not None and cache.shut_count == mark + 1
    cache.reopen(mark)
    again = cache.field(posts, local, 0.0, np.array([-1.0, 0.0]), 1.3, RADIUS, path=path)
    assert cache.shut_count == mark and again.shut == ()
    assert np.array_equal(again.free, first.free)
