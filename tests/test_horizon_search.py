"""The horizon search against brute force: N = 2 on a coarse lattice, every sequence
enumerated and scored by an independent scalar implementation of the planner's definitions
(disc-covered soles and swings, the per-foot barrier decay, the walker's limits, the terminal
step in place, the cost, the end heading's cost to go)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from controllers.angles import wrap
from controllers.errors import ParameterError
from controllers.navigation.config import PlannerConfig
from controllers.navigation.distance import signed_distance
from controllers.navigation.foot import BIPED_FOOT
from controllers.navigation.footprint import obstacle_speed
from controllers.navigation.footstep_map import Footstep, FootstepMap, other_side
from controllers.navigation.horizon import HorizonPlanner
from controllers.navigation.lattice import COARSE, LatticeSpec, build_lattice
from controllers.navigation.limits import StepLimits
from controllers.navigation.local_path import LocalPath
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle
from controllers.navigation.paths import PolylinePath
from controllers.navigation.search import beam_search, total_cost
from controllers.navigation.search_data import SOONER

FMAP = FootstepMap(error_bound=0.01)
LIMITS = StepLimits()
PATH = PolylinePath(((-5.0, 0.0), (20.0, 0.0)))  # along x: progress = x - (-5), error = y


# --- the reference: one sequence at a time, scalar ----------------------------------------
def _discs(center, heading, length, half_width):
    """Disc centres and radius covering a box ``length`` long centred at ``center``."""
    n = max(1, math.ceil(length / (BIPED_FOOT.length / 4) - 1e-9))
    r = math.hypot(half_width, 0.5 * length / n)
    c, s = math.cos(heading), math.sin(heading)
    pts = [
        (center[0] + c * o, center[1] + s * o)
        for o in (length * ((i + 0.5) / n - 0.5) for i in range(n))
    ]
    return pts, r


def _clearance(obstacles, pts, r, t, grow):
    out = []
    for o, g in zip(obstacles, grow, strict=True):
        e = o.ellipse_at(t)
        d = min(float(signed_distance(np.array(p), e.center, e.semi_axes, e.yaw)) for p in pts)
        out.append(d - r - g)
    return np.array(out)


def _sole(obstacles, step, t, grow, cap):
    pts, r = _discs(step.position, step.heading, BIPED_FOOT.length, 0.5 * BIPED_FOOT.width)
    return np.minimum(_clearance(obstacles, pts, r, t, grow), cap)


def _swing(obstacles, a, b, t, grow):
    hl, hw = 0.5 * BIPED_FOOT.length, 0.5 * BIPED_FOOT.width
    span = b.position - a.position
    n = float(np.hypot(*span))
    still = n < 1e-6
    along = b.heading if still else math.atan2(span[1], span[0])
    delta = max(abs(wrap(a.heading - along)), abs(wrap(b.heading - along)))
    if delta > 0.5 * math.pi:
        delta = math.pi - delta
    ext = hl * math.cos(delta) + hw * math.sin(delta)
    half_w = hw * math.cos(delta) + hl * math.sin(delta)
    box = (0.0 if still else n) + 2 * ext
    pts, r = _discs(0.5 * (a.position + b.position), along, box, half_w)
    return _clearance(obstacles, pts, r, t, grow).min(initial=np.inf)


def _band(obstacles, p, q, n, t, grow):
    """The body's band from ``p`` to ``q`` (trunk half length 0.09 m either side), covered by
    ``n`` discs along it."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    pts = [tuple(p + (i + 0.5) / n * (q - p)) for i in range(n)]
    r = math.hypot(0.09, 0.5 * float(np.hypot(*(q - p))) / n)
    values = _clearance(obstacles, pts, r, t, grow)
    static = np.array([not o.moving for o in obstacles], bool)  # the body: static ones only
    return values[static].min(initial=np.inf)


def _body(obstacles, other, stance, nxt, t, grow_pair, grow_path):
    """The trunk and legs over a step: the band between the new pair of feet and the band
    along the pelvis' path between the two pairs' midpoints."""
    pair = _band(obstacles, stance.position, nxt.position, 4, t, grow_pair)
    m0 = 0.5 * (other.position + stance.position)
    m1 = 0.5 * (stance.position + nxt.position)
    return min(pair, _band(obstacles, m0, m1, 2, t - 0.5 * FMAP.step_time, grow_path))


