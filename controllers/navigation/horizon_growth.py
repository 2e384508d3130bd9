"""The horizon planner's view of the obstacles: each barrier's growth along a plan, and the
broad phase that drops the obstacles no plan can come near.

A step placed at depth ``j`` of a plan is checked against every obstacle's predicted pose grown
by the map error and the margin, the obstacle's motion over the step (the whole step for the
sole, half of it for the swing) and the velocity uncertainty accumulated over the prediction
time (:func:`growth`). :func:`near_obstacles` keeps those that can come within ``barrier_cap``
of the horizon's reach, so the search only carries them.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.navigation.config import PlannerConfig
from controllers.navigation.cover import SoleCover, sole_values
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacle_table import ObstacleTable

__all__ = ["growth", "layer_obstacles", "near_obstacles", "step_barrier"]

LAYER_BROAD = 1
"""the search runs a layer's broad phase (:func:`layer_obstacles`) from this many obstacles on
(at K = 10 the decision's broad phase keeps 7 of them, a layer needs 0.1 on average)"""
_LAYER_SLACK = 1e-6  # [m] an obstacle is dropped only this much beyond the threshold


def growth(
    table: ObstacleTable,
    fmap: FootstepMap,
    margin: float,
    speed_uncertainty: float,
    depth: int,
    frozen: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(depth + 2, K) what the sole and swing barriers subtract at each depth [m]; the
    velocity uncertainty stops growing after depth ``frozen`` (the held steps past the
    horizon only shape the plan: there the prediction is what it was at the horizon).
    ``margin`` [m] is the planner's clearance, ``speed_uncertainty`` [m/s] a moving obstacle's;
    ``table``'s obstacles' speed bounds and motion."""
    t = fmap.step_time
    speed = table.speed
    unc = np.where(table.moving, speed_uncertainty, 0.0)
    j = np.arange(depth + 2)[:, None]
    if frozen is not None:
        j = np.minimum(j, frozen)
    base = fmap.error_bound + margin
    sole = base + speed[None, :] * t + unc[None, :] * (j + 1) * t
    swing = base + 0.5 * speed[None, :] * t + unc[None, :] * np.maximum(j, 0) * t
    return sole.reshape(depth + 2, -1), swing.reshape(depth + 2, -1)


def near_obstacles(
    table: ObstacleTable,
    sole: np.ndarray,
    swing: np.ndarray,
    step: Footstep,
    *,
    fmap: FootstepMap,
    limits: StepLimits,
    cover: SoleCover,
    horizon: int,
    cap: float,
) -> tuple[ObstacleTable, np.ndarray, np.ndarray]:
    """The broad phase: ``table`` and the growths ``sole``, ``swing`` ((D, K) [m], of
    :func:`growth`) restricted to the obstacles that can come within ``cap`` [m] of a foot
    reachable in ``horizon`` steps from the stance ``step``."""
    if not len(table):
        return table, sole, swing
    lim = limits
    hop = math.hypot(max(lim.max_length, -lim.min_length), fmap.step_width + lim.max_side)
    reach = (horizon + 1) * hop + 2.0 * cover.reach + lim.max_length  # every foot
    d = np.hypot(*(table.centres - step.position[None, None, :]).transpose(2, 0, 1))
    slack = d - 0.5 * table.speed[None, :] * fmap.step_time - table.reach[None, :]
    near = (slack - sole.max(axis=0)[None, :]).min(axis=0) - reach < cap
    return table.subset(near), sole[:, near], swing[:, near]


def layer_obstacles(
    table: ObstacleTable,
    depths: np.ndarray,
    feet: tuple[np.ndarray, np.ndarray],
    *,
    grow_sole: np.ndarray,
    grow_swing: np.ndarray,
    cover: SoleCover,
    body_reach: float,
    cap: float,
) -> np.ndarray | None:
    """(K,) bool: the obstacles of ``table`` that steps at the depths ``depths`` (D,) must
    check, or None for all of them. Every foot of those steps, the stance and previous
    footsteps included, is among the points ``feet`` ((P,) x and y [m]); an obstacle is
    dropped if its centres at the touchdowns and the steps' middles are so far from the
    points' bounding box that every sole, swing box and body band there clears it (less its
    growth ``grow_sole``, ``grow_swing`` (D, K) [m]) by more than ``cap`` [m]. ``body_reach``
    [m]: how far a body band's cover reaches from the segment between its two points.

    Dropping one changes no barrier the search keeps: a sole's capped barrier to it is
    ``cap`` either way, and its swing and body values, positive, count only where negative
    (they enter the step's safety, which counts where below 0)."""
    xs, ys = feet
    if len(table) < LAYER_BROAD or not len(xs):
        return None
    x0, x1, y0, y1 = xs.min(), xs.max(), ys.min(), ys.max()
    half = 0.5 * math.hypot(x1 - x0, y1 - y0)
    mid = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)])
    e = math.hypot(cover.half_length, cover.half_width)
    swing = e + math.hypot(e, 0.5 * cover.spacing)  # the swing box's cover about its line
    sole = np.hypot(*(table.centres[depths] - mid).transpose(2, 0, 1)).min(axis=0)
    mids = np.hypot(*(table.mids[depths] - mid).transpose(2, 0, 1)).min(axis=0)
    far = np.minimum(
        sole - max(cover.reach, body_reach) - np.maximum(grow_sole, grow_swing).max(axis=0),
        mids - max(swing, body_reach) - grow_swing.max(axis=0),
    )
    keep = far - table.reach - half < cap + _LAYER_SLACK
    return None if keep.all() else keep


def step_barrier(
    table: ObstacleTable,
    fmap: FootstepMap,
    config: PlannerConfig,
    cover: SoleCover,
    step: Footstep,
) -> np.ndarray:
    """(K,) the sole barrier [m] of ``step`` placed at the time of ``table`` (a table of one
    time, every obstacle): the disc cover's exact clearance less the map error, the margin
    and the obstacle's motion over a step (:func:`growth` at depth 0), uncapped."""
    grow = growth(table, fmap, config.margin, config.speed_uncertainty, 0)[0][0]
    xs, ys, hs = (np.array([v]) for v in (step.x, step.y, step.heading))
    return sole_values(xs, ys, hs, table, table.centres[0], grow, cover, math.inf)[0]
