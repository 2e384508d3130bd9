"""Explicit sequences checked as the beam checks its own (:mod:`controllers.navigation.search`),
all their steps at once.

The horizon planner checks a few given plans besides its beam (the previous plan shifted, a
stop, the refinements of the beam's best, the unavoidable backups). Their commands are known
in advance, so only what chains from step to step is computed step by step: the footholds
(each from the last) and their progress on the path (the projection searches about the
parent's progress). Everything else, the barriers of every sole and swing at every depth, the
costs, tiers, first violations and worst values, is computed once over all depths
((depth + 1) x S rows), with the same formulas as :func:`~controllers.navigation.search.
advance` (:func:`~controllers.navigation.search_data.stage_cost`, :func:`~controllers.
navigation.search_data.step_tier`), so a sequence gets the same floats either way.
"""

from __future__ import annotations

import numpy as np

from controllers.angles import wrap
from controllers.navigation.cover import sole_values, swing_values
from controllers.navigation.footstep_map import Side, other_side
from controllers.navigation.lattice import STOP, Lattice, settled, static_ok, transition_ok
from controllers.navigation.search_data import (
    NO_VIOLATION,
    REFUSED,
    Moves,
    Problem,
    Stances,
    beyond,
    early_reward,
    stage_cost,
    step_tier,
)
from controllers.navigation.search_hold import hold_check
from controllers.navigation.search_obstacles import body_values, layer_keep

__all__ = ["evaluate_layers"]