def _grow(config, obstacles, j, swing):
    t = FMAP.step_time
    out = []
    for o in obstacles:
        g = FMAP.error_bound + config.margin
        if o.moving:
            v = obstacle_speed(o)
            g += (
                (0.5 * v * t + config.speed_uncertainty * j * t)
                if swing
                else (v * t + config.speed_uncertainty * (j + 1) * t)
            )
        out.append(g)
    return out


def _accepted(dphi, length, side, swing, previous, step):
    try:
        LIMITS.check(dphi, length, side, swing, previous, step=step)
    except ParameterError:
        return False
    return True


def reference(config, obstacles, start, other, time, previous, first, seq):
    """``(tier, key)`` of a command sequence (the terminal stop appended), scored from scratch."""
    cap, gamma = config.barrier_cap, config.gamma
    feet = [other, start]
    bars = [
        _sole(obstacles, other, time, _grow(config, obstacles, 0, False), cap),
        _sole(obstacles, start, time, _grow(config, obstacles, 0, False), cap),
    ]
    prog0 = FMAP.centre(start)[0] + 5.0
    cost, tier, prev, viol, worst = 0.0, 0, previous, None, math.inf
    for j, (dphi, length, side_mag, in_place) in enumerate((*seq, (0.0, 0.0, 0.0, True)), 1):
        step = feet[-1]
        swing = other_side(step.side)
        side = side_mag if swing == "left" else -side_mag
        if in_place:
            nxt, length, side = FMAP.turn_in_place(step, dphi), 0.0, 0.0
        else:
            nxt = FMAP.next(step, dphi, length=length, side=side)
        if not _accepted(dphi, length, side, swing, prev, j - 1 if first else None):
            tier = 4  # refused
        t = time + j * FMAP.step_time
        bar = _sole(obstacles, nxt, t, _grow(config, obstacles, j, False), cap)
        sw = _swing(
            obstacles, feet[-2], nxt, t - 0.5 * FMAP.step_time, _grow(config, obstacles, j, True)
        )
        body = _body(
            obstacles,
            feet[-2],
            step,
            nxt,
            t,
            _grow(config, obstacles, j, False),
            _grow(config, obstacles, j, True),
        )
        safety = min(bar.min(initial=np.inf), sw, body)
        worst = min(worst, safety)
        if safety < 0:
            tier = max(tier, 3)  # unsafe
            viol = j if viol is None else viol
        elif not np.all(bar >= (1 - gamma) * bars[-2]):
            tier = max(tier, 1)
        centre = FMAP.centre(nxt)
        e = centre[1]
        psi = wrap(nxt.heading - (0.0 - math.atan2(e, config.lookahead)))
        cost += (
            config.track_weight * (e * e + config.heading_weight * psi * psi)
            + config.turn_weight * abs(dphi)
            + config.side_weight * side * side
            + config.length_change_weight * (length - prev) ** 2
        )
        if j <= len(seq):  # the progress made sooner is rewarded (search_data.SOONER)
            cost -= SOONER * (centre[0] + 5.0 - prog0)
        feet.append(nxt)
        bars.append(bar)
        prev = length
    # the cost to go of the end heading (facing.py): the turn back to the path (along x), or
    # backing the rest of its 25 m, whichever is less
    a = abs(wrap(feet[-1].heading))
    turn_back = config.turn_weight * a + FMAP.step_length * (a - math.sin(a)) / LIMITS.max_turn
    fwd = FMAP.step_length + (LIMITS.max_length - FMAP.nominal_length)
    back = -(FMAP.step_length + (LIMITS.min_length - FMAP.nominal_length))
    rest = max(25.0 - (FMAP.centre(feet[-1])[0] + 5.0), 0.0)
    cost += min(turn_back, rest * (fwd / back - 1.0))
    total = cost - (FMAP.centre(feet[-1])[0] + 5.0 - prog0)
    return tier, (total if tier < 3 else (-(viol or 0), -worst))


