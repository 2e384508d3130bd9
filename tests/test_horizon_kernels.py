"""The horizon search's fast paths against plain references, float for float: the disc cover's
barrier against every disc of every pair by ``signed_distance``, the swing's skipped rows, the
obstacle table against ``Obstacle.center_at``, the explicit sequences' all-depths evaluation
against the beam's own stances, the lazily held last layer against holding every stance, the
hold check's row limits against every value, and the route field against a per-obstacle,
per-cell reference."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from controllers.navigation import horizon_growth, search, search_hold, search_obstacles
from controllers.navigation.candidates import by_depth
from controllers.navigation.config import PlannerConfig
from controllers.navigation.cover import SoleCover, disc_clearance, sole_values, swing_values
from controllers.navigation.distance import signed_distance
from controllers.navigation.foot import BIPED_FOOT
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.horizon import HorizonPlanner
from controllers.navigation.lattice import STOP
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacle_table import ObstacleTable
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle, Waypoints
from controllers.navigation.paths import FunctionPath
from controllers.navigation.route import RouteField
from controllers.navigation.search import beam_search, evaluate, evaluate_groups
from controllers.navigation.search_data import HELD_UNSAFE, UNSAFE
from controllers.navigation.search_hold import hold_check
from controllers.navigation.search_obstacles import body_values, layer_keep

FMAP = FootstepMap(error_bound=0.01)
COVER = SoleCover.of(BIPED_FOOT)
PATH = FunctionPath("sine", amplitude=0.5, x_start=-1.0, x_end=30.0)


def _same(a, b) -> bool:
    """Whether two lattices hold the same commands."""
    return all(
        np.array_equal(getattr(a, f), getattr(b, f)) for f in ("dphi", "length", "side", "in_place")
    )


def _obstacles(rng, k, moving=0.5):
    out = []
    for _ in range(k):
        c = (float(rng.uniform(-0.5, 2.0)), float(rng.uniform(-1.0, 1.0)))
        a = float(rng.uniform(0.05, 0.4))
        b = a if rng.random() < 0.3 else float(rng.uniform(0.05, 0.4))
        e = Ellipse(c, (a, b), float(rng.uniform(-3, 3)))
        r = rng.random()
        if r < moving / 2:
            out.append(Obstacle(e, ConstantVelocity(tuple(rng.uniform(-0.4, 0.4, 2)))))
        elif r < moving:
            pts = (c, (c[0] + 0.5, c[1] - 0.3), (c[0] - 0.2, c[1] + 0.4))
            out.append(Obstacle(e, Waypoints(pts, speed=0.3, loop=True)))
        else:
            out.append(Obstacle(e))
    return out


@pytest.mark.parametrize("seed", range(4))
def test_obstacle_table_predicts_every_centre_as_center_at(seed):
    rng = np.random.default_rng(seed)
    obstacles = _obstacles(rng, 12)
    now, dt = float(rng.uniform(0, 3)), 0.45
    table = ObstacleTable.of(obstacles, now, dt, 6)
    for i, o in enumerate(obstacles):
        for j in range(7):
            t = now + dt * j
            assert np.array_equal(table.centres[j, i], o.center_at(t))
            assert np.array_equal(table.mids[j, i], o.center_at(t - 0.5 * dt))


def _soles(rng, m: int = 300):
    """8 static obstacles, their table, ``m`` random soles ``(x, y, heading)`` among them and
    each obstacle's growth [m]."""
    obstacles = _obstacles(rng, 8, moving=0.0)
    table = ObstacleTable.of(obstacles, 0.0, 0.45, 0)
    x, y = rng.uniform(-0.5, 2.0, m), rng.uniform(-1.0, 1.0, m)
    h = rng.uniform(-3, 3, m)
    return obstacles, table, (x, y, h), rng.uniform(0.0, 0.05, len(obstacles))