def evaluate_layers(
    problem: Problem, start: Stances, side: Side, sequences: list[Lattice]
) -> tuple[list[tuple[Stances, Lattice]], int]:
    """The layers (root first) of the explicit ``sequences`` (``sequences[j]`` (S,) the
    commands of step ``j + 1``, ``problem.depth + 1`` of them, the terminal stop last) from the
    one-stance ``start`` (stance foot ``side``), and the index of the best sequence (ranked as
    the beam ranks). A command the walker refuses makes its sequence :data:`REFUSED`."""
    fmap, w, lim, t = problem.fmap, problem.weights, problem.limits, problem.table
    n, depths = len(sequences[0]), len(sequences)
    allc = Lattice.concat(*sequences)  # (J n,), depth-major
    terms = Moves.of(allc, fmap, w).terms.reshape(9, depths, n)
    length = terms[5]
    # admissible: the walker's static rules, then its rules on the previous step
    first = problem.step_index + np.arange(depths) < lim.first_side_step
    ok = static_ok(allc, lim).reshape(depths, n)
    if first.any():
        ok = np.where(first[:, None], static_ok(allc, lim, first=True).reshape(depths, n), ok)
    root0 = np.zeros(n, int)
    prev = np.vstack((start.length[root0][None, :], length[:-1]))
    ok &= transition_ok(allc.length.reshape(depths, n), allc.side.reshape(depths, n), prev, lim)
    # the settle rule: each step's turn limit covers the commanded turns of the steps before
    # (the root's remembered ones, oldest first, then the sequence's own)
    mem = lim.settle_steps
    if mem:
        turns = np.vstack((start.turns[root0][:, ::-1].T, terms[8]))  # (mem + depths, n)
        worst = np.stack([np.abs(turns[j : j + mem]).max(axis=0) for j in range(depths)])
        ok &= settled(allc.length.reshape(depths, n), worst, lim)
    bad = np.logical_or.accumulate(~ok, axis=0)
    # the footholds and their walking centres' progress, step by step
    x, y, h = (np.empty((depths + 2, n)) for _ in range(3))  # rows: other foot, root, steps
    x[0], y[0], h[0] = start.ox[root0], start.oy[root0], start.oh[root0]
    x[1], y[1], h[1] = start.x[root0], start.y[root0], start.h[root0]
    cx, cy, prog, err, head = (np.empty((depths, n)) for _ in range(5))
    near, stance = start.progress[root0], side
    for j in range(depths):
        phi = h[j + 1] + terms[1, j] + terms[2, j]
        c, s = np.cos(phi), np.sin(phi)
        oy_ = terms[3, j] if stance == "left" else terms[4, j]
        x[j + 2] = x[j + 1] + c * terms[0, j] - s * oy_
        y[j + 2] = y[j + 1] + s * terms[0, j] + c * oy_
        h[j + 2] = phi
        half = (0.5 if stance == "left" else -0.5) * fmap.step_width  # (centre_of)
        cx[j], cy[j] = x[j + 2] - half * s, y[j + 2] + half * c
        prog[j], err[j], head[j] = problem.path.project_xy(cx[j], cy[j], near=near)
        near, stance = prog[j], other_side(stance)
    # everything else over all depths at once
    phi = h[2:]
    psi = wrap(phi - (head - np.arctan2(err, w.lookahead)))
    stage = stage_cost(w, err, psi, terms[6], terms[7], length - prev)
    if w.early > 0.0:  # progress sooner is better (Weights), on the horizon's steps
        for j in range(min(depths, problem.depth)):
            stage[j] = stage[j] - early_reward(problem, prog[j], cx[j], cy[j])
    if depths == problem.depth + 1:  # the cost beyond the horizon
        stage[-1] = stage[-1] + problem.facing(phi[-1], head[-1], prog[-1])
        if w.detour > 0.0:
            centre = np.column_stack((cx[-1], cy[-1]))
            stage[-1] = stage[-1] + w.detour * beyond(problem, centre, depths)
    cost = np.add.accumulate(np.vstack((start.cost[root0][None, :], stage)), axis=0)[1:]
    ks = np.arange(1, depths + 1)
    xs, ys, hs = x[2:].ravel(), y[2:].ravel(), phi.ravel()  # depth-major, as ``allc``
    feet = [(x[a:b].ravel(), y[a:b].ravel()) for a, b in ((2, None), (1, -1), (0, -2))]
    keep = layer_keep(problem, ks, (x.ravel(), y.ravel()), [tuple(feet)])
    sub, grow_sole, grow_swing = t, problem.grow_sole[ks], problem.grow_swing[ks]
    if keep is not None:  # (the obstacles dropped read the cap: far beyond it)
        sub, grow_sole, grow_swing = t.subset(keep), grow_sole[:, keep], grow_swing[:, keep]
    bar = sole_values(
        xs,
        ys,
        hs,
        sub,
        np.repeat(sub.centres[ks], n, axis=0),
        np.repeat(grow_sole, n, axis=0),
        problem.cover,
        problem.cap,
    )
    if keep is not None:
        full = np.full((len(xs), len(t)), problem.cap)
        full[:, keep] = bar
        bar = full
    clear = swing_values(
        (x[:-2].ravel(), y[:-2].ravel(), h[:-2].ravel()),
        (xs, ys, hs),
        sub,
        np.repeat(sub.mids[ks], n, axis=0),
        np.repeat(grow_swing, n, axis=0),
        problem.cover,
        skip_above=0.0,  # (a step's safety counts only below 0)
    )
    bars = np.vstack(
        (start.other_bar[root0][None], start.bar[root0][None], bar.reshape(depths, n, -1))
    )  # (J + 2, S, K): the other foot's, the stance's, then each step's
    safety = np.minimum(bar.min(axis=1, initial=np.inf), clear).reshape(depths, n)
    if problem.body is not None and problem.statics is not None:  # the body, every depth at once
        spans = ((2, None), (1, -1), (0, -2))  # new, stance, other: as feet
        pose = [(*f, h[a:b].ravel()) for f, (a, b) in zip(feet, spans, strict=True)]
        body = body_values(problem, pose[1], pose[2], pose[0], 0, keep)
        safety = np.minimum(safety, body.reshape(depths, n))
    elif problem.body is not None:  # the trunk and legs between the feet (body_cover.py)
        for j in range(depths):
            step = (
                (x[j + 1], y[j + 1], h[j + 1]),
                (x[j], y[j], h[j]),
                (x[j + 2], y[j + 2], h[j + 2]),
            )
            body = body_values(problem, *step, j + 1, keep)
            safety[j] = np.minimum(safety[j], body)
    if problem.body is not None and depths == problem.depth + 1:
        # the stance held: each foot's step in place on it (search.py's terminal condition)
        last, stance = (x[-1], y[-1], h[-1]), (x[-2], y[-2], h[-2])
        depth = 0 if problem.statics is not None else depths
        for a, b in ((last, stance), (stance, last)):
            safety[-1] = np.minimum(safety[-1], body_values(problem, a, b, b, depth, keep))
    decays = np.all(bars[2:] >= (1.0 - problem.gamma) * bars[:-2], axis=2)
    unsafe = safety < 0.0
    tier = np.maximum.accumulate(
        np.vstack((start.tier[root0][None, :], step_tier(unsafe, decays))), axis=0
    )[1:]
    tier = np.where(bad, REFUSED, tier)
    worst = np.minimum.accumulate(np.vstack((start.worst[root0][None, :], safety)), axis=0)[1:]
    layers: list[tuple[Stances, Lattice]] = [(start, STOP)]
    viol, rows = start.viol[root0], np.arange(n)
    for j in range(depths):
        viol = np.where(unsafe[j] & (viol == NO_VIOLATION), j + 1, viol)
        st = Stances(
            x=x[j + 2],
            y=y[j + 2],
            h=h[j + 2],
            ox=x[j + 1],
            oy=y[j + 1],
            oh=h[j + 1],
            length=length[j],
            turns=turns[j + 1 : j + 1 + mem][::-1].T if mem else start.turns[root0],
            bar=bars[j + 2],
            other_bar=bars[j + 1],
            cost=cost[j],
            progress=prog[j],
            tier=tier[j],
            viol=viol,
            worst=worst[j],
            parent=root0 if j == 0 else rows,
            command=rows,
        )
        if j == depths - 1:
            st = hold_check(problem, st, depths)
        layers.append((st, sequences[j]))
    final = layers[-1][0]
    return layers, int(np.lexsort(final.score(problem.progress0))[0])
