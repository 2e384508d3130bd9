"""The distance D-CBF: ``h(p) = dist(p, E) - r`` replaces the paper's eq. 29 on inflated ellipses.

For an obstacle ellipse ``E`` (any yaw) and a footprint disc of radius ``r`` about the barrier
point, ``h(p) = dist(p, E) - r`` (:mod:`controllers.navigation.distance`, signed) is exactly the
signed distance of the disc to ``E``: ``h < 0`` iff the disc overlaps ``E``. Eq. 29 on a
containment ellipse of ``E + disc`` refuses everything between the two (at the tip of a
3.0 x 0.08 m wall, 1.38 m where 0.24 m is the truth).

The D-CBF row is still ``h(p_{k+1}(dphi)) >= (1 - gamma) h(p_k)`` with ``p_{k+1} = c + g dphi``
(eq. 26). ``dist`` is convex (the signed distance to a convex set), so along that line the row
forbids one open interval, like the quadratic rows: :meth:`DistanceRows.forbidden` finds its
ends exactly. With ``rho = r + rhs``, the ends are where the line crosses ``{dist = rho}``:

- ``rho >= 0``: that curve is ``P(psi) = e(psi) + rho u(psi)``, ``e(psi)`` the boundary point with
  outward normal ``u(psi) = (cos psi, sin psi)``. With ``nu`` the line's unit normal,
  ``nu . P(psi)`` has derivative ``(R(psi) + rho) sin(psi_nu - psi)`` (``R`` the radius of
  curvature, > 0): it falls on ``(psi_nu, psi_nu + pi)`` and rises on the other half, so each
  half holds one crossing, found by safeguarded Newton on a bracket.
- ``rho < 0`` (the stance already deep inside): ``{dist < rho}`` is convex and inside the chord
  of ``E``; golden section for the minimum of the convex ``dist`` along the chord, then
  bisection for each crossing (rare).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal, NamedTuple

import numpy as np

from controllers.errors import check
from controllers.navigation.barrier import EllipseBarrier
from controllers.navigation.distance import distance_and_normal, signed_distance
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.obstacles import Obstacle

_NUDGE = 1e-10  # [rad] interval ends move out by this, as in exact.forbidden_intervals
_BLOCK_PAIRS = 1 << 16  # point-obstacle pairs bounded at once by min_margins
_ITERS = 100  # safeguarded Newton / bisection steps at most
_GOLDEN = 0.5 * (math.sqrt(5.0) - 1.0)


class DistanceRows(NamedTuple):
    """The distance D-CBF rows ``dist(c + g dphi, E_i) - radius_i >= rhs_i``, all (K,) but
    ``c``, ``g`` (2,) [m], [m/rad]; ``centres`` (K, 2), ``semi_axes`` (K, 2) [m], ``yaw`` [rad]."""

    c: np.ndarray
    g: np.ndarray
    centres: np.ndarray
    semi_axes: np.ndarray
    yaw: np.ndarray
    radius: np.ndarray
    rhs: np.ndarray

    def margins(self, dphi: float | np.ndarray) -> np.ndarray:
        """(K,) ``h_i(dphi) - rhs_i`` [m] (>= 0 where the row holds); (G, K) for (G,) dphis."""
        x = np.asarray(dphi, dtype=float)
        p = self.c + self.g * x[..., None]
        if x.ndim:
            p = p[:, None, :]
        return signed_distance(p, self.centres, self.semi_axes, self.yaw) - self.radius - self.rhs

    def tangent(self, dphi0: float) -> tuple[np.ndarray, np.ndarray]:
        """``(slope, bound)``, (K,) each: the tangent row ``slope dphi >= bound`` at ``dphi0``
        [rad], an inner approximation (each row's left side is convex in ``dphi``)."""
        p = self.c + self.g * dphi0
        d, n = distance_and_normal(p, self.centres, self.semi_axes, self.yaw)
        slope = n @ self.g
        return slope, slope * dphi0 - (d - self.radius - self.rhs)

    def forbidden(self) -> tuple[np.ndarray, np.ndarray]:
        """Open intervals ``(lo, hi)`` [rad] of ``dphi`` where a row fails, sorted by ``lo``
        (rows failing nowhere dropped; a row failing everywhere gives ``(-inf, inf)``), both
        ends moved out by ``_NUDGE``."""
        rho = self.radius + self.rhs
        lo = np.full(len(rho), np.nan)
        hi = np.full(len(rho), np.nan)
        gn = float(np.hypot(*self.g))
        if gn == 0.0:  # the footstep does not move with dphi: all or nothing
            bad = self.margins(0.0) < 0.0
            lo[bad], hi[bad] = -np.inf, np.inf
        else:
            pos = np.flatnonzero(rho >= 0.0)
            if len(pos):
                lo[pos], hi[pos] = _offset_crossings(self, pos, rho[pos], gn)
            neg = np.flatnonzero(rho < 0.0)
            if len(neg):
                lo[neg], hi[neg] = _inner_crossings(self, neg, rho[neg])
        keep = ~np.isnan(lo)
        lo, hi = lo[keep], hi[keep]
        order = np.argsort(lo, kind="stable")
        return lo[order] - _NUDGE, hi[order] + _NUDGE


def _local_line(rows: DistanceRows, idx: np.ndarray):
    """The line ``c + g x`` in each ellipse's frame: ``(cx, cy, gx, gy)``, (n,) each."""
    yaw = rows.yaw[idx]
    cs, sn = np.cos(yaw), np.sin(yaw)
    d = rows.c - rows.centres[idx]
    gx, gy = rows.g
    return (
        cs * d[:, 0] + sn * d[:, 1],
        -sn * d[:, 0] + cs * d[:, 1],
        cs * gx + sn * gy,
        -sn * gx + cs * gy,
    )


def _offset_crossings(rows: DistanceRows, idx: np.ndarray, rho: np.ndarray, gn: float):
    """``(lo, hi)`` (n,) [rad]: where the line crosses ``{dist = rho}``, ``rho >= 0``; NaN
    where it does not (the row holds everywhere)."""
    cx, cy, gx, gy = _local_line(rows, idx)
    a, b = rows.semi_axes[idx, 0], rows.semi_axes[idx, 1]
    nux, nuy = -gy / gn, gx / gn
    level = nux * cx + nuy * cy  # nu . c
    k_nu = np.sqrt(a * a * nux * nux + b * b * nuy * nuy)  # support of E along nu
    cross = (k_nu + rho > level) & (-k_nu - rho < level)
    out_lo = np.full(len(idx), np.nan)
    out_hi = np.full(len(idx), np.nan)
    j = np.flatnonzero(cross)
    if not len(j):
        return out_lo, out_hi
    psi_nu = np.arctan2(nuy[j], nux[j])
    a2, b2, r, lev = (a[j] ** 2)[None], (b[j] ** 2)[None], rho[j][None], level[j][None]
    nx, ny = nux[j][None], nuy[j][None]
    # row 0: the falling half (psi_nu, psi_nu + pi); row 1: the rising half, negated to fall
    sign = np.array([[1.0], [-1.0]])
    lo = psi_nu[None] + np.array([[0.0], [math.pi]])
    hi = lo + math.pi

    def fall(psi):
        ux, uy = np.cos(psi), np.sin(psi)
        k = np.sqrt(a2 * ux * ux + b2 * uy * uy)
        px, py = a2 * ux / k + r * ux, b2 * uy / k + r * uy
        f = sign * (nx * px + ny * py - lev)
        df = sign * (a2 * b2 / k**3 + r) * np.sin(np.arctan2(ny, nx) - psi)
        return f, df, px, py

    psi = 0.5 * (lo + hi)
    for _ in range(_ITERS):
        f, df, _, _ = fall(psi)
        lo, hi = np.where(f > 0.0, psi, lo), np.where(f > 0.0, hi, psi)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = psi - f / df
        near = np.clip(newton, lo, hi)
        # Newton outside the bracket by rounding only: the root is at that end
        new = np.where(np.abs(newton - near) <= 1e-12, near, 0.5 * (lo + hi))
        # converged: the curve within 1e-12 m of the line, a step under 1e-13 rad, or a
        # bracket under 1e-13 rad
        done = (np.abs(f) <= 1e-12) | (np.abs(new - psi) <= 1e-13) | (hi - lo <= 1e-13)
        psi = new
        if done.all():
            break
    _, _, px, py = fall(psi)
    x = (gx[j] * (px - cx[j]) + gy[j] * (py - cy[j])) / (gn * gn)
    out_lo[j], out_hi[j] = x.min(axis=0), x.max(axis=0)
    return out_lo, out_hi


def _inner_crossings(rows: DistanceRows, idx: np.ndarray, rho: np.ndarray):
    """``(lo, hi)`` (n,) [rad] where ``dist(c + g x) < rho < 0``; NaN where nowhere."""
    cx, cy, gx, gy = _local_line(rows, idx)
    a, b = rows.semi_axes[idx, 0], rows.semi_axes[idx, 1]
    # the chord: (cx + gx x)^2 / a^2 + (cy + gy y)^2 / b^2 = 1
    qa = (gx / a) ** 2 + (gy / b) ** 2
    qb = 2.0 * (cx * gx / a**2 + cy * gy / b**2)
    qc = (cx / a) ** 2 + (cy / b) ** 2 - 1.0
    disc = qb * qb - 4.0 * qa * qc
    ok = disc > 0.0
    root = np.sqrt(np.where(ok, disc, 0.0))
    x0, x1 = (-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa)

    def h(x):
        p = rows.c + rows.g * x[:, None]
        d = signed_distance(p, rows.centres[idx], rows.semi_axes[idx], rows.yaw[idx])
        return d - rho

    lo_, hi_ = x0.copy(), x1.copy()
    for _ in range(_ITERS):  # golden section, both points each time (a rare path)
        m1, m2 = hi_ - _GOLDEN * (hi_ - lo_), lo_ + _GOLDEN * (hi_ - lo_)
        left = h(m1) < h(m2)
        hi_, lo_ = np.where(left, m2, hi_), np.where(left, lo_, m1)
    xmin = 0.5 * (lo_ + hi_)
    hit = ok & (h(xmin) < 0.0)

    def bisect(lo, hi, falling):
        for _ in range(_ITERS):
            mid = 0.5 * (lo + hi)
            neg = h(mid) < 0.0
            if falling:
                lo, hi = np.where(neg, lo, mid), np.where(neg, mid, hi)
            else:
                lo, hi = np.where(neg, mid, lo), np.where(neg, hi, mid)
        return lo if falling else hi

    left_end = bisect(x0.copy(), xmin.copy(), True)
    right_end = bisect(xmin.copy(), x1.copy(), False)
    return np.where(hit, left_end, np.nan), np.where(hit, right_end, np.nan)


class DistanceBarrier(EllipseBarrier):
    """The distance D-CBF of K obstacles (uninflated ellipses, footprint radii ``radius``):
    ``h_i(p) = dist(p, E_i(t)) - radius_i`` [m]; the same interface as :class:`EllipseBarrier`
    (whose centres, barrier points and linearization it shares), so the fallbacks use it as is.

    Args:
        obstacles: the K obstacles as given (not inflated).
        radius: the footprint disc's radius about the barrier point [m], one or (K,).
        gamma: decay rate in (0, 1] [-].
        point: where on a footstep the barrier is evaluated.
    """

    def __init__(
        self,
        obstacles: Sequence[Obstacle],
        *,
        radius: float | Sequence[float],
        gamma: float,
        point: Literal["foot", "centre"] = "foot",
    ) -> None:
        super().__init__(obstacles, gamma=gamma, point=point)
        r = np.broadcast_to(np.asarray(radius, dtype=float), (len(self.obstacles),)).copy()
        check(bool(np.all(np.isfinite(r)) and np.all(r >= 0.0)), "radius", radius, ">= 0")
        self.radius = r
        self._axes = np.array([o.ellipse.semi_axes for o in self.obstacles]).reshape(-1, 2)
        self._yaw = np.array([o.ellipse.yaw for o in self.obstacles], dtype=float)

    def shapes(self) -> tuple[np.ndarray, np.ndarray]:
        """``(semi_axes (K, 2) [m], yaw (K,) [rad])`` of the obstacles (read-only)."""
        return self._axes, self._yaw

    def values(self, points: np.ndarray, t: float) -> np.ndarray:
        """(K,) ``h_i(p_i)`` [m] for one (2,) point or (K, 2) points [m] at time ``t`` [s]."""
        d = signed_distance(points, self.centres(t), self._axes, self._yaw)
        return d - self.radius

    def values_grid(
        self, points: np.ndarray, t: float, *, only: np.ndarray | None = None
    ) -> np.ndarray:
        """(G, K) ``h_i`` [m] of each of (G, 2) points for every obstacle at ``t`` [s] ((G, K')
        for the obstacle indices ``only``)."""
        points = np.asarray(points, dtype=float).reshape(-1, 1, 2)
        centres, axes, yaw, r = self.centres(t), self._axes, self._yaw, self.radius
        if only is not None:
            centres, axes, yaw, r = centres[only], axes[only], yaw[only], r[only]
        return signed_distance(points, centres[None], axes[None], yaw[None]) - r

    def min_margins(self, points: np.ndarray, t: float, offset: np.ndarray) -> np.ndarray:
        """(M,) ``min_i (h_i(p_m) - offset_mi)`` [m] for (M, 2) points [m] at time ``t`` [s],
        offsets broadcastable to (M, K), with a broad phase: the signed distance lies within
        ``[|p - c| - max(a, b), |p - c| - min(a, b)]``, so an obstacle whose lower bound at a
        point exceeds the least upper bound there cannot be that point's minimum and its exact
        distance (a root solve) is skipped. The minimum is exact: the same floats as
        :meth:`values_grid` reduced."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        centres = self.centres(t)
        m, k = len(points), len(centres)
        if not k:
            return np.full(m, np.inf)
        offset = np.broadcast_to(np.asarray(offset, dtype=float), (m, k))
        rows = max(1, _BLOCK_PAIRS // k)
        if m > rows:  # in blocks of point-obstacle pairs that stay in the cache
            return np.concatenate(
                [
                    self.min_margins(points[i : i + rows], t, offset[i : i + rows])
                    for i in range(0, m, rows)
                ]
            )
        gap = np.hypot(
            np.subtract.outer(points[:, 0], centres[:, 0]),
            np.subtract.outer(points[:, 1], centres[:, 1]),
        )
        base = gap - self.radius - offset
        high = (base - self._axes.min(axis=1)).min(axis=1)
        need = np.flatnonzero((base - self._axes.max(axis=1) <= high[:, None]).ravel())
        row, col = np.divmod(need, k)
        d = signed_distance(points[row], centres[col], self._axes[col], self._yaw[col])
        out = np.full(m, np.inf)
        np.minimum.at(out, row, d - self.radius[col] - offset[row, col])
        return out

    def rows(
        self,
        step: Footstep,
        fmap: FootstepMap,
        t: float,
        dphi0: float = 0.0,
        *,
        affine: tuple[np.ndarray, np.ndarray] | None = None,
        now: np.ndarray | None = None,
    ) -> DistanceRows:
        """The rows at stance ``step``, time ``t`` [s], footstep linearized about ``dphi0``."""
        c, g = self.affine(step, fmap, dphi0) if affine is None else affine
        if now is None:
            now = self.values(self.where(step, fmap), t)
        return DistanceRows(
            np.asarray(c, dtype=float),
            np.asarray(g, dtype=float),
            np.asarray(self.centres(t + fmap.step_time)),
            self._axes,
            self._yaw,
            self.radius,
            (1.0 - self.gamma) * np.asarray(now),
        )
