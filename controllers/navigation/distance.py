"""Exact signed distances to rotated ellipses: points, discs, sole rectangles and lines.

The one source of these distances (the planner's barrier, the step model's collision monitor
and the start check all use it). Signed: positive outside the ellipse, negative inside [m].

Point to ellipse. In the ellipse's frame, by symmetry in the first quadrant, the closest
boundary point of ``q = (u, v)`` is ``x_i = a_i^2 q_i / (t + a_i^2)`` where ``t`` is the root of

    F(t) = (a u / (t + a^2))^2 + (b v / (t + b^2))^2 - 1,

which is convex and decreasing on ``t > -min(a, b)^2``; ``t > 0`` outside, ``t < 0`` inside.
Newton from ``t0 = max(a u - a^2, b v - b^2)`` (where ``F >= 0``) climbs to the root without
overshooting (a convex decreasing function), and the distance
``|t| sqrt((u / (t + a^2))^2 + (v / (t + b^2))^2)`` has no cancellation. Typically 5-10 steps.

A disc of radius ``r`` at ``p`` is at ``dist(p) - r``: the Minkowski sum of an ellipse and a disc
is exactly ``{dist <= r}`` (the containment ellipse of
:meth:`controllers.navigation.obstacles.Ellipse.inflated` only contains it).
"""

from __future__ import annotations

import math

import numpy as np

from controllers.errors import check
from controllers.navigation.obstacles import Ellipse

_TINY = 1e-12  # [m] coordinates floored at this (moves a distance by <= 1e-12: 1-Lipschitz)
_NEWTON = 200  # Newton steps at most (typical 5-10; a point near the major axis inside: ~40)
_GOLDEN = 0.5 * (math.sqrt(5.0) - 1.0)
_SMALL = 512  # up to this many points _root steps all at once (no index sets)


BROAD_SLACK = 1e-9  # [m] a broad phase keeps pairs up to this much beyond its threshold


