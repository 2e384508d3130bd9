"""The paper mode solves eq. 30 globally on the footstep map: against a 200,001-point brute force
on the map (CLF and barriers evaluated independently of the planner), the fallbacks' ranking by
the real foot's barrier, and the certified forbidden intervals on the map's arc."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.angles import wrap
from controllers.navigation.arc_rows import ArcRows, feasible_intervals
from controllers.navigation.distance import signed_distance
from controllers.navigation.distance_barrier import DistanceBarrier
from controllers.navigation.fallback import heading_grid
from controllers.navigation.footprint import obstacle_speed
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle
from controllers.navigation.paths import FunctionPath
from controllers.navigation.planner import NavigationPlanner, PlannerConfig
from controllers.results import Fallback, Status

BRUTE = 200_001
DPHI_MAX = 0.3
SPACING = 2.0 * DPHI_MAX / (BRUTE - 1)  # [rad]


def _rot(phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.cos(phi), np.sin(phi)


def brute_force(planner: NavigationPlanner, step: Footstep, t: float):
    """``(x, J, safe)`` over the 200,001 headings of the box, computed from the footstep map's
    equations and the path's formula, not from the planner's rows."""
    cfg, fmap, path = planner.config, planner.footstep_map, planner.path
    x = np.linspace(-cfg.dphi_max, cfg.dphi_max, BRUTE)
    phi = step.heading + fmap.heading_gain * x + fmap.heading_bias
    c, s = _rot(phi)
    fwd, lat = fmap.offset(step.side, False)
    nx, ny = step.x + c * fwd - s * lat, step.y + s * fwd + c * lat  # eq. 25
    _, half = fmap.offset("right" if step.side == "left" else "left", True) * 0.5
    cx, cy = nx - s * half, ny + c * half  # the next centre point
    # the barrier: the next centre point's distance to each obstacle at the next touchdown
    inf = planner.inflation
    speed = np.array([obstacle_speed(o) for o in planner.obstacles])
    radius = inf.total + inf.centre_offset + fmap.step_time * speed
    centre_now = fmap.centre(step)
    later = t + fmap.step_time
    safe = np.ones(BRUTE, bool)
    for i, o in enumerate(planner.obstacles):
        e_now, e_next = o.ellipse_at(t), o.ellipse_at(later)
        h_now = float(signed_distance(centre_now, e_now.center, e_now.semi_axes, e_now.yaw))
        rhs = (1.0 - cfg.gamma) * (h_now - radius[i])
        # only where the cheap bound (centre distance - larger semi-axis) cannot clear it
        gap = np.hypot(cx - e_next.center[0], cy - e_next.center[1]) - max(e_next.semi_axes)
        near = gap - radius[i] < rhs
        pts = np.column_stack((cx[near], cy[near]))
        h = signed_distance(pts, e_next.center, e_next.semi_axes, e_next.yaw)
        safe[near] &= h - radius[i] >= rhs
    # the CLF at the walking-line point: the centre point at x = 0 plus the forward advance
    # turned to the new heading (the half-width lever arm held)
    c0, s0 = _rot(np.array(step.heading + fmap.heading_bias))
    ref = fmap.centre(fmap.next(step, 0.0))
    px, py = ref[0] + fwd * (c - c0), ref[1] + fwd * (s - s0)
    e = py - path.zeta(px)
    # the path's direction where the next centre point lands at x = 0 (held over x)
    path_heading = math.atan(float(path.dzeta(ref[0])))
    psi = wrap(phi - (path_heading - np.arctan2(e, cfg.lookahead)))
    v_next = e * e + cfg.heading_weight * psi * psi
    here = fmap.centre(step)
    e_now = here[1] - float(path.zeta(here[0]))
    psi_now = wrap(
        step.heading - (math.atan(float(path.dzeta(here[0]))) - math.atan2(e_now, cfg.lookahead))
    )
    v_now = e_now**2 + cfg.heading_weight * psi_now**2
    d = np.maximum(v_next - (1.0 - cfg.c3) * v_now, 0.0)
    return x, x * x + cfg.p * d * d, safe


def random_situation(rng: np.random.Generator, moving: bool):
    """A planner and a stance with 1-8 obstacles, some of them right where the next steps go."""
    fmap = FootstepMap(step_length=0.1, step_width=0.2, heading_gain=float(rng.uniform(0.9, 1.1)))
    path = FunctionPath("sine", amplitude=float(rng.uniform(0.0, 0.5)), x_start=-20, x_end=20)
    step = Footstep(
        float(rng.uniform(-1, 1)),
        float(rng.uniform(-0.3, 0.3)),
        float(rng.uniform(-0.8, 0.8)),
        "left" if rng.uniform() < 0.5 else "right",
    )
    ahead = fmap.centre(fmap.next(step, 0.0))
    obstacles = []
    for j in range(int(rng.integers(1, 9))):
        axes = (float(rng.uniform(0.03, 0.6)), float(rng.uniform(0.03, 0.6)))
        if j < 2:  # about where the barrier binds: its radius (~0.4 m) plus a semi-axis out
            u = rng.normal(0.0, 1.0, 2)
            reach = 0.4 + float(rng.uniform(min(axes), max(axes))) + rng.uniform(-0.1, 0.15)
            centre = ahead + reach * u / np.linalg.norm(u)
        else:
            centre = ahead + rng.normal(0.0, 0.35 if rng.uniform() < 0.3 else 1.5, 2)
        motion = ConstantVelocity(tuple(rng.uniform(-0.3, 0.3, 2))) if moving and j % 2 else None
        ellipse = Ellipse(tuple(centre), axes, float(rng.uniform(-3, 3)))
        obstacles.append(Obstacle(ellipse, motion) if motion else Obstacle(ellipse))
    config = PlannerConfig(mode="paper", p=float(rng.choice([1e2, 1e4])), dphi_max=DPHI_MAX)
    planner = NavigationPlanner(config, footstep_map=fmap, path=path, obstacles=obstacles)
    return planner, step


def _objective_tolerance(j: np.ndarray, k: int) -> float:
    """How far the brute force's best grid value can lie above the true minimum at grid index
    ``k``: the objective's change over one spacing, plus 1e-9 relative."""
    lo, hi = max(k - 1, 0), min(k + 1, len(j) - 1)
    return float(max(abs(j[hi] - j[k]), abs(j[k] - j[lo]))) + 1e-9 * (1.0 + abs(float(j[k])))


