"""Which obstacles a step of the horizon search checks (:mod:`~controllers.navigation.search`):
the body bands' values against the static obstacles (:func:`body_values`, through
:class:`~controllers.navigation.search_data.StaticBody`) and the broad phase of a layer or a
batch of explicit sequences (:func:`layer_keep`, :func:`~controllers.navigation.
horizon_growth.layer_obstacles`).

Both give the search the same decisions float for float: a dropped obstacle's sole barrier is
the cap either way, and a step's swing and body values count only below 0.
"""

from __future__ import annotations

import numpy as np

from controllers.navigation.distance import broad_gap
from controllers.navigation.horizon_growth import LAYER_BROAD, layer_obstacles
from controllers.navigation.search_data import Problem

__all__ = ["body_values", "layer_keep"]


def layer_keep(
    problem: Problem,
    depths: np.ndarray,
    feet: tuple[np.ndarray, np.ndarray] | None,
    steps: list[tuple[tuple[np.ndarray, np.ndarray], ...]],
) -> np.ndarray | None:
    """(K,) bool, the obstacles steps at ``depths`` (D,) must check (:func:`~controllers.
    navigation.horizon_growth.layer_obstacles`), or None (all; also if ``feet`` is None):
    ``feet`` every foot of the steps, ``steps`` each group of steps' ``(new, stance, other)``
    feet ((M,) x and y [m] each), for the body bands' length."""
    if feet is None or len(problem.table) < LAYER_BROAD:
        return None
    body = 0.0
    if problem.body is not None:  # every disc of the body's bands lies this near its stance
        longest = 0.0
        for (x, y), (sx, sy), (ox, oy) in steps:
            step = broad_gap(x - sx, y - sy).max(initial=0.0)
            back = broad_gap(ox - sx, oy - sy).max(initial=0.0)
            longest = max(longest, step, back)
        body = problem.body.reach(longest) * (1.0 + 1e-9)
    return layer_obstacles(
        problem.table,
        depths,
        feet,
        grow_sole=problem.grow_sole[depths],
        grow_swing=problem.grow_swing[depths],
        cover=problem.cover,
        body_reach=body,
        cap=problem.cap,
    )


def body_values(
    problem: Problem,
    stance: tuple[np.ndarray, np.ndarray, np.ndarray],
    other: tuple[np.ndarray, np.ndarray, np.ndarray],
    new: tuple[np.ndarray, np.ndarray, np.ndarray],
    depth: int,
    keep: np.ndarray | None = None,
) -> np.ndarray:
    """(M,) the body's clearance [m] over (M,) steps at depth ``depth`` (or, with
    ``problem.statics``, at any depths: :meth:`~controllers.navigation.body_cover.BodyCover.
    values`'s arguments) against the obstacles ``keep`` ((K,) bool over ``problem.table``;
    None: all); ``problem.body`` must be set."""
    body, view, t = problem.body, problem.statics, problem.table
    if view is None:
        pair, path = problem.grow_sole[depth], problem.grow_swing[depth]
        if keep is not None:
            t, pair, path = t.subset(keep), pair[keep], path[keep]
        if not len(t):  # (as the body cover reads no obstacle)
            return np.full(len(new[0]), np.inf)
        return body.values(stance, other, new, t, depth, pair, path)
    table, pair, path = view.table, view.grow_pair, view.grow_path
    if keep is not None:
        mine = keep[~t.moving]
        table, pair, path = table.subset(mine), pair[mine], path[mine]
    if not len(table):
        return np.full(len(new[0]), np.inf)
    return body.values(stance, other, new, table, 0, pair, path)