# --- the scenes -----------------------------------------------------------------------------
def _scene(rng, moving):
    obstacles = []
    for _ in range(rng.integers(1, 4)):
        c = (rng.uniform(0.25, 1.2), rng.uniform(-0.6, 0.6))
        a = rng.uniform(0.05, 0.4)
        b = a if rng.random() < 0.5 else rng.uniform(0.05, 0.4)
        e = Ellipse(c, (a, b), rng.uniform(-3, 3))
        motion = ConstantVelocity(tuple(rng.uniform(-0.3, 0.3, 2))) if moving else None
        obstacles.append(Obstacle(e, motion) if motion else Obstacle(e))
    return obstacles


SMALL = LatticeSpec(turns=3, forward=3, backward=1, sides=2, in_place_turns=3)


@pytest.mark.parametrize("moving", [False, True])
@pytest.mark.parametrize("seed", range(4))
def test_beam_search_equals_brute_force_at_n_2(seed, moving):
    rng = np.random.default_rng(100 * seed + moving)
    config = PlannerConfig(horizon=2, beam=4096, detour_weight=0.0, hold_steps=0)
    obstacles = _scene(rng, moving)
    start = Footstep(0.0, rng.uniform(-0.1, 0.1), rng.uniform(-0.3, 0.3), "left")
    other = FMAP.next(start, 0.0, stop=True)
    planner = HorizonPlanner(
        config, footstep_map=FMAP, limits=LIMITS, obstacles=obstacles, path=PATH
    )
    previous = float(rng.choice([0.0, 0.089, LIMITS.max_length]))
    first = previous == 0.0 and seed % 2 == 0
    planner.prime(previous=other, length=previous, first=first)
    time = float(rng.uniform(0, 2))
    problem = planner.build_problem(start, time, FMAP.centre(start)[0] + 5.0)
    lat = build_lattice(LIMITS, 0.3, SMALL)
    result, _ = beam_search(problem, planner.start(problem, start), "left", (lat, lat), 10**4)
    cmds = [
        (float(lat.dphi[c]), float(lat.length[c]), float(lat.side[c]), bool(lat.in_place[c]))
        for c in range(len(lat))
    ]
    scored = [
        (*reference(config, obstacles, start, other, time, previous, first, seq), seq)
        for seq in itertools.product(cmds, repeat=2)
    ]
    best_tier = min(s[0] for s in scored)
    top = [s for s in scored if s[0] == best_tier]
    fin = result.final
    assert int(fin.tier[result.best]) == best_tier
    if best_tier < 3:
        want = min(s[1] for s in top)
        got = float(total_cost(fin, problem.progress0)[result.best])
        assert got == pytest.approx(want, abs=1e-9)
        firsts = {s[2][0] for s in top if abs(s[1] - want) <= 1e-9}
    else:
        want = min(s[1] for s in top)
        firsts = {s[2][0] for s in top if s[1] == want}
    c = result.commands()
    mine = (float(c.dphi[0]), float(c.length[0]), float(c.side[0]), bool(c.in_place[0]))
    assert any(
        all(math.isclose(a, b, abs_tol=1e-12) for a, b in zip(mine, f, strict=True)) for f in firsts
    )
    # every stance of the chosen sequence is where the footstep map puts it
    step = start
    for k, pose in enumerate(result.stances()):
        side = float(c.signed_side(other_side(step.side))[k])
        step = (
            FMAP.turn_in_place(step, float(c.dphi[k]))
            if c.in_place[k]
            else FMAP.next(step, float(c.dphi[k]), length=float(c.length[k]), side=side)
        )
        assert pose == pytest.approx((step.x, step.y, step.heading), abs=1e-12)


def test_local_path_projection_matches_the_path_tracker():
    rng = np.random.default_rng(5)
    pts = np.cumsum(rng.uniform(0.2, 0.6, (12, 2)) * [1, 0.5], axis=0)
    path = PolylinePath(tuple(map(tuple, pts)))
    local = LocalPath.around(path, 1.0, behind=1.0, ahead=3.0, spacing=0.01)
    q = path.point_at(rng.uniform(0.5, 3.5, 200)) + rng.normal(0, 0.05, (200, 2))
    prog, err, _ = local.project(q)
    for i in range(200):
        ref = path.project(q[i], 0.0, 4.0)
        assert err[i] == pytest.approx(ref.error, abs=2e-3)
        assert prog[i] == pytest.approx(ref.progress, abs=0.02)


def test_unused_coarse_lattice_is_small():
    """The default coarse lattice stays small enough to expand a beam every step."""
    assert len(build_lattice(LIMITS, 0.3, COARSE)) < 60
