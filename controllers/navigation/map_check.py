"""Whether a planned footstep sequence is safe on the footstep map itself, not in a model of it.

A planner that linearizes the footstep map (eq. 26) or the barrier plans with rows that are
only approximately the truth. :func:`rollout` replays step commands ``(dphi, length, side)``
through :meth:`FootstepMap.next` (eq. 25), and :func:`check_on_map` measures the sequence
against two exact yardsticks at every step's time ``t_j = time + j step_time``:

- the sole: :func:`controllers.navigation.footprint.sole_distance` (the rectangle's exact
  signed distance to each obstacle at its predicted pose) must be >= 0;
- the discrete-time barrier of the paper, ``h(p_{j+1}, t_{j+1}) >= (1 - gamma) h(p_j, t_j)``
  (eq. 30's D-CBF condition, applied along the sequence) with the true
  ``h(p, t) = dist(p, E(t)) - radius`` (:mod:`controllers.navigation.distance`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from controllers.navigation.distance import signed_distance
from controllers.navigation.foot import BIPED_FOOT, FootGeometry
from controllers.navigation.footprint import sole_distance
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.obstacles import Obstacle
from controllers.rates import check_gamma

DCBF_TOL = 1e-9
"""[m] accepted violation of the true D-CBF condition (rounding of the exact distance)."""


def rollout(fmap: FootstepMap, step: Footstep, commands: np.ndarray) -> list[Footstep]:
    """The touchdowns after commanding each row ``(dphi [rad], length [m], side [m])`` of
    ``commands`` (N, 3) in turn from stance ``step`` on the footstep map (eq. 25)."""
    out = []
    for dphi, length, side in np.asarray(commands, dtype=float).reshape(-1, 3):
        step = fmap.next(step, float(dphi), length=float(length), side=float(side))
        out.append(step)
    return out


class MapCheck(NamedTuple):
    """A footstep sequence measured on the map.

    Attributes:
        sole: (N,) least signed distance [m] of footstep j's sole to any obstacle at ``t_j``
            where it may be negative (exact), else a lower bound of it >= 0.
        dcbf: (N,) least D-CBF margin [m] of step j,
            ``min_i h_i(p_{j+1}, t_{j+1}) - (1 - gamma) h_i(p_j, t_j)`` (inf without obstacles).
    """

    sole: np.ndarray
    dcbf: np.ndarray

    @property
    def collides(self) -> bool:
        """A sole overlaps an obstacle at its step's time."""
        return bool(len(self.sole) and self.sole.min() < 0.0)

    @property
    def dcbf_violated(self) -> bool:
        """The true D-CBF condition fails on some step (beyond :data:`DCBF_TOL`)."""
        return bool(len(self.dcbf) and self.dcbf.min() < -DCBF_TOL)

    @property
    def unsafe(self) -> bool:
        """Either of the two."""
        return self.collides or self.dcbf_violated


def check_on_map(
    obstacles: Sequence[Obstacle],
    start: Footstep,
    footsteps: Sequence[Footstep],
    time: float,
    step_time: float,
    *,
    radius: float,
    gamma: float,
    foot: FootGeometry = BIPED_FOOT,
) -> MapCheck:
    """Measure ``footsteps`` (footstep j lands at ``time + (j + 1) step_time`` [s]) planned
    from stance ``start`` (at ``time``) against ``obstacles`` at their predicted poses.

    ``radius`` [m] is the disc about a footstep point the barrier keeps clear (footprint, map
    error and margin), ``gamma`` the D-CBF rate in (0, 1].
    """
    check_gamma(gamma)
    n, k = len(footsteps), len(obstacles)
    sole = np.full(n, np.inf)
    dcbf = np.full(n, np.inf)
    if not k:
        return MapCheck(sole, dcbf)
    axes = np.array([o.ellipse.semi_axes for o in obstacles])
    yaw = np.array([o.ellipse.yaw for o in obstacles])

    def centres(t: float) -> np.ndarray:
        return np.array([o.center_at(t) for o in obstacles])

    before = signed_distance(start.position, centres(time), axes, yaw) - radius
    for j, step in enumerate(footsteps):
        t = time + (j + 1) * step_time
        at = centres(t)
        sole[j] = _least_sole_distance(obstacles, at, axes, yaw, step, t, foot)
        after = signed_distance(step.position, at, axes, yaw) - radius
        dcbf[j] = float((after - (1.0 - gamma) * before).min())
        before = after
    return MapCheck(sole, dcbf)


def _least_sole_distance(
    obstacles: Sequence[Obstacle],
    centres: np.ndarray,
    axes: np.ndarray,
    yaw: np.ndarray,
    step: Footstep,
    t: float,
    foot: FootGeometry,
) -> float:
    """The least sole distance [m] to the obstacles (at ``centres`` (K, 2), time ``t``), exact
    where it may be negative, else a lower bound >= 0.

    The sole lies within ``foot.radius`` of the footstep point and the signed distance is
    1-Lipschitz, so ``dist(p) - foot.radius`` bounds it from below: the exact rectangle
    distance (~100 ellipse distances) is taken only for obstacles where that bound is
    negative.
    """
    bound = signed_distance(step.position, centres, axes, yaw) - foot.radius
    best = float(bound.min())
    if best >= 0.0:
        return best
    exact = [sole_distance(obstacles[i], step, t, foot) for i in np.flatnonzero(bound < 0.0)]
    return min(min(exact), float(bound[bound >= 0.0].min(initial=np.inf)))