def broad_gap(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """``sqrt(dx^2 + dy^2)`` [m] (any shape), for broad phases only: within an ulp or two of
    ``np.hypot`` and several times cheaper per element on large arrays (measured 22 vs 136 us
    on 5,280 elements), so a broad phase comparing it against its threshold plus
    :data:`BROAD_SLACK` keeps every pair the exact test keeps (the few more it keeps get their
    exact distance, at or beyond the threshold)."""
    return np.sqrt(dx * dx + dy * dy)


def _frame(points, centers, semi_axes, yaw):
    """Broadcast and flatten: ``(u, v, a, b, c, s, shape)``, |coordinates| in each ellipse's
    frame (``c, s``: cos and sin of the yaw, ``(u, v)`` unfolded by ``sign``)."""
    p = np.asarray(points, dtype=float)
    ctr = np.asarray(centers, dtype=float)
    axes = np.asarray(semi_axes, dtype=float)
    yaw = np.asarray(yaw, dtype=float)
    shape = np.broadcast_shapes(p.shape[:-1], ctr.shape[:-1], axes.shape[:-1], yaw.shape)
    d = p - ctr
    c, s = np.cos(yaw), np.sin(yaw)
    qx = c * d[..., 0] + s * d[..., 1]
    qy = -s * d[..., 0] + c * d[..., 1]
    out = [np.broadcast_to(v, shape).ravel() for v in (qx, qy, axes[..., 0], axes[..., 1], c, s)]
    return (*out, shape)


def _root(u: np.ndarray, v: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) ``s = t + min(a, b)^2`` at the root ``t`` of ``F`` for first-quadrant
    ``(u, v) >= _TINY`` and semi-axes (N,) each.

    Solved for ``s``, not ``t``: deep inside near the major axis the root lies within
    ``b v`` of the pole ``-b^2``, which ``t`` would hold only to ``ulp(b^2) / (b v)``.
    """
    au, bv = a * u, b * v
    m = np.minimum(a, b) ** 2
    pa, pb = a * a - m, b * b - m  # one of the two is exactly 0
    s = np.maximum(au - pa, bv - pb)
    if len(s) <= _SMALL:
        return _root_small(s, au, bv, pa, pb)
    todo = np.arange(len(s))
    for _ in range(_NEWTON):
        if not len(todo):
            break
        ss, qa, qb = s[todo], pa[todo], pb[todo]
        ra, rb = au[todo] / (ss + qa), bv[todo] / (ss + qb)
        f = ra * ra + rb * rb - 1.0
        df = -2.0 * (ra * ra / (ss + qa) + rb * rb / (ss + qb))
        step = -f / df
        grow = step > 0.0  # F > 0: left of the root; rounding may give F <= 0 at the root
        new = np.where(grow, ss + step, ss)
        s[todo] = new
        done = ~grow | (step <= 1e-16 * new)
        todo = todo[~done]
    return s


def _root_small(s, au, bv, pa, pb) -> np.ndarray:
    """:func:`_root`'s Newton steps on all entries at once, converged ones held (the same
    floats as the index-set version, without its gathers: a few obstacles' worth of points
    costs one numpy call per operation, not per gather)."""
    active = np.ones(len(s), bool)
    for _ in range(_NEWTON):
        ga, gb = s + pa, s + pb
        ra, rb = au / ga, bv / gb
        ra2, rb2 = ra * ra, rb * rb
        step = (ra2 + rb2 - 1.0) / (2.0 * (ra2 / ga + rb2 / gb))  # -F / F'
        grow = active & (step > 0.0)
        new = np.where(grow, s + step, s)
        active = grow & (step > 1e-16 * new)
        s = new
        if not active.any():
            break
    return s


def _closest(u, v, a, b):
    """``(t, ga, gb, u, v)``: the root ``t`` and ``t + a^2``, ``t + b^2`` (each accurate near
    its pole) for the first-quadrant point ``(u, v)``; the closest boundary point is
    ``(a^2 u / ga, b^2 v / gb)``."""
    u, v = np.maximum(u, _TINY), np.maximum(v, _TINY)
    s = _root(u, v, a, b)
    m = np.minimum(a, b) ** 2
    return s - m, s + (a * a - m), s + (b * b - m), u, v


def signed_distance(
    points: np.ndarray,
    centers: np.ndarray,
    semi_axes: np.ndarray,
    yaw: np.ndarray | float = 0.0,
) -> np.ndarray:
    """Signed distance [m] from points to rotated ellipses, broadcast over leading axes.

    Args:
        points: (..., 2) [m].
        centers: (..., 2) ellipse centres [m].
        semi_axes: (..., 2) semi-axes ``(a, b)`` [m], ``a`` along ``yaw``.
        yaw: (...) rotation [rad].

    Returns:
        (...) broadcast shape: > 0 outside, < 0 inside, 0 on the boundary.
    """
    qx, qy, a, b, _, _, shape = _frame(points, centers, semi_axes, yaw)
    t, ga, gb, u, v = _closest(np.abs(qx), np.abs(qy), a, b)
    return np.copysign(np.abs(t) * np.hypot(u / ga, v / gb), t).reshape(shape)


def distance_and_normal(
    points: np.ndarray, centers: np.ndarray, semi_axes: np.ndarray, yaw: np.ndarray | float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """``(signed distance (...), gradient (..., 2))``: the gradient of the signed distance is
    the outward unit normal of the ellipse at the closest point (world frame)."""
    qx, qy, a, b, c, s, shape = _frame(points, centers, semi_axes, yaw)
    t, ga, gb, u, v = _closest(np.abs(qx), np.abs(qy), a, b)
    dist = np.copysign(np.abs(t) * np.hypot(u / ga, v / gb), t)
    nx, ny = np.copysign(u / ga, qx), np.copysign(v / gb, qy)  # M x, x the closest point
    norm = np.hypot(nx, ny)
    nx, ny = nx / norm, ny / norm
    grad = np.stack((c * nx - s * ny, s * nx + c * ny), axis=-1)
    return dist.reshape(shape), grad.reshape((*shape, 2))


def ellipse_distance(ellipse: Ellipse, points: np.ndarray) -> np.ndarray:
    """(N,) signed distance [m] of (N, 2) points (or () for one (2,) point) to ``ellipse``."""
    return signed_distance(points, ellipse.center, ellipse.semi_axes, ellipse.yaw)


def disc_distance(ellipse: Ellipse, centers: np.ndarray, radius: float) -> np.ndarray:
    """Signed distance [m] of discs of ``radius`` [m] at (N, 2) ``centers`` to ``ellipse``:
    ``dist - radius`` (exact: the sum of an ellipse and a disc is ``{dist <= radius}``)."""
    check(math.isfinite(radius) and radius >= 0.0, "disc radius", radius, "finite and >= 0")
    return ellipse_distance(ellipse, centers) - radius


def distance_lower_bound(
    points: np.ndarray, center: tuple[float, float], semi_axes: tuple[float, float]
) -> np.ndarray:
    """(N,) cheap lower bound [m] of the signed distance (centre distance minus the larger
    semi-axis): skips exact distances that cannot be a minimum."""
    p = np.atleast_2d(np.asarray(points, dtype=float)) - np.asarray(center, dtype=float)
    return np.linalg.norm(p, axis=1) - max(semi_axes)


def rectangle_corners(center: np.ndarray, heading: float, size: tuple[float, float]) -> np.ndarray:
    """(4, 2) corners [m] of a ``size = (length, width)`` [m] rectangle at ``center`` [m] whose
    length lies along ``heading`` [rad], counter-clockwise."""
    hl, hw = 0.5 * size[0], 0.5 * size[1]
    c, s = math.cos(heading), math.sin(heading)
    local = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    return np.asarray(center, dtype=float) + local @ np.array([[c, s], [-s, c]])


def segment_distance(
    ellipse: Ellipse, p0: np.ndarray, p1: np.ndarray, iters: int = 80
) -> float | np.ndarray:
    """``min`` over the segment ``p0 p1`` [m] of the signed distance to ``ellipse`` [m]; (S,)
    for (S, 2) segment ends.

    In closed form where the segment stays outside: with ``nu`` the line's unit normal
    (pointing away from the centre) and ``k = sqrt(a^2 nu_x^2 + b^2 nu_y^2)`` the ellipse's
    support along it, a line that misses the ellipse comes closest, ``nu . p0 - k``, at the
    foot of the support point ``(a^2 nu_x, b^2 nu_y) / k``; the signed distance is convex
    along the line, so off the segment's span the least value is at the end nearer that
    foot, and likewise the end nearer the chord for a line that crosses the ellipse beyond
    the segment. Only a segment that enters the ellipse (an overlap) needs a search: golden
    section on its chord (``iters`` steps shrink it by 1e-17), the chord's ends included.
    """
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    one = p0.ndim == 1
    p0, p1 = np.atleast_2d(p0), np.atleast_2d(p1)
    a, b = ellipse.semi_axes
    c, s = math.cos(ellipse.yaw), math.sin(ellipse.yaw)
    ctr = np.asarray(ellipse.center, dtype=float)
    d0, d1 = p0 - ctr, p1 - ctr
    x0, y0 = c * d0[:, 0] + s * d0[:, 1], -s * d0[:, 0] + c * d0[:, 1]  # the ellipse's frame
    dx = (c * d1[:, 0] + s * d1[:, 1]) - x0
    dy = (-s * d1[:, 0] + c * d1[:, 1]) - y0
    span2 = dx * dx + dy * dy
    span = np.sqrt(span2)
    long = span > 1e-12
    safe_span = np.where(long, span, 1.0)
    nx, ny = -dy / safe_span, dx / safe_span
    level = nx * x0 + ny * y0
    flip = np.where(level < 0.0, -1.0, 1.0)
    nx, ny, level = nx * flip, ny * flip, level * flip  # nu points away from the centre
    k = np.sqrt(a * a * nx * nx + b * b * ny * ny)
    misses = long & (level >= k)
    # where along the segment (0..1) the line comes closest (misses) or its chord lies (not)
    foot = ((a * a * nx / k - x0) * dx + (b * b * ny / k - y0) * dy) / np.where(long, span2, 1.0)
    qa = (dx / a) ** 2 + (dy / b) ** 2
    qb = 2.0 * (x0 * dx / (a * a) + y0 * dy / (b * b))
    qc = (x0 / a) ** 2 + (y0 / b) ** 2 - 1.0
    disc = np.maximum(qb * qb - 4.0 * qa * qc, 0.0)
    root = np.sqrt(disc)
    with np.errstate(divide="ignore", invalid="ignore"):
        w_in = np.where(long, (-qb - root) / (2.0 * np.where(long, qa, 1.0)), 0.0)
        w_out = np.where(long, (-qb + root) / (2.0 * np.where(long, qa, 1.0)), 0.0)
    enters = long & ~misses & (w_out >= 0.0) & (w_in <= 1.0)
    out = np.where(misses & (foot >= 0.0) & (foot <= 1.0), level - k, np.nan)
    # the rest outside: the end nearer the foot (misses) or the chord (crosses beyond)
    near = np.where(misses, foot, 0.5 * (w_in + w_out))
    at_end = np.isnan(out) & ~enters
    if at_end.any():
        ends = np.where((near > 0.5)[:, None] & long[:, None], p1, p0)[at_end]
        out[at_end] = ellipse_distance(ellipse, ends)  # (a point segment: p0's own)
    if enters.any():
        out[enters] = _inside_minimum(
            ellipse,
            p0[enters],
            p1[enters],
            np.maximum(w_in[enters], 0.0),
            np.minimum(w_out[enters], 1.0),
            iters,
        )
    return float(out[0]) if one else out


def _inside_minimum(
    ellipse: Ellipse, p0: np.ndarray, p1: np.ndarray, lo: np.ndarray, hi: np.ndarray, iters: int
) -> np.ndarray:
    """(S,) least signed distance [m] over the parts ``[lo, hi]`` (fractions of each segment)
    inside the ellipse: golden section (the signed distance is convex), both ends kept."""
    span = p1 - p0

    def f(w: np.ndarray) -> np.ndarray:
        return ellipse_distance(ellipse, p0 + w[:, None] * span)

    a, b = lo.copy(), hi.copy()
    x1, x2 = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
    f1, f2 = f(x1), f(x2)
    for _ in range(iters):
        if np.all(b - a < 1e-15):
            break
        left = f1 < f2  # the minimum lies in [a, x2]
        b, a = np.where(left, x2, b), np.where(left, a, x1)
        x1n = np.where(left, b - _GOLDEN * (b - a), x2)
        x2n = np.where(left, x1, a + _GOLDEN * (b - a))
        fresh = f(np.where(left, x1n, x2n))
        f1, f2 = np.where(left, fresh, f2), np.where(left, f1, fresh)
        x1, x2 = x1n, x2n
    return np.minimum(np.minimum(f(lo), f(hi)), f(0.5 * (a + b)))


def rectangle_distance(
    ellipse: Ellipse, center: np.ndarray, heading: float, size: tuple[float, float]
) -> float:
    """Signed distance [m] of a sole rectangle (``size = (length, width)`` [m], length along
    ``heading`` [rad], centred at ``center`` [m]) to ``ellipse``: the least signed distance of
    any of its points (> 0: the Euclidean gap between the two sets; < 0: they overlap, and the
    rectangle reaches that far inside).

    The signed distance is convex, so its minimum over the rectangle is the ellipse's centre
    (``-min(a, b)``) if the rectangle holds it, else on one of the four edges.
    """
    corners = rectangle_corners(center, heading, size)
    q = np.asarray(ellipse.center) - np.asarray(center, dtype=float)
    c, s = math.cos(heading), math.sin(heading)
    if abs(c * q[0] + s * q[1]) <= 0.5 * size[0] and abs(-s * q[0] + c * q[1]) <= 0.5 * size[1]:
        return -min(ellipse.semi_axes)
    return float(segment_distance(ellipse, corners, np.roll(corners, -1, axis=0)).min())


def offset_boundary(ellipse: Ellipse, radius: float, n: int = 96) -> np.ndarray:
    """(n, 2) points [m] on ``{dist = radius}`` (``radius >= 0``): the exact inflated obstacle,
    for drawing. Each boundary point moves out along its normal."""
    check(math.isfinite(radius) and radius >= 0.0, "offset radius", radius, "finite and >= 0")
    psi = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    a, b = ellipse.semi_axes
    ux, uy = np.cos(psi), np.sin(psi)
    k = np.sqrt(a * a * ux * ux + b * b * uy * uy)
    x, y = a * a * ux / k + radius * ux, b * b * uy / k + radius * uy
    c, s = math.cos(ellipse.yaw), math.sin(ellipse.yaw)
    return np.column_stack((c * x - s * y, s * x + c * y)) + np.asarray(ellipse.center)