@pytest.mark.parametrize("moving", [False, True])
def test_paper_mode_matches_a_brute_force_on_the_map(moving):
    rng = np.random.default_rng(14 + moving)
    n, active, infeasible = 0, 0, 0
    while n < 160:
        planner, step = random_situation(rng, moving)
        if planner.barrier_values(step, 0.0).min() <= 0.0:
            continue  # the stance must be safe
        n += 1
        t = float(rng.uniform(0.0, 3.0))
        x, j, safe = brute_force(planner, step, t)
        dec = planner.decide(step, t)
        if not safe.any():
            infeasible += 1
            assert dec.status == Status.INFEASIBLE, (n, dec)
            continue
        # a safe heading exists: the planner must find it, and one at least as good
        assert dec.status == Status.OPTIMAL and dec.fallback == Fallback.NONE, (n, dec)
        assert planner.true_margins(step, t, dec.dphi).min() >= -1e-9
        k = int(np.argmin(np.where(safe, j, np.inf)))
        ours = dec.dphi**2 + planner.config.p * dec.d**2
        assert ours <= j[k] + 1e-9 * (1.0 + j[k]), (n, ours, j[k])
        assert j[k] - ours <= _objective_tolerance(j, k), (n, ours, j[k], dec.dphi, x[k])
        # a row mattered: active at the optimum, or the box's own minimizer is unsafe
        active += bool(dec.active.any()) or not safe[int(np.argmin(j))]
    print(f"{n} situations: {active} constrained, {infeasible} infeasible")
    assert active >= 20 and infeasible >= 3  # the rows mattered in many situations


def test_forbidden_intervals_on_the_arc_match_dense_sampling():
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(150):
        planner, step = random_situation(rng, moving=False)
        bar = DistanceBarrier(planner.obstacles, radius=0.2, gamma=0.3, point="centre")
        rhs = rng.uniform(-0.1, 0.3, len(planner.obstacles))
        rows = ArcRows(bar, step, planner.footstep_map, 0.0, rhs)
        lo, hi = rows.forbidden(DPHI_MAX)
        x = np.linspace(-DPHI_MAX, DPHI_MAX, 20_001)
        bad = (rows.margins(x) < 0.0).any(axis=1)
        inside = np.zeros(len(x), bool)
        for a, b in zip(lo, hi, strict=True):
            inside |= (x > a) & (x < b)
        # every failing sample is forbidden; a forbidden sample fails or is within the nudge
        assert not (bad & ~inside).any()
        if len(lo):
            gap = np.abs(x[:, None] - np.concatenate((lo, hi))[None]).min(axis=1)
            assert not (inside & ~bad & (gap > 1e-9)).any()
        ok = feasible_intervals(lo, hi, DPHI_MAX)
        for a, b in ok:
            assert rows.margins(np.array([a, b])).min() >= -1e-12
        checked += bool(bad.any())
    assert checked >= 25