@pytest.mark.parametrize("seed", range(6))
def test_sole_values_equal_every_disc_of_every_pair(seed):
    obstacles, table, (x, y, h), grow = _soles(np.random.default_rng(10 + seed))
    m = len(x)
    cap = 0.3
    got = sole_values(x, y, h, table, table.centres[0], grow, COVER, cap)
    want = np.empty_like(got)
    c, s = np.cos(h), np.sin(h)
    for i in range(m):
        discs = np.column_stack((x[i] + c[i] * COVER.offsets, y[i] + s[i] * COVER.offsets))
        for k, o in enumerate(obstacles):
            e = o.ellipse
            if e.semi_axes[0] == e.semi_axes[1]:  # a circle: in closed form, as the cover
                d = (np.hypot(*(discs - e.center).T) - e.semi_axes[0]).min()
            else:
                d = signed_distance(discs, e.center, e.semi_axes, e.yaw).min()
            want[i, k] = min(d - COVER.radius - grow[k], cap)
    assert np.array_equal(got, want)
    assert (got < cap).any() and (got == cap).any()  # both kinds of pairs were met


@pytest.mark.parametrize("seed", range(4))
def test_sole_values_below_a_row_limit_are_the_exact_ones(seed):
    rng = np.random.default_rng(40 + seed)
    obstacles, table, (x, y, h), grow = _soles(rng)
    m = len(x)
    cap = 0.3
    below = rng.choice([-0.05, 0.0, 0.1, 0.5], m)
    full = sole_values(x, y, h, table, table.centres[0], grow, COVER, cap)
    got = sole_values(x, y, h, table, table.centres[0], grow, COVER, cap, below)
    top = np.minimum(cap, below)[:, None]
    exact = full < top
    assert exact.any() and (~exact).any()
    assert np.array_equal(got[exact], full[exact])
    assert (got[~exact] >= top.repeat(len(obstacles), axis=1)[~exact]).all()
    assert (got[~exact] == cap).any()  # some pairs were not computed at all


@pytest.mark.parametrize("seed", range(4))
def test_the_hold_check_computing_only_what_can_change_a_plan_ranks_every_plan_the_same(
    seed, monkeypatch
):
    planner, problem, start, _ = _decision(seed, True)
    result, _ = beam_search(problem, start, "left", planner.lattices(), 16)
    rows = by_depth([result.commands(i) for i in range(len(result.final))], problem.depth)
    lazy = evaluate(problem, start, "left", rows).final
    plain = search_hold.sole_values

    def every_value(*args):  # the same values without the row limit
        return plain(*args[:8])

    monkeypatch.setattr(search_hold, "sole_values", every_value)
    full = evaluate(problem, start, "left", rows).final
    for f in ("tier", "viol"):
        assert np.array_equal(getattr(lazy, f), getattr(full, f)), f
    for a, b in zip(lazy.score(problem.progress0), full.score(problem.progress0), strict=True):
        assert np.array_equal(a, b)
    assert (full.tier == HELD_UNSAFE).any() or (full.tier >= UNSAFE).any()


@pytest.mark.parametrize("seed", range(3))
def test_disc_clearance_of_any_disc_set_is_its_least_disc(seed):
    rng = np.random.default_rng(50 + seed)
    obstacles = [
        o
        for o in _obstacles(rng, 6, moving=0.0)
        if o.ellipse.semi_axes[0] != o.ellipse.semi_axes[1]
    ]
    table = ObstacleTable.of(obstacles, 0.0, 0.45, 0)
    p, n = 200, 5
    px, py = rng.uniform(-1, 2.5, (p, n)), rng.uniform(-1.5, 1.5, (p, n))
    radii = rng.uniform(0.02, 0.2, (p, n))  # a different radius for every disc
    ki = rng.integers(0, len(obstacles), p)
    ctr = table.centres[0][ki]
    limit = rng.uniform(-0.1, 0.4, p)
    got = disc_clearance(px, py, radii, ctr, ki, table, limit)
    for i in range(p):
        e = obstacles[ki[i]].ellipse
        pts = np.column_stack((px[i], py[i]))
        want = (signed_distance(pts, e.center, e.semi_axes, e.yaw) - radii[i]).min()
        if want < limit[i]:
            assert got[i] == want
        else:
            assert got[i] >= limit[i] or got[i] == want


