"""Held stances: a plan's last stance, held by stepping in place, against the moving obstacles.

:func:`hold_check` checks the held stance over ``hold_steps`` steps of the obstacles' predicted
motion (the window), and then, with :func:`lane_values`, where each moving obstacle goes on
after it. Over the window alone a mover still far off (a pedestrian walking down the path
towards a robot waiting on it: ``moving_crowd`` seed 24, head-on at 0.95x the robot's top
speed) is missed: every decision held again, safe for the window, until no plan escaped and
the mover walked into the robot. Each moving obstacle now goes on in a straight line at its
last predicted velocity for up to :data:`LANE_TIME` after the window (:data:`HEAD_ON_LANE_TIME`
if it comes against the path's direction); a held foot whose sole the ellipse would overlap
where its centre passes that foot nearest (grown as over one step) makes the plan
:data:`~controllers.navigation.search_data.HELD_UNSAFE` with that (negative) value as its
worst, so the ranking prefers plans that end out of the mover's way, and further out. A
ranking term, not a safety condition: the plan is re-made at every step, and a mover's path
may turn. A plan unsafe held is not held unsafe where walking straight on instead is safe
(:func:`_walk_on`: out of the lane before the mover comes), so a plan crossing a slow mover's
lane may end inside it. :func:`hold_best` holds the beam's last layer only as far as a plan
can still rank first.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from controllers.navigation.cover import sole_values
from controllers.navigation.horizon_growth import layer_obstacles
from controllers.navigation.search_data import (
    HELD_UNSAFE,
    NO_VIOLATION,
    UNSAFE,
    Problem,
    Stances,
)

LANE_TIME = 15.0
"""[s] how long after the hold's window a moving obstacle's straight path is followed"""
HEAD_ON_LANE_TIME = 60.0
"""[s] the same for a mover coming down the path against the robot's direction (within 60
degrees of it at the robot): with 15 s a robot that backed off faster than a slow mover came
on left its lane by distance, and backed off for good instead of stepping aside"""


def hold_check(problem: Problem, st: Stances, depth: int) -> Stances:
    """``st`` with the stance it ends in held (stepping in place) for ``problem.hold`` more
    steps checked against the moving obstacles' predicted motion: a plan must not end where a
    moving obstacle is headed (an unsafe held step makes a safe plan :data:`HELD_UNSAFE`, its
    depth the violation's). Not a safety condition: the plan is re-made at every step."""
    t = problem.table
    moving = t.moving
    if problem.hold <= 0 or not moving.any() or not len(st):
        return st
    m, h = len(st), problem.hold
    feet_x, feet_y = np.concatenate((st.x, st.ox)), np.concatenate((st.y, st.oy))
    feet_h = np.concatenate((st.h, st.oh))
    steps = depth + 1 + np.arange(h)  # the held steps' depths
    last = int(steps[-1])
    # only values below ``below`` can change a row (its tier, first violation or ranked
    # worst value): a safe plan's negative ones, an unsafe plan's below its worst
    below = np.tile(np.where(st.tier >= UNSAFE, st.worst, np.minimum(st.worst, 0.0)), 2)
    lane = lane_values(problem, feet_x, feet_y, feet_h, moving, last, below)
    lane = lane.reshape(2, m).min(axis=0)
    near = layer_obstacles(  # (the obstacles far from every held foot read the cap)
        t,
        steps,
        (feet_x, feet_y),
        grow_sole=problem.grow_sole[steps],
        grow_swing=problem.grow_swing[steps],
        cover=problem.cover,
        body_reach=0.0,
        cap=problem.cap,
    )
    if near is not None:  # (the obstacles dropped read the cap: far beyond it)
        moving = moving & near
        if not moving.any():
            return _held(st, *_walk_on(problem, st, depth, np.zeros((0, m)), lane), steps, last)
    sub = t.subset(moving)
    k = len(sub)
    ctr = np.repeat(sub.centres[steps], 2 * m, axis=0)  # (h * 2m, k, 2)
    grow = np.repeat(problem.grow_sole[steps][:, moving], 2 * m, axis=0)
    vals = (
        sole_values(
            np.tile(feet_x, h),
            np.tile(feet_y, h),
            np.tile(feet_h, h),
            sub,
            ctr,
            grow,
            problem.cover,
            problem.cap,
            np.tile(below, h),
        )
        .reshape(h, 2, m, k)
        .min(axis=(1, 3))
    )  # (h, m)
    return _held(st, *_walk_on(problem, st, depth, vals, lane), steps, last)


def hold_best(problem: Problem, st: Stances, depth: int, first: int = 16) -> Stances:
    """``st`` (the last layer) with its held stances checked (:func:`hold_check`) in rank
    order, best first, only as far as a row could still rank first: the hold only worsens a
    row's sort keys (a safe plan becomes :data:`~controllers.navigation.search_data.
    HELD_UNSAFE`; an unsafe one's violation comes no later and its worst value is no larger),
    so once the next row's keys before the check rank after the best checked row's keys
    after it, no row after it can rank first; those are left unchecked."""
    if problem.hold <= 0 or not problem.table.moving.any() or not len(st):
        return st
    k2, k1, tr = st.score(problem.progress0)
    order = np.lexsort((k2, k1, tr))
    tier, viol, worst = st.tier.copy(), st.viol.copy(), st.worst.copy()
    done, n, best = 0, first, None
    while done < len(order):
        i = order[done]
        if best is not None and (tr[i], k1[i], k2[i]) > best:
            break
        idx = order[done : done + n]
        held = hold_check(problem, st.take(idx), depth)
        tier[idx], viol[idx], worst[idx] = held.tier, held.viol, held.worst
        h2, h1, ht = held.score(problem.progress0)
        j = int(np.lexsort((h2, h1, ht))[0])
        top = (ht[j], h1[j], h2[j])
        best = top if best is None else min(best, top)
        done, n = done + len(idx), 4 * n
    return replace(st, tier=tier, viol=viol, worst=worst)


def _walk_on(
    problem: Problem, st: Stances, depth: int, vals: np.ndarray, lane: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The held values ``vals`` (H, M) and lane values ``lane`` (M,) of the plans ``st`` ending
    at depth ``depth``, those of a plan unsafe held (a negative one) set to the cap where
    walking on is safe instead: both feet carried straight on along the last stance's heading,
    ``fmap.step_length`` a step for the ``problem.hold`` steps of the window, each foot clear
    of every obstacle's predicted, grown pose at each step (the sole values of the hold) and
    out of every moving obstacle's lane at the end (:func:`lane_values`).

    A plan that ends crossing a slow mover's lane is no hold there if the robot walking on
    leaves the lane before the mover comes. Held, every plan walking on ended, 8 steps out, in
    some lane followed for 15 s, and the robot stood still in the open until the mover had come
    by (in 87 of the 96 ``moving_crowd`` runs of 2,000 counted stuck, the median sole clearance
    over the stall was above 0.5 m). Like the hold, a ranking term, not a safety condition."""
    bad = lane < 0.0
    if len(vals):
        bad = bad | (vals < 0.0).any(axis=0)
    if not bad.any():
        return vals, lane
    t, fmap, h = problem.table, problem.fmap, problem.hold
    # (the cheap tests first, each on the plans still in: the outcome is their conjunction)
    idx = np.flatnonzero(bad)

    def feet(ahead: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """Both feet of the plans ``idx``, carried ``ahead`` [m] on: x, y, heading, count."""
        hd = np.concatenate((st.h[idx], st.h[idx]))
        x = np.concatenate((st.x[idx], st.ox[idx])) + ahead * np.cos(hd)
        y = np.concatenate((st.y[idx], st.oy[idx])) + ahead * np.sin(hd)
        return x, y, hd, len(idx)

    x, y, hd, n = feet(h * fmap.step_length)  # out of every lane at the walk's end
    end = lane_values(problem, x, y, hd, t.moving, depth + h, np.zeros(2 * n))
    idx = idx[end.reshape(2, n).min(axis=0) >= 0.0]
    for j in range(h):  # clear of every obstacle at each step of the walk
        if not len(idx):
            break
        d = depth + 1 + j  # (the held steps' depths)
        x, y, hd, n = feet((j + 1) * fmap.step_length)
        grow = np.broadcast_to(problem.grow_sole[d], (2 * n, len(t)))
        v = sole_values(
            x, y, hd, t, t.centres[d], grow, problem.cover, problem.cap, np.zeros(2 * n)
        )
        idx = idx[v.min(axis=1).reshape(2, n).min(axis=0) >= 0.0]
    if not len(idx):
        return vals, lane
    vals, lane = vals.copy(), lane.copy()
    lane[idx] = problem.cap  # (read as no mover near, as a hold with none near reads)
    vals[:, idx] = problem.cap
    return vals, lane


def _held(st: Stances, vals: np.ndarray, lane: np.ndarray, steps: np.ndarray, last: int):
    """``st`` marked by its held values ``vals`` (H, M) at the held steps' depths ``steps``
    and its lane values ``lane`` (M,) (:func:`lane_values`, read as a violation after the
    window, at ``last + 1``)."""
    worst = np.minimum(st.worst, lane)
    first = np.full(len(lane), last + 1)  # a lane's violation: after the window
    bad = lane < 0.0
    if len(vals):
        unsafe = vals < 0.0
        hit = unsafe.any(axis=0)
        first = np.where(hit, steps[np.argmax(unsafe, axis=0)], first)
        bad |= hit
        worst = np.minimum(worst, vals.min(axis=0))
    viol = np.where(bad & (st.viol == NO_VIOLATION), first, st.viol)
    return replace(
        st,
        tier=np.where(bad & (st.tier < HELD_UNSAFE), HELD_UNSAFE, st.tier),
        viol=viol,
        worst=worst,
    )


def lane_values(
    problem: Problem,
    feet_x: np.ndarray,
    feet_y: np.ndarray,
    feet_h: np.ndarray,
    moving: np.ndarray,
    last: int,
    below: np.ndarray | None = None,
) -> np.ndarray:
    """(F,) the smallest sole value [m] of the feet ``(feet_x, feet_y, feet_h)`` (F,) [m, rad]
    against every ``moving`` obstacle ((K,) bool of ``problem.table``) where its centre, going
    on from depth ``last`` at its velocity there, passes each foot nearest within
    :data:`LANE_TIME` (:data:`HEAD_ON_LANE_TIME` for a mover coming within 60 degrees of
    against ``problem.direction``; ``problem.cap`` where none comes by); with ``below`` (F,)
    [m], exact only below it (``cover.sole_values``)."""
    t = problem.table
    out = np.full(len(feet_x), float(problem.cap))
    if not moving.any() or last < 1:
        return out
    sub = t.subset(moving)
    c = sub.centres[last]  # (K, 2)
    v = (sub.centres[last] - sub.centres[last - 1]) / problem.fmap.step_time
    speed = np.hypot(v[:, 0], v[:, 1])
    go = speed > 1e-6
    if not go.any():
        return out
    u = v / np.maximum(speed, 1e-12)[:, None]
    r = np.stack((feet_x, feet_y), axis=1)[:, None, :] - c[None, :, :]  # (F, K, 2)
    along = r[..., 0] * u[None, :, 0] + r[..., 1] * u[None, :, 1]
    tangent = np.array([np.cos(problem.direction), np.sin(problem.direction)])
    head_on = u @ tangent < -0.5
    reach = np.where(head_on, HEAD_ON_LANE_TIME, LANE_TIME) * speed
    ahead = go[None, :] & (along > 0.0) & (along <= reach[None, :])
    if not ahead.any():
        return out
    passing = c[None, :, :] + np.maximum(along, 0.0)[:, :, None] * u[None, :, :]
    # grown as over one step (map error, margin, the step's motion): past the window the
    # velocity uncertainty's growth would cover every way out
    grow = np.broadcast_to(problem.grow_sole[0][moving], (len(feet_x), len(sub)))
    cov, cap = problem.cover, problem.cap
    vals = sole_values(feet_x, feet_y, feet_h, sub, passing, grow, cov, cap, below)
    return np.where(ahead, vals, problem.cap).min(axis=1)
