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
from controllers.navigation.cover import ObstacleTable, SoleCover, sole_values
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.limits import StepLimits

__all__ = ["growth", "near_obstacles", "step_barrier"]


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
