"""Many in-place turns on the footstep map at once (for the ``"turn_in_place"`` fallback).

:func:`controllers.navigation.fallback.best_turn_in_place` looks at every in-place turn of a grid
and,
for each, at every forward step after it: 120 x 121 footsteps. One
:meth:`FootstepMap.turn_in_place` plus one :meth:`EllipseBarrier.next_points` per turn costs
~50 us of Python each; these do all turns with a few numpy operations. They repeat the
footstep map's arithmetic operation for operation (eq. 25: ``p + R(phi) @ offset``, one 2x2
product per footstep), so the results are the same floats as the per-turn calls
(``tests/test_nav_fallback.py`` checks it bit for bit).
"""

from __future__ import annotations

import numpy as np

from controllers.navigation.barrier import EllipseBarrier
from controllers.navigation.footstep_map import Footstep, FootstepMap, Side, other_side


def rotate(phi: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """(n, 2) ``R(phi_i) @ offset`` for (n,) headings [rad] and a (2,) offset [m]."""
    c, s = np.cos(phi), np.sin(phi)
    r = np.empty((len(phi), 2, 2))
    r[:, 0, 0], r[:, 0, 1], r[:, 1, 0], r[:, 1, 1] = c, -s, s, c
    return r @ offset


def turned_in_place(
    fmap: FootstepMap, step: Footstep, turns: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Headings (n,) [rad] and positions (n, 2) [m] of ``fmap.turn_in_place(step, t)`` for
    each of the (n,) ``turns`` [rad]; the stance side of all of them is the other foot."""
    heading = step.heading + fmap.heading_gain * np.asarray(turns, dtype=float)
    return heading, step.position + rotate(heading, fmap.offset(step.side, True))


def barrier_points(
    bar: EllipseBarrier,
    fmap: FootstepMap,
    heading: np.ndarray,
    position: np.ndarray,
    side: Side,
) -> np.ndarray:
    """(n, 2) ``bar.where`` of the n footsteps ``(heading, position)`` on stance ``side`` [m]."""
    if bar.point == "foot":
        return position
    return position + rotate(heading, fmap.offset(side, True)) * 0.5


def next_barrier_points(
    bar: EllipseBarrier,
    fmap: FootstepMap,
    heading: np.ndarray,
    position: np.ndarray,
    side: Side,
    dphis: np.ndarray,
) -> np.ndarray:
    """(n, G, 2) ``bar.next_points`` [m] from each of the n stance footsteps
    ``(heading, position)`` on ``side`` for each of the (G,) ``dphis`` [rad]."""
    ref = heading + fmap.heading_gain * 0.0 + fmap.heading_bias  # fmap.next(step, 0)
    ref_position = position + rotate(ref, fmap.offset(side, False))
    d = barrier_points(bar, fmap, ref, ref_position, other_side(side)) - position
    c, s = np.cos(ref), np.sin(ref)
    ox = (c * d[:, 0] + s * d[:, 1])[:, None]  # the offset in the heading frame
    oy = (-s * d[:, 0] + c * d[:, 1])[:, None]
    phi = ref[:, None] + fmap.heading_gain * np.asarray(dphis, dtype=float)
    cp, sp = np.cos(phi), np.sin(phi)
    return position[:, None, :] + np.stack((cp * ox - sp * oy, sp * ox + cp * oy), axis=-1)
