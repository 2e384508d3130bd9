"""The footprint barrier of the receding-horizon planner, vectorized: soles and swings covered
by discs, their exact signed distances to the (moving) ellipses.

A sole (``FootGeometry``, length ``L`` along the heading, width ``W``) is covered by ``n`` discs
centred on its long axis at spacing ``L / n``, radius ``sqrt((W/2)^2 + (L/2n)^2)`` (4 discs on
the 0.24 x 0.13 m biped sole: radius 0.0716 m, 6.6 mm wider than the sole each side). A disc is
clear of an ellipse by ``signed_distance(centre, E) - radius`` exactly (the Minkowski sum of an
ellipse and a disc is ``{dist <= r}``), so the smallest disc clearance, less the map error and
margin, is a lower bound of the sole's clearance: the barrier ``B`` is certified, never
optimistic.

Moving obstacles: a sole placed at ``t`` stands until ``t + T`` and its swing ends at ``t``; it is
checked against the centre predicted at ``t`` grown by ``speed * T`` (every pose within
``[t - T, t + T]``) plus ``speed_uncertainty * (t + T - now)``. The swing from the previous
footstep of the same foot is the swept box of :func:`controllers.navigation.footprint.
swing_distance` (its sole stays within it whatever the timing), covered the same way by discs
along the box, against the centre at the swing's middle grown by ``speed * T / 2``.

A broad phase keeps the exact distance to the pairs that can be closer than a ``cap``: the
barrier used by the D-CBF condition is ``min(B, cap)`` (the same safe set ``B >= 0``; far away
it holds at ``cap`` and the condition ``B' >= (1 - gamma) B`` is then met at once).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.angles import wrap
from controllers.navigation.distance import BROAD_SLACK, broad_gap, signed_distance
from controllers.navigation.foot import FootGeometry
from controllers.navigation.obstacle_table import ObstacleTable

_ZERO_SWING = 1e-6  # [m] a swing shorter than this keeps the sole's own yaw (an in-place pair)


@dataclass(frozen=True)
class SoleCover:
    """The discs covering a sole: ``offsets`` (n,) along the heading [m] and one ``radius`` [m]."""

    offsets: np.ndarray
    radius: float
    spacing: float
    half_length: float
    half_width: float

    @staticmethod
    def of(foot: FootGeometry, n: int = 4) -> SoleCover:
        s = foot.length / n
        offsets = -0.5 * foot.length + s * (np.arange(n) + 0.5)
        r = math.hypot(0.5 * foot.width, 0.5 * s)
        return SoleCover(offsets, r, s, 0.5 * foot.length, 0.5 * foot.width)

    @property
    def reach(self) -> float:
        """Farthest any disc point lies from the sole's centre [m]."""
        return float(np.abs(self.offsets).max()) + self.radius


def _pair_distance(points, ctr, k_index, table: ObstacleTable) -> np.ndarray:
    """(P,) exact signed distance [m] of (P, 2) points to obstacles ``k_index`` (P,) centred at
    ``ctr`` (P, 2): circles in closed form, ellipses by Newton."""
    out = np.empty(len(k_index))
    circ = table.circle[k_index]
    if circ.any():
        d = points[circ] - ctr[circ]
        out[circ] = np.hypot(d[:, 0], d[:, 1]) - table.axes[k_index[circ], 0]
    ell = ~circ
    if ell.any():
        ke = k_index[ell]
        out[ell] = signed_distance(points[ell], ctr[ell], table.axes[ke], table.yaw[ke])
    return out


def disc_clearance(
    px: np.ndarray,
    py: np.ndarray,
    radii: np.ndarray | float,
    ctr: np.ndarray,
    k_index: np.ndarray,
    table: ObstacleTable,
    limit: np.ndarray | None = None,
) -> np.ndarray:
    """(P,) the least exact clearance [m] ``signed_distance - radius`` of each row of (P, n)
    discs (centres ``px``, ``py``; ``radii`` a scalar, (n,) or (P, n) [m]) to obstacle
    ``k_index`` (P,) centred at ``ctr`` (P, 2); with ``limit`` (P,) [m], a row whose discs
    are all at least that clear reads ``inf``. The one kernel of every disc cover (the sole's,
    the swing's box; any set of discs with centres and radii).

    A disc is computed only if it can be the least: its lower bound (centre distance less the
    larger semi-axis) is at most the row's least upper bound (centre distance less the smaller
    one: the ellipse holds that disc), both widened by ``BROAD_SLACK``; the least of the
    computed ones is then the least of all, the same float."""
    dx = px - ctr[:, 0, None]
    dy = py - ctr[:, 1, None]
    gap = broad_gap(dx, dy) - radii
    lo = gap - (table.reach[k_index] + BROAD_SLACK)[:, None]
    hi = gap - (table.axes[k_index].min(axis=1) - BROAD_SLACK)[:, None]
    need = lo <= hi.min(axis=1, keepdims=True)
    if limit is not None:
        need &= lo < limit[:, None]
    pi, di = np.nonzero(need)
    out = np.full(px.shape, np.inf)
    points = np.column_stack((px[pi, di], py[pi, di]))
    r = np.broadcast_to(radii, px.shape)[pi, di]
    out[pi, di] = _pair_distance(points, ctr[pi], k_index[pi], table) - r
    return out.min(axis=1)


