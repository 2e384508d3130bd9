"""The search problem of one horizon decision (:class:`~controllers.navigation.search_data.
Problem`): the obstacles that can come within ``barrier_cap`` of the horizon's reach (a broad
phase), their predicted centres and growth along the plan, the local path about the robot and
the detour field round the static obstacles."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from controllers.navigation.body_cover import BodyCover
from controllers.navigation.config import PlannerConfig
from controllers.navigation.cover import SoleCover
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.horizon_growth import growth, near_obstacles
from controllers.navigation.limits import StepLimits
from controllers.navigation.local_path import LocalPath
from controllers.navigation.obstacle_table import ObstacleArrays, ObstacleTable
from controllers.navigation.obstacles import Obstacle
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.route_cache import ROUTE_AHEAD, RouteCache
from controllers.navigation.search_data import Problem, StaticBody, Weights


def decision_problem(
    step: Footstep,
    time: float,
    progress: float,
    error: float,
    *,
    obstacles: Sequence[Obstacle],
    arrays: ObstacleArrays,
    fmap: FootstepMap,
    config: PlannerConfig,
    limits: StepLimits,
    cover: SoleCover,
    body: BodyCover | None,
    weights: Weights,
    path: FunctionPath | PolylinePath,
    routes: RouteCache,
    step_index: int,
    half_width: float,
) -> Problem:
    """The search of the decision at ``step``, time ``time`` [s], with the path's progress
    ``progress`` [m] and error ``error`` [m] (the tracker's): ``obstacles`` (their fixed
    ``arrays``) predicted over the horizon and the hold, on ``fmap`` within ``limits``;
    ``routes`` keeps the detour field between decisions; ``step_index`` counts the steps from
    standing; ``half_width`` [m] is the robot's about its walking centre."""
    cfg, lim = config, limits
    n = cfg.horizon
    depth = n + 1 + cfg.hold_steps
    table = ObstacleTable.of(obstacles, time, fmap.step_time, depth, arrays)
    sole, swing = growth(table, fmap, cfg.margin, cfg.speed_uncertainty, n + cfg.hold_steps, n + 1)
    table, sole, swing = near_obstacles(
        table,
        sole,
        swing,
        step,
        fmap=fmap,
        limits=lim,
        cover=cover,
        horizon=n,
        cap=cfg.barrier_cap,
    )
    ahead = (n + 1) * lim.max_length + ROUTE_AHEAD + 1.0
    # the local path reaches back at least twice the path error ``error`` [m]: a robot
    # far off the path (walking round obstacles) may be nearest to a point behind the
    # tracker's progress, and with the window's start nearer, every plan's progress
    # would be that start's (no plan gains: blocked)
    behind = max(0.5, 2.0 * abs(error))
    local = LocalPath.around(path, progress, behind=behind, ahead=ahead, spacing=0.1)
    s0 = float(local.project(fmap.centre(step)[None, :])[0][0])
    route = None
    if cfg.detour_weight > 0:  # the detour field (route), around the static obstacles
        route = routes.field(
            obstacles,
            local,
            s0,
            fmap.centre(step),
            (n + 1) * lim.max_length,
            half_width,
            path=path,
        )
    ends = local.point_at(np.array([s0, s0 + 0.1]))  # the path's direction here
    return Problem(
        fmap=fmap,
        limits=lim,
        table=table,
        cover=cover,
        path=local,
        progress0=s0,
        gamma=cfg.gamma,
        cap=cfg.barrier_cap,
        grow_sole=sole,
        grow_swing=swing,
        weights=weights,
        depth=n,
        step_index=step_index,
        route=route,
        hold=cfg.hold_steps,
        half_width=half_width,
        body=body,
        statics=None if body is None else StaticBody.of(table, sole, swing),
        direction=float(np.arctan2(*(ends[1] - ends[0])[::-1])),
        path_end=math.inf if isinstance(path, PolylinePath) and path.closed else path.length,
    )
