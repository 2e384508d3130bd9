"""The body in the horizon planner's barrier: trunk and legs over a step, covered by discs.

The sole cover (:mod:`~controllers.navigation.cover`) keeps each sole and its swing clear. The
biped's trunk and legs stand mostly above the soles, but not all of them, and not at every
moment of a step (measured on MuJoCo, every tick of a walk, the body's geoms projected on the
ground against the soles' and swings' discs at the realized footsteps):

- between the two feet the pelvis (box, half extents ``0.09 x 0.13`` m), the torso
  (``0.08 x 0.13``) and the thighs (capsules, radius ``0.045``; ``robot/biped.xml``) project
  onto ground no sole covers (an ellipse tip there reached a thigh: 1.2 cm inside);
- the trunk does not stay over the walking centre: during single support it sways towards the
  stance foot and it trails the feet (at 0.145 m steps its centre is 7 cm behind the midpoint
  of the two footsteps at touchdown), so its box reaches up to 8.5 cm outside the soles'
  cover (behind the new stance foot, and outwards over it during side steps);
- the swinging leg's knee leads its foot: at mid swing the knee is up to 0.16 m ahead of the
  swing foot's centre, the thigh 4.5 cm beyond the sole cover's toe (the contacts on MuJoCo in
  front of a wall during a blocked hold, and seed 61 of the static_clutter sweep).

**Cover.** A *band* about the segment between two points ``p, q`` [m]: every point within
``half_width`` of the segment's line whose projection falls on the segment (a rectangle ``|pq|``
long, ``2 half_width`` wide). It is covered by ``rows`` rows of ``n`` discs, each row on the
centre line of its strip of the band (``2 half_width / rows`` wide), at spacing ``s = |pq| /
n``, radius ``hypot(half_width / rows, s / 2)`` (the sole cover's construction), so the smallest
disc clearance (exact signed distance less the radius, less the barrier's growth) is a lower
bound of the band's clearance: certified, never optimistic. One row of a 0.26 m wide band
would reach 11 cm past its ends, two rows 4-5 cm.

**What is checked** for each planned step (stance foot ``a``, other foot ``o`` where the swing
starts, new footstep ``b``, with their headings):

- the *pair band* between ``a`` and ``b`` (half width the trunk's half length along the
  heading, or the thigh radius if larger: the strip between the feet the body stands over
  until the next step), against the obstacle at the touchdown grown by its motion over a step;
- the *trunk band*: the trunk box swept along the pelvis' path over the step. The path runs
  from the old pair's midpoint ``(o + a) / 2`` to the new pair's ``(a + b) / 2``, each moved
  ``sway`` towards the stance foot, and is lengthened at both ends by ``lag`` times its length
  plus the box's half length; the band's half width is the box's half width. The trunk's yaw
  lies between the three footsteps' headings, so the box is taken turned by their spread
  ``delta`` from the path: half extents ``w cos delta + l sin delta`` across and ``l cos delta +
  w sin delta`` along. Against the obstacle at the touchdown grown by its motion over a step;
- the *knee band*: the swing knee's path, from ``o + knee_lead u_o`` to ``b + knee_lead u_b``
  (``u``: the foot's heading), each end moved back towards the stance foot by half of how much
  wider than the step width its foot stands (a side step: the knee stays between the hip and
  the foot), half width the thigh radius; against the obstacle at the swing's middle grown as
  the swing is.

The geometry (box and capsule sizes) comes from the MJCF (``robot.mjcf.body_geometry``); the
motion (``sway``, ``lag``, ``knee_lead``: :class:`BodyMotion`) is the gait's, measured on MuJoCo
and checked by ``tests/test_body_cover.py``: every trunk and leg geom at every tick of a walk of
straight, 0.145 m, turning, in-place, backward and side steps lies within the cover of its step
to within 2.5 cm, where the soles and swings alone left it 4-9 cm out, and each of the three
motions is needed. What is left out is the trunk's sway (its centre moves 2-4 cm towards the
stance foot, most on side steps; the cover takes 1 cm): the pelvis box's rear corner behind the
stance heel at a long step's touchdown and the trunk turning 0.3 rad. Taking the whole sway
(3 cm) holds the body within 1.5 cm but makes the robot about 2 cm wider, and with the map's
error bound in every barrier (the barrier keeps the cover that much clear besides, of which
walks use 4-11 mm) the issue's tight gap (the feet's width + 2 map errors + 2 cm,
``static_scenes/tight_gap.toml``) is then refused on MuJoCo; with 1 cm it is passed, and the
measured clearance there stays 3.3 cm. The trunk band stays within the soles' own lateral reach (its
outer row's discs reach 4.4-4.8 cm beyond the stance foot's centre line at the 0.193 m step
width, 6.9 cm turning 0.3 rad; the sole cover 7.2 cm): the robot is made longer (the knee band
4.4 cm beyond the sole cover's toe, the trunk band behind the heel), not wider.

Against static obstacles only. For a moving one the soles' and swings' checks stand alone: a
band grown by the obstacle's motion over a step made head-on encounters ``unavoidable`` sooner,
and the choice among unsafe plans, ranked with the body's values, then walked the feet into the
mover (``tests/test_horizon.py::test_head_on``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.errors import check
from controllers.navigation.distance import signed_distance

PAIR_DISCS = 4
"""discs along the segment between the two feet (spacing <= 0.07 m at the walker's widths)"""
TRUNK_DISCS = 10
"""discs along the trunk band (the pelvis' path, lag and the box's length: <= 0.5 m)"""
TRUNK_ROWS = 2
"""rows of discs across the trunk band (0.26 m wide: one row would reach 11 cm past its ends)"""
KNEE_DISCS = 3
"""discs along the knee band (about two step lengths at most, <= 0.3 m)"""


@dataclass(frozen=True)
class BodyGeometry:
    """The trunk and legs as the planner sees them (from the MJCF: ``robot.mjcf.body_geometry``).

    Attributes:
        trunk_half_length: the largest half extent of the trunk's boxes (pelvis, torso) along
            the heading [m].
        trunk_half_width: the largest half extent of the trunk's boxes across the heading [m].
        leg_radius: the largest radius of the leg capsules (thighs, shanks) [m].
    """

    trunk_half_length: float
    trunk_half_width: float
    leg_radius: float

    def __post_init__(self) -> None:
        for name in ("trunk_half_length", "trunk_half_width", "leg_radius"):
            value = getattr(self, name)
            check(0.0 < value < math.inf, f"BodyGeometry.{name}", value, "must be finite and > 0")

    @property
    def half_width(self) -> float:
        """The pair band's half width about the segment between the feet [m]."""
        return max(self.trunk_half_length, self.leg_radius)


@dataclass(frozen=True)
class BodyMotion:
    """How the gait carries the trunk and the swing knee relative to the footsteps [m].

    Attributes:
        sway: how far the trunk's centre moves from the midpoint of two footsteps towards the
            stance foot during the step (the ZMP-preview gait shifts the centre of mass over
            the stance foot).
        lag: how far the trunk's centre strays along its path beyond the pair midpoints, as
            a fraction of the path's length [-] (the centre of mass moves smoothly while the
            footsteps jump: it trails the old pair's midpoint at the touchdown of a long step
            and overshoots the new pair's at the end of a backward one).
        knee_lead: how far ahead of its foot's centre, along the foot's heading, the swing
            knee's capsule end goes at mid swing (the thigh is raised to lift the foot).
    """

    sway: float
    lag: float
    knee_lead: float

    def __post_init__(self) -> None:
        for name in ("sway", "lag", "knee_lead"):
            value = getattr(self, name)
            check(0.0 <= value < 1.0, f"BodyMotion.{name}", value, "must be in [0, 1)")


BIPED_BODY = BodyGeometry(trunk_half_length=0.09, trunk_half_width=0.13, leg_radius=0.045)
"""The shipped biped's (``robot/biped.xml``: pelvis box half extents 0.09 x 0.13 m, torso
0.08 x 0.13, thigh capsules radius 0.045; ``tests/test_body_cover.py`` ties it to the MJCF)."""

BIPED_MOTION = BodyMotion(sway=0.01, lag=0.6, knee_lead=0.16)
"""The shipped gait's (0.39 s steps up to 0.145 m, ``robot/gait_config.py``), measured on
MuJoCo: the trunk's centre 2-4 cm towards the stance foot from the pairs' midpoint (1 cm taken:
the module docstring says why), 7 cm behind
the old pair's midpoint at a 0.145 m step's touchdown (0.48 of its path) and 4.4 cm beyond the
new pair's at the end of a 0.07 m backward step (0.63), the knee capsule's end 0.157 m ahead of
the swing foot; ``tests/test_body_cover.py`` checks that the cover they give holds the body on
MuJoCo and that each is needed."""


@dataclass(frozen=True)
class BodyCover:
    """How the bands are covered: the body's geometry and motion, and discs per band."""

    body: BodyGeometry
    motion: BodyMotion
    step_width: float = 0.0
    """the walker's step width [m] (the footstep map's; 0: no side-step correction of the knee)"""
    pair_discs: int = PAIR_DISCS
    trunk_discs: int = TRUNK_DISCS
    knee_discs: int = KNEE_DISCS

    @staticmethod
    def of(
        body: BodyGeometry, motion: BodyMotion = BIPED_MOTION, step_width: float = 0.0
    ) -> BodyCover:
        return BodyCover(body, motion, step_width)

    @property
    def half_width(self) -> float:
        """The pair band's half width [m]."""
        return self.body.half_width

    def reach(self, d: np.ndarray | float) -> np.ndarray | float:
        """How far from the stance foot [m] any point of the bands' discs can lie, for steps
        whose new and previous footsteps are at most ``d`` [m] (any shape) from it (a generous
        bound, for broad phases: this one's and the search's per layer)."""
        body, m = self.body, self.motion
        box = math.hypot(body.trunk_half_length, body.trunk_half_width)
        return (2.0 + 2.0 * m.lag) * d + m.sway + m.knee_lead + 3.0 * box + body.leg_radius

    @staticmethod
    def discs(
        p: np.ndarray, q: np.ndarray, n: int, half_width: float | np.ndarray, rows: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """The cover of the bands of ``half_width`` (scalar or (M,)) [m] from (M, 2) ``p`` to
        ``q`` [m] by ``rows`` rows of ``n`` discs (rows across the band, each covering its
        ``2 half_width / rows`` wide strip): disc centres (M, rows n, 2) [m] and radii (M,)
        [m]. A wide band needs 2 rows: one row's discs reach about ``half_width`` past its
        ends, two rows' about half that."""
        t = (np.arange(n) + 0.5) / n
        centres = p[:, None, :] + t[None, :, None] * (q - p)[:, None, :]
        length = np.hypot(*(q - p).T)
        width = np.broadcast_to(np.asarray(half_width, dtype=float), length.shape)
        if rows > 1:
            normal = np.column_stack((p[:, 1] - q[:, 1], q[:, 0] - p[:, 0]))
            normal /= np.maximum(length, 1e-12)[:, None]
            across = (2.0 * (np.arange(rows) + 0.5) / rows - 1.0)[:, None] * width[None, :]
            centres = np.concatenate(
                [centres + (c[:, None] * normal)[:, None, :] for c in across], axis=1
            )
        return centres, np.hypot(width / rows, 0.5 * length / n)

    def trunk_path(
        self,
        stance: np.ndarray,
        other: np.ndarray,
        new: np.ndarray,
        headings: tuple[np.ndarray, np.ndarray, np.ndarray],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The trunk band for (M, 2) footsteps [m] with their (M,) ``headings`` (stance, other,
        new) [rad]: its ends (M, 2), (M, 2) [m] and half widths (M,) [m]. The trunk's yaw lies
        between the three headings, so it turns at most their spread ``delta`` from the path
        (the stance heading where the path has no length): the box's half extents across and
        along the path are then at most ``w cos + l sin`` and ``l cos + w sin`` of ``delta``."""
        m, body = self.motion, self.body
        h = np.vstack([np.asarray(v, dtype=float) for v in headings])
        spread = np.minimum(np.ptp(np.unwrap(h, axis=0), axis=0), 0.5 * np.pi)
        cos, sin = np.cos(spread), np.sin(spread)
        half_width = body.trunk_half_width * cos + body.trunk_half_length * sin
        half_length = body.trunk_half_length * cos + body.trunk_half_width * sin
        mid0, mid1 = 0.5 * (other + stance), 0.5 * (stance + new)
        start = mid0 + _towards(stance - mid0, m.sway)
        end = mid1 + _towards(stance - mid1, m.sway)
        along = end - start
        length = np.hypot(*along.T)
        unit = np.column_stack((np.cos(h[0]), np.sin(h[0])))
        moving = length > 1e-9
        unit[moving] = along[moving] / length[moving, None]
        reach = (m.lag * length + half_length)[:, None] * unit
        return start - reach, end + reach, half_width

    def knee_path(
        self,
        stance: np.ndarray,
        other: tuple[np.ndarray, ...],
        new: tuple[np.ndarray, ...],
    ) -> tuple[np.ndarray, np.ndarray]:
        """The knee band's ends (M, 2), (M, 2) [m] for the swing from ``other`` to ``new``,
        each ``(x, y, heading)`` (M,) [m, m, rad], beside the (M, 2) ``stance`` foot [m]: each
        ``knee_lead`` ahead of its foot along the foot's heading, and, where the foot stands
        wider than ``step_width`` from the stance foot (a side step), half the excess back
        towards it (the knee stays between the hip and the foot)."""
        ends = []
        for foot in (other, new):
            x, y, h = (np.asarray(v, dtype=float) for v in foot)
            c, s = np.cos(h), np.sin(h)
            knee = np.column_stack((x + self.motion.knee_lead * c, y + self.motion.knee_lead * s))
            if self.step_width > 0.0:
                wide = np.abs((x - stance[:, 0]) * -s + (y - stance[:, 1]) * c)
                back = 0.5 * np.maximum(wide - self.step_width, 0.0)
                knee = knee + _towards(stance - np.column_stack((x, y)), 1.0) * back[:, None]
            ends.append(knee)
        return ends[0], ends[1]

    def values(
        self,
        stance: tuple[np.ndarray, np.ndarray, np.ndarray],
        other: tuple[np.ndarray, np.ndarray, np.ndarray],
        new: tuple[np.ndarray, np.ndarray, np.ndarray],
        table,
        depth: int,
        grow_pair: np.ndarray,
        grow_path: np.ndarray,
        cap: float = 0.0,
    ) -> np.ndarray:
        """(M,) the smallest clearance [m] of the body over (M,) steps from the ``stance``
        foot's ``(x, y, heading)`` [m, m, rad] (the ``other`` foot where it stood) to the
        ``new`` footstep: the pair and trunk bands against ``table`` (an
        :class:`~controllers.navigation.obstacle_table.ObstacleTable`)'s centres at ``depth``
        grown by ``grow_pair`` (K,) [m], the knee band against the centres at the step's
        middle grown by ``grow_path`` (K,) [m]. Exact where below ``cap`` [m], elsewhere
        ``>= cap``."""
        a = np.column_stack(stance[:2])
        o = np.column_stack(other[:2])
        b = np.column_stack(new[:2])
        centres = table.centres[depth]
        # broad phase: every disc point of the three bands lies within `reach` of the stance
        # foot (a generous bound); steps with no static obstacle that close keep the bound
        reach = self.reach(np.maximum(np.hypot(*(b - a).T), np.hypot(*(o - a).T)))
        gap = (
            np.hypot(a[:, 0, None] - centres[None, :, 0], a[:, 1, None] - centres[None, :, 1])
            - (table.reach + np.maximum(grow_pair, grow_path))[None, :]
        )
        gap[:, table.moving] = np.inf  # static obstacles only (module docstring)
        bound = np.maximum(gap.min(axis=1, initial=np.inf) - reach, cap)
        near = np.flatnonzero(bound <= cap)
        if len(near) < len(a):
            if len(near):
                bound[near] = self.values(
                    tuple(np.asarray(v)[near] for v in stance),
                    tuple(np.asarray(v)[near] for v in other),
                    tuple(np.asarray(v)[near] for v in new),
                    table,
                    depth,
                    grow_pair,
                    grow_path,
                    cap,
                )
            return bound
        pair = band_clearance(
            *self.discs(a, b, self.pair_discs, self.half_width), table, centres, grow_pair, cap
        )
        p, q, half_width = self.trunk_path(a, o, b, (stance[2], other[2], new[2]))
        trunk = band_clearance(
            *self.discs(p, q, self.trunk_discs, half_width, TRUNK_ROWS),
            table,
            centres,
            grow_pair,
            cap,
        )
        p, q = self.knee_path(a, other, new)
        knee = band_clearance(
            *self.discs(p, q, self.knee_discs, self.body.leg_radius),
            table,
            table.mids[depth],
            grow_path,
            cap,
        )
        return np.minimum(np.minimum(pair, trunk), knee)


def _towards(d: np.ndarray, distance: float) -> np.ndarray:
    """(M, 2) ``distance`` [m] along each (M, 2) ``d`` (0 where ``d`` is 0)."""
    n = np.hypot(*d.T)
    scale = np.where(n > 1e-12, distance / np.maximum(n, 1e-12), 0.0)
    return d * scale[:, None]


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
    # per disc, the same bound: only the discs that may fall below the cap are measured (the
    # others are >= cap, which is all the result says of them)
    off = np.repeat(radii[mi] + grow[ki], n)
    val = np.hypot(*(pts - ctr).T) - table.reach[kk] - off
    close = val < cap
    val = np.maximum(val, cap)
    c = np.flatnonzero(close)
    val[c] = signed_distance(pts[c], ctr[c], table.axes[kk[c]], table.yaw[kk[c]]) - off[c]
    val = val.reshape(-1, n).min(axis=1)
    exact = np.full((m, k), np.inf)
    exact[mi, ki] = val
    far = np.where(lower < cap, np.inf, np.maximum(lower, cap))
    return np.minimum(exact, far).min(axis=1)
