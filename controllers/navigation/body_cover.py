"""The body between the feet in the horizon planner's barrier: trunk and legs, covered by discs.

The sole cover (:mod:`~controllers.navigation.cover`) keeps each sole and its swing clear. The
biped's trunk and legs stand mostly above the soles, but not the strip between the two feet:
there the pelvis (box, half extent ``0.09`` m along the heading), the torso (``0.08``) and the
thighs (capsules, radius ``0.045``; ``robot/biped.xml``) project onto ground no sole covers, and
the tip of an ellipse can reach them (the first MuJoCo sample: a thigh 1.2 cm inside an
obstacle during an in-place turn).

**Cover.** A *band* about the segment between two points ``p, q`` [m]: every point within
``half_width`` of the segment's line whose projection falls on the segment (a rectangle ``|pq|``
long, ``2 half_width`` wide). It is covered by ``n`` discs centred on the segment at spacing
``s = |pq| / n``, radius ``hypot(half_width, s / 2)`` (the sole cover's construction), so the
smallest disc clearance (exact signed distance less the radius, less the barrier's growth) is a
lower bound of the band's clearance: certified, never optimistic. ``half_width`` is the largest
of the trunk's half extents along the heading and the thigh radius (:class:`BodyGeometry`).

**What is checked** for each planned step (stance foot ``a``, other foot ``o``, new footstep
``b``): the band between ``a`` and ``b`` (the pair the body stands over until the next step,
checked like the new sole: against the obstacle at the touchdown grown by its motion over a
step) and the band along the pelvis' path over the step, from the old pair's midpoint
``(o + a) / 2`` to the new pair's ``(a + b) / 2`` (checked like the swing: against the centre at
the step's middle). With the 0.193 m step width both bands stay within the soles' own lateral
reach (the end discs reach ``|pq| / 2 - s / 2 + radius`` = 0.165 m from the centre, the sole
cover 0.168 m), so the robot is not made wider: only the strip between the feet is added.

Against static obstacles only. For a moving one the soles' and swings' checks stand alone: a
band grown by the obstacle's motion over a step made head-on encounters ``unavoidable`` sooner,
and the choice among unsafe plans, ranked with the body's values, then walked the feet into the
mover (``tests/test_horizon.py::test_head_on``).

Not covered (measured on MuJoCo, ticks after the first step, walking and turning in place):
the pelvis sways over the stance foot during single support and its box (half width 0.13 m)
overhangs the soles' cover sideways by up to 7.8 cm (torso 7.4, thighs 6-7, shanks 5-6 cm);
that is the gait's sway, not a footstep's geometry, and covering it would make the robot about
0.5 m wide. The bands here took the waist links from 3.7 cm outside the soles' cover to 0.2 cm
and the head from 5.7 to 3.5 cm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.errors import check
from controllers.navigation.distance import signed_distance

PAIR_DISCS = 4
"""discs along the segment between the two feet (spacing <= 0.07 m at the walker's widths)"""
PATH_DISCS = 2
"""discs along the pelvis' path over a step (about a step length, <= 0.15 m)"""


@dataclass(frozen=True)
class BodyGeometry:
    """The trunk and legs as the planner sees them (from the MJCF: ``robot.mjcf.body_geometry``).

    Attributes:
        trunk_half_length: the largest half extent of the trunk's boxes (pelvis, torso) along
            the heading [m].
        leg_radius: the largest radius of the leg capsules (thighs, shanks) [m].
    """

    trunk_half_length: float
    leg_radius: float

    def __post_init__(self) -> None:
        for name in ("trunk_half_length", "leg_radius"):
            value = getattr(self, name)
            check(0.0 < value < math.inf, f"BodyGeometry.{name}", value, "must be finite and > 0")

    @property
    def half_width(self) -> float:
        """The band's half width about the segment between the feet [m]."""
        return max(self.trunk_half_length, self.leg_radius)


BIPED_BODY = BodyGeometry(trunk_half_length=0.09, leg_radius=0.045)
"""The shipped biped's (``robot/biped.xml``: pelvis box half extent 0.09 m along x, torso 0.08,
thigh capsules radius 0.045; ``tests/test_body_cover.py`` ties it to the MJCF)."""


@dataclass(frozen=True)
class BodyCover:
    """How the bands are covered: their ``half_width`` [m] and discs per band."""

    half_width: float
    pair_discs: int = PAIR_DISCS
    path_discs: int = PATH_DISCS

    @staticmethod
    def of(body: BodyGeometry) -> BodyCover:
        return BodyCover(body.half_width)

    def discs(self, p: np.ndarray, q: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The cover of the bands from (M, 2) ``p`` to ``q`` [m]: disc centres (M, n, 2) [m]
        and radii (M,) [m]."""
        t = (np.arange(n) + 0.5) / n
        centres = p[:, None, :] + t[None, :, None] * (q - p)[:, None, :]
        length = np.hypot(*(q - p).T)
        return centres, np.hypot(self.half_width, 0.5 * length / n)

    def values(
        self,
        stance: tuple[np.ndarray, np.ndarray],
        other: tuple[np.ndarray, np.ndarray],
        new: tuple[np.ndarray, np.ndarray],
        table,
        depth: int,
        grow_pair: np.ndarray,
        grow_path: np.ndarray,
        cap: float = 0.0,
    ) -> np.ndarray:
        """(M,) the smallest clearance [m] of the body over (M,) steps from the ``stance``
        foot's ``(x, y)`` [m] (the ``other`` foot where it stood) to the ``new`` footstep:
        the band between stance and new foot against ``table`` (an
        :class:`~controllers.navigation.cover.ObstacleTable`)'s centres at ``depth`` grown by
        ``grow_pair`` (K,) [m], the pelvis' path against the centres at the step's middle
        grown by ``grow_path`` (K,) [m]. Exact where below ``cap`` [m], elsewhere ``>= cap``."""
        a = np.column_stack(stance)
        o = np.column_stack(other)
        b = np.column_stack(new)
        pair = band_clearance(
            *self.discs(a, b, self.pair_discs), table, table.centres[depth], grow_pair, cap
        )
        mid0, mid1 = 0.5 * (o + a), 0.5 * (a + b)
        path = band_clearance(
            *self.discs(mid0, mid1, self.path_discs), table, table.mids[depth], grow_path, cap
        )
        return np.minimum(pair, path)


def band_clearance(
    centres: np.ndarray,
    radii: np.ndarray,
    table,
    obstacle_centres: np.ndarray,
    grow: np.ndarray,
    cap: float,
) -> np.ndarray:
    """(M,) ``min over discs and static obstacles of signed_distance - radius - grow`` [m] for
    the discs (M, n, 2) of radius (M,) [m] against the obstacles of ``table`` centred at
    ``obstacle_centres`` (K, 2) [m], grown by ``grow`` (K,) [m]; pairs whose bound exceeds
    ``cap`` [m] keep that bound (so the result is exact below ``cap``)."""
    m, n = centres.shape[:2]
    k = len(table)
    if not (m and k):
        return np.full(m, np.inf)
    mid = centres.mean(axis=1)  # (M, 2)
    reach = np.hypot(*(centres[:, -1] - mid).T) + radii  # every disc point within this of mid
    gap = np.hypot(
        mid[:, 0, None] - obstacle_centres[None, :, 0],
        mid[:, 1, None] - obstacle_centres[None, :, 1],
    )
    lower = gap - table.reach[None, :] - reach[:, None] - grow[None, :]  # (M, K)
    lower[:, table.moving] = np.inf  # static obstacles only (module docstring)
    out = np.maximum(lower, cap).min(axis=1)
    mi, ki = np.nonzero(lower < cap)
    if not len(mi):
        return out
    pts = centres[mi].reshape(-1, 2)
    kk = np.repeat(ki, n)
    ctr = obstacle_centres[kk]
    axes = table.axes[kk]
    d = signed_distance(pts, ctr, axes, table.yaw[kk]).reshape(-1, n).min(axis=1)
    val = d - radii[mi] - grow[ki]
    exact = np.full((m, k), np.inf)
    exact[mi, ki] = val
    far = np.where(lower < cap, np.inf, np.maximum(lower, cap))
    return np.minimum(exact, far).min(axis=1)
