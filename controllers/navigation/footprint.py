"""Where the robot's soles are and whether they overlap an obstacle: the start check, and the
step model's collision monitor (the sole at touchdown, the swing foot's path in between).

The soles are :class:`controllers.navigation.foot.FootGeometry` rectangles (default: the
shipped biped's, :data:`~controllers.navigation.foot.BIPED_FOOT`) centred on the footsteps,
long along the walking heading; their signed distance to an ellipse is exact
(:func:`controllers.navigation.distance.rectangle_distance`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from controllers.angles import wrap
from controllers.navigation.distance import rectangle_distance
from controllers.navigation.foot import BIPED_FOOT, FootGeometry
from controllers.navigation.footstep_map import Footstep
from controllers.navigation.obstacles import ConstantVelocity, Obstacle, Waypoints


def sole_distance(
    obstacle: Obstacle, step: Footstep, t: float = 0.0, foot: FootGeometry = BIPED_FOOT
) -> float:
    """Signed distance [m] of ``step``'s sole (``foot``) to ``obstacle`` at time ``t`` [s];
    < 0: the sole reaches that far inside."""
    size = (foot.length, foot.width)
    return rectangle_distance(obstacle.ellipse_at(t), step.position, step.heading, size)


def first_overlap(
    obstacles: Sequence[Obstacle],
    feet: Sequence[Footstep],
    t: float = 0.0,
    foot: FootGeometry = BIPED_FOOT,
) -> tuple[int, int, float] | None:
    """``(obstacle index, foot index, depth [m])`` of the first obstacle a sole of ``feet``
    overlaps at time ``t`` [s] (obstacle order, then foot order), or None."""
    for i, o in enumerate(obstacles):
        for j, step in enumerate(feet):
            d = sole_distance(o, step, t, foot)
            if d < 0.0:
                return i, j, -d
    return None


def obstacle_speed(obstacle: Obstacle) -> float:
    """Bound on the obstacle centre's speed [m/s] (0 when static)."""
    m = obstacle.motion
    if isinstance(m, ConstantVelocity):
        return math.hypot(*m.velocity)
    if isinstance(m, Waypoints):
        return float(m.speed)
    return 0.0


def swing_distance(
    obstacle: Obstacle,
    start: Footstep,
    end: Footstep,
    t0: float,
    t1: float,
    foot: FootGeometry = BIPED_FOOT,
) -> float:
    """Lower bound [m] of the signed distance to ``obstacle`` of a sole (``foot``) swinging
    from footstep ``start`` to ``end`` at any timing within ``[t0, t1]`` [s], while the
    obstacle moves.

    The gait moves the swing foot horizontally on the straight line between its footholds,
    its yaw between theirs. With ``delta`` the largest angle between the sole's yaw and the
    line, the swept sole stays inside the rectangle along the line, ``|line| + 2 (l cos delta +
    w sin delta)`` long and ``2 (w cos delta + l sin delta)`` wide (``l, w`` the sole's half
    sizes). The obstacle's centre stays within ``speed (t1 - t0) / 2`` of its pose at the middle
    time, and the signed distance is 1-Lipschitz in a translation, which gives the bound.
    """
    p0, p1 = start.position, end.position
    span = p1 - p0
    length = float(np.hypot(*span))
    along = math.atan2(span[1], span[0]) if length > 1e-9 else end.heading
    delta = max(abs(wrap(h - along)) for h in (start.heading, end.heading))
    delta = min(delta, math.pi - delta) if delta > 0.5 * math.pi else delta  # a sole is symmetric
    hl, hw = 0.5 * foot.length, 0.5 * foot.width
    c, s = math.cos(delta), math.sin(delta)
    box = (length + 2.0 * (hl * c + hw * s), 2.0 * (hw * c + hl * s))
    mid = 0.5 * (t0 + t1)
    sweep = 0.5 * obstacle_speed(obstacle) * abs(t1 - t0)
    return rectangle_distance(obstacle.ellipse_at(mid), 0.5 * (p0 + p1), along, box) - sweep


def sole_distance_bound(
    obstacle: Obstacle, step: Footstep, t: float = 0.0, foot: FootGeometry = BIPED_FOOT
) -> float:
    """A cheap lower bound [m] of :func:`sole_distance`: the sole lies within ``foot.radius`` of
    ``step`` and the ellipse within ``max(a, b)`` of its centre (a broad phase)."""
    c = obstacle.center_at(t)
    gap = math.hypot(step.x - float(c[0]), step.y - float(c[1]))
    return gap - max(obstacle.ellipse.semi_axes) - foot.radius


def swing_distance_bound(
    obstacle: Obstacle,
    start: Footstep,
    end: Footstep,
    t0: float,
    t1: float,
    foot: FootGeometry = BIPED_FOOT,
) -> float:
    """A cheap lower bound [m] of :func:`swing_distance`: its swept box lies within
    ``l + w`` (the sole's half sizes) of the segment between the footholds, the obstacle within
    ``max(a, b)`` of its centre at the middle time, less the same motion term."""
    c = np.asarray(obstacle.center_at(0.5 * (t0 + t1)), dtype=float)
    p0, p1 = start.position, end.position
    span = p1 - p0
    n2 = float(span @ span)
    u = 0.0 if n2 <= 0.0 else min(1.0, max(0.0, float((c - p0) @ span) / n2))
    gap = float(np.hypot(*(c - (p0 + u * span))))
    reach = 0.5 * (foot.length + foot.width) + max(obstacle.ellipse.semi_axes)
    return gap - reach - 0.5 * obstacle_speed(obstacle) * abs(t1 - t0)