def test_an_arc_can_cross_a_thin_wall_twice():
    # a thin wall parallel to the chord of the arc of next footsteps, between the chord and
    # the arc's middle: the arc crosses it twice, so the row forbids two intervals
    fmap = FootstepMap(step_length=1.0)
    step = Footstep(0.0, 0.0, 0.0, "right")
    bar = DistanceBarrier([], radius=0.0, gamma=0.3, point="foot")
    p0, p1, p2 = bar.next_points(step, fmap, np.array([-0.3, 0.0, 0.3]))
    mid = 0.5 * (p0 + p2)
    centre = mid + 0.5 * (p1 - mid)
    wall = Obstacle(Ellipse(tuple(centre), (0.6, 0.01), math.atan2(*(p2 - p0)[::-1])))
    bar = DistanceBarrier([wall], radius=0.0, gamma=0.3, point="foot")
    rows = ArcRows(bar, step, fmap, 0.0, np.array([0.0]))
    lo, hi = rows.forbidden(0.3)
    assert len(lo) == 2 and hi[0] < 0.0 < lo[1]
    assert rows.margins(0.0)[0] > 0.0 and rows.margins(0.3)[0] > 0.0
    for a, b in zip(lo, hi, strict=True):  # the ends are the roots (to the nudge)
        assert np.abs(rows.margins(np.array([a, b]))).max() < 1e-9
        assert rows.margins(0.5 * (a + b))[0] < 0.0


def test_max_min_barrier_ranks_by_the_real_foot():
    # two obstacles closing in: no heading, no stop satisfies every row, so max_min_barrier.
    # Ranked at the centre point (grown by half the step width) stepping in place would win
    # with the foot 0.04 m clear; ranked by the real foot a forward step keeps it 0.10 m clear
    fmap = FootstepMap()
    path = FunctionPath("line", x_start=-5, x_end=5)
    obstacles = [
        Obstacle(
            Ellipse((-0.4925, -0.0216), (0.1893, 0.8965), 0.1009),
            ConstantVelocity((0.1302, 0.0057)),
        ),
        Obstacle(
            Ellipse((0.315, 0.6852), (0.2319, 0.6889), 0.4139), ConstantVelocity((-0.0892, -0.1941))
        ),
    ]
    config = PlannerConfig(mode="paper", fallback="stop")
    planner = NavigationPlanner(config, footstep_map=fmap, path=path, obstacles=obstacles)
    step = Footstep(0.0, 0.1, 0.0, "left")
    dec = planner.decide(step, 0.0)
    assert dec.fallback == Fallback.MAX_MIN_BARRIER
    # every candidate: the forward headings of the grid, and stepping in place
    grid = heading_grid(config.dphi_max)
    cands = [(float(g), fmap.next(step, float(g)), False) for g in grid]
    cands.append((0.0, fmap.turn_in_place(step, 0.0), True))
    inf, later = planner.inflation, fmap.step_time

    def foot_barrier(foot: Footstep) -> float:
        """The real foot's barrier: its footprint disc (plus the motion term) to each obstacle
        at the next touchdown, computed here from the obstacles' own poses."""
        return min(
            float(signed_distance(foot.position, e.center, e.semi_axes, e.yaw))
            - inf.total
            - later * obstacle_speed(o)
            for o in planner.obstacles
            for e in [o.ellipse_at(later)]
        )

    best = max(cands, key=lambda c: foot_barrier(c[1]))
    assert (dec.dphi, dec.stop) == (best[0], best[2])
    assert not dec.stop  # the enlarged centre point's ranking would have stepped in place
    stay = foot_barrier(fmap.turn_in_place(step, 0.0))
    assert foot_barrier(dec.next_step) > stay + 0.05
    np.testing.assert_allclose(dec.barriers.min(), foot_barrier(dec.next_step), atol=1e-12)