@pytest.mark.parametrize("seed", range(4))
def test_swing_values_skip_only_rows_at_least_the_threshold(seed):
    rng = np.random.default_rng(20 + seed)
    obstacles = _obstacles(rng, 6, moving=0.0)
    table = ObstacleTable.of(obstacles, 0.0, 0.45, 0)
    m = 400
    start = (rng.uniform(-2, 4, m), rng.uniform(-3, 3, m), rng.uniform(-3, 3, m))
    end = tuple(a + rng.uniform(-0.3, 0.3, m) for a in start)
    grow = np.full(len(obstacles), 0.02)
    full = swing_values(start, end, table, table.mids[0], grow, COVER)
    fast = swing_values(start, end, table, table.mids[0], grow, COVER, skip_above=0.4)
    below = full < 0.4
    assert np.array_equal(fast[below], full[below])  # the same float below the threshold
    assert np.all(fast[~below] >= 0.4)  # at least the threshold elsewhere (inf if skipped)
    assert np.isinf(fast[~below]).any() and below.any() and (~below).any()


def _decision(seed, moving):
    rng = np.random.default_rng(30 + seed)
    obstacles = [
        Obstacle(o.ellipse, ConstantVelocity((-0.3, 0.0))) if moving else Obstacle(o.ellipse)
        for o in _obstacles(rng, 5, moving=0.0)
    ]
    planner = HorizonPlanner(
        PlannerConfig(), footstep_map=FMAP, limits=StepLimits(), obstacles=obstacles, path=PATH
    )
    step = Footstep(0.0, float(rng.uniform(-0.1, 0.1)), 0.0, "left")
    planner.prime(previous=FMAP.next(step, 0.0, stop=True), length=0.1, first=False)
    problem = planner.build_problem(step, 0.0, float(FMAP.centre(step)[0] + 1.0))
    return planner, problem, planner.start(problem, step), step