def _pairs(
    centres: np.ndarray, grow: np.ndarray, mi: np.ndarray, ki: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The obstacle centres (P, 2) [m] and growths (P,) [m] of the (row ``mi``, obstacle
    ``ki``) pairs, from ``centres`` (K, 2) or per row (M, K, 2) and ``grow`` (K,) or (M, K)."""
    ctr = centres[mi, ki] if centres.ndim == 3 else centres[ki]
    g = grow[mi, ki] if grow.ndim == 2 else grow[ki]
    return ctr, g


def sole_values(
    x: np.ndarray,
    y: np.ndarray,
    heading: np.ndarray,
    table: ObstacleTable,
    centres: np.ndarray,
    grow: np.ndarray,
    cover: SoleCover,
    cap: float,
    below: np.ndarray | None = None,
) -> np.ndarray:
    """(M, K) ``min(B, cap)``: each sole's (M,) barrier [m] to each obstacle, ``B = min over
    discs of signed_distance - radius - grow`` (``centres`` (K, 2) or per sole (M, K, 2),
    ``grow`` (K,) or (M, K) [m]: map error, margin, motion); exact wherever it is below
    ``cap`` [m]. With ``below`` (M,) [m], exact only below ``min(cap, below)`` of each row;
    a value at or above it may read ``cap`` (the pairs it rules out are not computed: for a
    caller that needs only the values below it, e.g. only the negative ones)."""
    m, k = len(x), len(table)
    out = np.full((m, k), cap)
    if not (m and k):
        return out
    per_row = centres.ndim == 3
    grow2 = grow if grow.ndim == 2 else grow[None, :]
    cx = centres[..., 0] if per_row else centres[None, :, 0]
    cy = centres[..., 1] if per_row else centres[None, :, 1]
    lower = broad_gap(x[:, None] - cx, y[:, None] - cy) - table.reach[None, :] - cover.reach - grow2
    top = cap if below is None else np.minimum(cap, below)[:, None]  # (the search: scalar)
    mi, ki = np.nonzero(lower < top + BROAD_SLACK)
    if not len(mi):
        return out
    c, s = np.cos(heading[mi]), np.sin(heading[mi])
    px = x[mi, None] + c[:, None] * cover.offsets[None, :]
    py = y[mi, None] + s[:, None] * cover.offsets[None, :]
    ctr, g = _pairs(centres, grow, mi, ki)
    limit = (cap if below is None else top[mi, 0]) + g + BROAD_SLACK
    d = disc_clearance(px, py, cover.radius, ctr, ki, table, limit)
    out[mi, ki] = np.minimum(d - g, cap)
    return out


def swing_values(
    start: tuple[np.ndarray, np.ndarray, np.ndarray],
    end: tuple[np.ndarray, np.ndarray, np.ndarray],
    table: ObstacleTable,
    centres: np.ndarray,
    grow: np.ndarray,
    cover: SoleCover,
    cap: float = 0.0,
    skip_above: float = math.inf,
) -> np.ndarray:
    """(M,) the smallest clearance [m] over the obstacles of a sole swinging from ``start`` to
    ``end`` (``(x, y, heading)`` (M,) each), exact where below ``cap`` [m] (elsewhere a lower
    bound ``>= cap``); ``centres`` (K, 2) at the swing's middle (or per swing (M, K, 2)),
    ``grow`` (K,) or (M, K) [m]. ``skip_above`` [m]: a swing whose clearance is certainly at
    least this (:func:`_swing_bound`) is not computed and reads ``inf``, nor is a disc that
    certainly is (:func:`disc_clearance`'s ``limit``): below ``skip_above`` the value is the
    same float, at or above it some value at least ``skip_above`` (for a caller that takes
    the least of it and values below ``skip_above``).

    The swept box (:func:`controllers.navigation.footprint.swing_distance`): along the line
    between the footholds, ``|line| + 2 (l cos delta + w sin delta)`` long and ``2 (w cos delta
    + l sin delta)`` wide (``l, w`` half the sole, ``delta`` the largest angle between the
    sole's yaw and the line), covered by discs at spacing at most the sole cover's, so that a
    swing that does not move is its sole's own cover.
    """
    m, k = len(start[0]), len(table)
    out = np.full(m, np.inf)
    if not (m and k):
        return out
    if skip_above < math.inf:
        keep = _swing_bound(start, end, table, centres, grow, cover) < skip_above
        if not keep.all():
            if keep.any():  # (each swing's value is computed on its own: the same floats)
                rows = centres[keep] if centres.ndim == 3 else centres
                more = grow[keep] if grow.ndim == 2 else grow
                out[keep] = _swing_rows(
                    tuple(a[keep] for a in start),
                    tuple(a[keep] for a in end),
                    table,
                    rows,
                    more,
                    cover,
                    cap,
                    skip_above,
                )
            return out
    return _swing_rows(start, end, table, centres, grow, cover, cap, skip_above)


def _swing_rows(
    start: tuple[np.ndarray, np.ndarray, np.ndarray],
    end: tuple[np.ndarray, np.ndarray, np.ndarray],
    table: ObstacleTable,
    centres: np.ndarray,
    grow: np.ndarray,
    cover: SoleCover,
    cap: float,
    skip_above: float,
) -> np.ndarray:
    """:func:`swing_values` of every row (its discs certainly at least ``skip_above`` clear,
    less their growth, not computed)."""
    x0, y0, h0 = start
    x1, y1, h1 = end
    m, k = len(x0), len(table)
    sx, sy = x1 - x0, y1 - y0
    span = np.hypot(sx, sy)
    still = span < _ZERO_SWING
    along = np.where(still, h1, np.arctan2(sy, sx))
    delta = np.maximum(np.abs(wrap(h0 - along)), np.abs(wrap(h1 - along)))
    delta = np.where(delta > 0.5 * math.pi, math.pi - delta, delta)
    hl, hw = cover.half_length, cover.half_width
    cd, sd = np.cos(delta), np.sin(delta)
    ext = hl * cd + hw * sd  # the box's reach beyond each foothold along the line
    half_w = hw * cd + hl * sd
    box = np.where(still, 0.0, span) + 2.0 * ext
    n = np.maximum(1, np.ceil(box / cover.spacing - 1e-9)).astype(int)
    radius = np.hypot(half_w, 0.5 * box / n)
    # broad phase: the box lies within hypot(ext, half_w) of the segment
    per_row = centres.ndim == 3
    cx = (centres[..., 0] if per_row else centres[None, :, 0]) - x0[:, None]
    cy = (centres[..., 1] if per_row else centres[None, :, 1]) - y0[:, None]
    n2 = np.maximum(span * span, 1e-18)[:, None]
    u = np.clip((cx * sx[:, None] + cy * sy[:, None]) / n2, 0.0, 1.0)
    gap = broad_gap(cx - u * sx[:, None], cy - u * sy[:, None])
    grow2 = grow if grow.ndim == 2 else grow[None, :]
    lower = gap - table.reach[None, :] - (ext + radius)[:, None] - grow2
    best = lower.min(axis=1)
    near = lower < cap + BROAD_SLACK
    mi, ki = np.nonzero(near)
    if not len(mi):
        return np.maximum(best, cap)
    nmax = int(n[mi].max())
    j = np.arange(nmax)[None, :]
    nn = n[mi][:, None]
    frac = (np.minimum(j, nn - 1) + 0.5) / nn - 0.5  # pad with the last disc
    mx, my = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    ca, sa = np.cos(along[mi]), np.sin(along[mi])
    off = frac * box[mi][:, None]
    px = mx[mi][:, None] + ca[:, None] * off
    py = my[mi][:, None] + sa[:, None] * off
    ctr, g = _pairs(centres, grow, mi, ki)
    limit = None if skip_above == math.inf else skip_above + g + BROAD_SLACK
    val = disc_clearance(px, py, radius[mi][:, None], ctr, ki, table, limit) - g
    exact = np.full((m, k), np.inf)
    exact[mi, ki] = val
    far = np.where(near, np.inf, np.maximum(lower, cap))
    return np.minimum(exact, far).min(axis=1)


def _swing_bound(
    start: tuple[np.ndarray, np.ndarray, np.ndarray],
    end: tuple[np.ndarray, np.ndarray, np.ndarray],
    table: ObstacleTable,
    centres: np.ndarray,
    grow: np.ndarray,
    cover: SoleCover,
) -> np.ndarray:
    """(M,) a cheap lower bound [m] of :func:`swing_values` (below it by a little more than
    :data:`~controllers.navigation.distance.BROAD_SLACK`): every point of the swept box lies
    within ``|line| / 2 + E + hypot(E, spacing / 2)`` of the footholds' midpoint, ``E =
    hypot(l, w)`` bounding both the box's reach beyond a foothold and its half width."""
    x0, y0, _ = start
    x1, y1, _ = end
    e = math.hypot(cover.half_length, cover.half_width)
    reach = e + math.hypot(e, 0.5 * cover.spacing) * (1.0 + 1e-6)
    half = 0.5 * broad_gap(x1 - x0, y1 - y0)
    mx, my = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    per_row = centres.ndim == 3
    cx = (centres[..., 0] if per_row else centres[None, :, 0]) - mx[:, None]
    cy = (centres[..., 1] if per_row else centres[None, :, 1]) - my[:, None]
    grow2 = grow if grow.ndim == 2 else grow[None, :]
    gap = broad_gap(cx, cy) - table.reach[None, :] - grow2
    return gap.min(axis=1) - half - reach - BROAD_SLACK