@pytest.mark.parametrize("moving", [False, True])
@pytest.mark.parametrize("seed", range(3))
def test_explicit_sequences_get_the_beams_own_floats(seed, moving):
    planner, problem, start, _ = _decision(seed, moving)
    result, _ = beam_search(problem, start, "left", planner.lattices(), 16)
    n = problem.depth
    best = result.commands()
    # the beam's best and a few of its other finals, evaluated as explicit sequences
    picks = [result.best, *range(0, len(result.final), max(1, len(result.final) // 5))]
    rows = [result.commands(i) for i in picks]
    out = evaluate(problem, start, "left", by_depth(rows, n))
    fin = result.final
    for j, i in enumerate(picks):
        for f in ("x", "y", "h", "cost", "progress", "bar", "other_bar"):
            assert np.array_equal(getattr(out.final, f)[j], getattr(fin, f)[i]), f
        if i == result.best:  # (the lazily held layer: the best is always held-checked)
            for f in ("tier", "viol", "worst"):
                assert getattr(out.final, f)[j] == getattr(fin, f)[i], f
    assert len(best) == n + 1


@pytest.mark.parametrize("seed", range(3))
def test_groups_evaluated_together_equal_each_alone(seed):
    planner, problem, start, _ = _decision(seed, True)
    result, _ = beam_search(problem, start, "left", planner.lattices(), 16)
    n = problem.depth
    a = by_depth([result.commands(i) for i in range(5)], n)
    b = by_depth([STOP.take(np.zeros(n + 1, int)), result.commands(7)], n)
    ga, gb = evaluate_groups(problem, start, "left", [a, b])
    for got, rows in ((ga, a), (gb, b)):
        want = evaluate(problem, start, "left", rows)
        assert got.best == want.best
        for (s1, l1), (s2, l2) in zip(got.layers, want.layers, strict=True):
            for f in ("x", "cost", "tier", "viol", "worst", "parent", "command", "bar"):
                assert np.array_equal(getattr(s1, f), getattr(s2, f)), f
            assert np.array_equal(l1.dphi, l2.dphi)
        assert _same(got.commands(got.best), want.commands(want.best))


@pytest.mark.parametrize("seed", range(4))
def test_lazily_held_last_layer_picks_what_holding_every_stance_picks(seed, monkeypatch):
    planner, problem, start, _ = _decision(seed, True)
    lazy, _ = beam_search(problem, start, "left", planner.lattices(), 16)
    monkeypatch.setattr(search, "hold_best", hold_check)
    full, _ = beam_search(problem, start, "left", planner.lattices(), 16)
    assert lazy.best == full.best
    assert _same(lazy.commands(), full.commands())
    for f in ("tier", "viol", "worst", "cost"):
        assert getattr(lazy.final, f)[lazy.best] == getattr(full.final, f)[full.best]


@pytest.mark.parametrize("tight", [False, True])
@pytest.mark.parametrize("seed", range(3))
def test_route_field_matches_a_per_obstacle_reference(seed, tight):
    rng = np.random.default_rng(40 + seed)
    obstacles = _obstacles(rng, 15, moving=0.0)
    obstacles.append(Obstacle(Ellipse((1.0, 0.5), (1.5, 0.1), 0.4)))  # a long wall
    goal, lo, hi, radius = np.array([[3.0, 0.2]]), np.array([-2.0, -2.0]), np.array([4.0, 2.5]), 0.2
    margin, cost = (0.04, 4.0) if tight else (0.0, 0.0)
    field = RouteField(obstacles, goal, lo, hi, radius, margin=margin, tight_cost=cost)
    ny, nx = field.shape
    h = field.spacing
    xs, ys = lo[0] + h * np.arange(nx), lo[1] + h * np.arange(ny)
    cells = np.column_stack([a.ravel() for a in np.meshgrid(xs, ys)])
    clear = np.full(len(cells), np.inf)
    for o in obstacles:
        e = o.ellipse
        clear = np.minimum(clear, signed_distance(cells, e.center, e.semi_axes, e.yaw))
    # a cell is free where the robot fits at one of its 25 points (a lattice a fifth of a cell
    # apart); a cell whose centre fits keeps the centre's clearance for the tight test
    off = h / 5.0 * np.array([(i, j) for i in range(-2, 3) for j in range(-2, 3)], float)
    inside = np.full((len(cells), len(off)), np.inf)
    for o in obstacles:
        e = o.ellipse
        pts = cells[:, None, :] + off[None, :, :]
        inside = np.minimum(inside, signed_distance(pts, e.center, e.semi_axes, e.yaw))
    clear = np.where(clear >= radius, clear, inside.max(axis=1))
    assert np.array_equal(field.free.ravel(), clear >= radius)
    slow = np.where((clear >= radius) & (clear < radius + margin), 1.0 + cost, 1.0).reshape(ny, nx)
    # the distances: the same graph built edge by edge, searched undirected
    node = np.arange(ny * nx).reshape(ny, nx)
    f = field.free
    edges = []

    def edge(a, b, w):
        edges.append((node[a], node[b], w * 0.5 * (slow[a] + slow[b])))

    for (di, dj), w in (((0, 1), h), ((1, 0), h), ((1, 1), math.sqrt(2) * h)):
        for i in range(ny - di):
            for j in range(nx - dj):
                if (
                    f[i, j]
                    and f[i + di, j + dj]
                    and (not (di and dj) or (f[i, j + 1] and f[i + 1, j]))
                ):
                    edge((i, j), (i + di, j + dj), w)
        if di and dj:  # the other diagonal
            for i in range(ny - 1):
                for j in range(nx - 1):
                    if f[i, j + 1] and f[i + 1, j] and f[i, j] and f[i + 1, j + 1]:
                        edge((i, j + 1), (i + 1, j), w)
    r, c, w = (np.array(v) for v in zip(*edges, strict=True))
    graph = csr_matrix((w, (r, c)), shape=(ny * nx, ny * nx))
    gi, gj = field.goal_cell
    want = dijkstra(graph, directed=False, indices=int(node[gi, gj])).reshape(ny, nx)
    np.testing.assert_allclose(field.dist, want, rtol=1e-12, atol=1e-12)


def _mixed_decision(seed):
    """A decision among static and moving obstacles, all near the robot's reach."""
    rng = np.random.default_rng(60 + seed)
    obstacles = [
        Obstacle(o.ellipse, ConstantVelocity((-0.2, 0.1))) if i % 3 == 0 else Obstacle(o.ellipse)
        for i, o in enumerate(_obstacles(rng, 12, moving=0.0))
    ]
    planner = HorizonPlanner(
        PlannerConfig(), footstep_map=FMAP, limits=StepLimits(), obstacles=obstacles, path=PATH
    )
    step = Footstep(0.0, float(rng.uniform(-0.1, 0.1)), 0.0, "left")
    planner.prime(previous=FMAP.next(step, 0.0, stop=True), length=0.1, first=False)
    problem = planner.build_problem(step, 0.0, float(FMAP.centre(step)[0] + 1.0))
    return planner, problem, planner.start(problem, step)


@pytest.mark.parametrize("seed", range(3))
def test_body_of_every_depth_at_once_equals_each_depth_against_the_whole_table(seed):
    _, problem, _ = _mixed_decision(seed)
    assert problem.statics is not None and problem.table.moving.any()
    rng = np.random.default_rng(seed)
    d, m = problem.depth + 1, 150
    stance = (rng.uniform(-0.3, 1.5, (d, m)), rng.uniform(-0.6, 0.6, (d, m)))
    other = tuple(a + rng.uniform(-0.2, 0.2, (d, m)) for a in stance)
    new = tuple(a + rng.uniform(-0.2, 0.2, (d, m)) for a in stance)
    stance, other, new = ((*f, rng.uniform(-1.0, 1.0, (d, m))) for f in (stance, other, new))
    flat = [tuple(a.ravel() for a in feet) for feet in (stance, other, new)]
    got = body_values(problem, *flat, 0).reshape(d, m)
    t = problem.table
    for j in range(d):  # the body cover's own call, every obstacle, the depth's growths
        want = problem.body.values(
            tuple(a[j] for a in stance),
            tuple(a[j] for a in other),
            tuple(a[j] for a in new),
            t,
            j + 1,
            problem.grow_sole[j + 1],
            problem.grow_swing[j + 1],
        )
        assert np.array_equal(got[j], want)
    assert (got < 0).any() and np.isfinite(got).any()


@pytest.mark.parametrize("seed", range(4))
def test_obstacles_dropped_from_a_layer_are_clear_of_every_check_by_the_cap(seed):
    _, problem, _ = _mixed_decision(seed)
    rng = np.random.default_rng(70 + seed)
    t, cap, depth, m = problem.table, problem.cap, 3, 200
    base = rng.uniform(-2.0, -1.4, 2)  # a corner of the obstacles' spread: some far
    sx, sy = base[0] + rng.uniform(0, 0.4, m), base[1] + rng.uniform(0, 0.3, m)
    ox, oy = sx + rng.uniform(-0.2, 0.2, m), sy + rng.uniform(-0.25, 0.25, m)
    x, y = sx + rng.uniform(-0.1, 0.2, m), sy + rng.uniform(-0.25, 0.25, m)
    h, oh = rng.uniform(-1, 1, m), rng.uniform(-1, 1, m)
    feet = (np.concatenate((x, sx, ox)), np.concatenate((y, sy, oy)))
    keep = layer_keep(problem, np.array([depth]), feet, [((x, y), (sx, sy), (ox, oy))])
    assert keep is not None and not keep.all()
    gone = t.subset(~keep)
    gs, gw = problem.grow_sole[depth][~keep], problem.grow_swing[depth][~keep]
    soles = sole_values(x, y, h, gone, gone.centres[depth], gs, problem.cover, cap)
    assert np.all(soles == cap)  # what the search fills in for them
    swings = swing_values((ox, oy, oh), (x, y, h), gone, gone.mids[depth], gw, problem.cover)
    assert np.all(swings >= cap)
    sh = rng.uniform(-1, 1, m)
    body = problem.body.values((sx, sy, sh), (ox, oy, oh), (x, y, h), gone, depth, gs, gw)
    assert np.all(body[np.isfinite(body)] >= cap)


@pytest.mark.parametrize("seed", range(3))
def test_the_layers_broad_phase_changes_no_plan(seed, monkeypatch):
    planner, problem, start = _mixed_decision(seed)
    fast, _ = beam_search(problem, start, "left", planner.lattices(), 16)
    fast_groups = evaluate(problem, start, "left", by_depth([fast.commands(0)], problem.depth))
    for module in (search, search_obstacles, horizon_growth):
        monkeypatch.setattr(module, "LAYER_BROAD", 10**9)  # every obstacle at every layer
    plain, _ = beam_search(replace(problem, statics=None), start, "left", planner.lattices(), 16)
    groups = evaluate(problem, start, "left", by_depth([plain.commands(0)], problem.depth))
    assert fast.best == plain.best and _same(fast.commands(), plain.commands())
    both = zip(fast.layers + fast_groups.layers, plain.layers + groups.layers, strict=True)
    for (a, _), (b, _) in both:
        for f in ("x", "h", "cost", "progress", "bar", "tier", "viol", "parent", "command"):
            assert np.array_equal(getattr(a, f), getattr(b, f)), f
        # a step's safety counts only below 0: so does the worst of it
        assert np.array_equal(np.minimum(a.worst, 0.0), np.minimum(b.worst, 0.0))
