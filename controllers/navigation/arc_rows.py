"""The distance D-CBF rows of eq. 30 on the footstep map itself, not on eq. 26's tangent line.

On the map (eq. 25) the next barrier point is ``q(x) = P + R(phi_0 + g x) o`` for the heading
change ``x`` [rad]: ``P`` the stance foot, ``o`` an offset fixed in the new heading's frame
(the foot, or the centre point beside it; :meth:`EllipseBarrier.next_points`), ``g`` the
map's heading gain. ``q`` runs on an arc of radius ``|o|`` about ``P``, so row ``i``,
``f_i(x) = sd_i(q(x)) - rho_i >= 0`` with ``rho_i = radius_i + (1 - gamma) h_i(p_k)``, is no
longer convex in ``x`` and may forbid more than one interval (an arc can cross a thin wall
twice). What holds instead, and is what this module uses:

- ``sd`` (the signed distance to a convex set) is convex and 1-Lipschitz, ``|q'| = g |o|`` and
  ``|q''| = g^2 |o| = kappa``, so ``f'' >= -kappa``: on a cell ``[a, b]`` of width ``w``,
  ``F = f + kappa (x - a)^2 / 2`` is convex. Its tangents at both ends bound ``f`` from below
  (less ``kappa w^2 / 2``), its chord from above, and ``f'`` lies in
  ``[f'(a) - kappa w, f'(b) + kappa w]``.
- So a cell is *certified* safe (lower bound > 0), forbidden (upper bound < 0), or monotone
  (one root at most, found by safeguarded Newton), else split in two. Cells start as a grid of
  ``_CELLS`` over the box; a row that cannot come within reach of the arc (centre distance
  minus the largest semi-axis minus ``|o|`` above ``rho``) is dropped before any root solve.

The result is every row's forbidden set as open intervals, exact to the root solves' 1e-13 rad
(plus ``_NUDGE`` outward), not sampled: no grid can miss an interval. Only a cell still
undecided after ``_DEPTH`` halvings (a tangency to rounding) is decided by its end values.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.navigation.distance import distance_and_normal
from controllers.navigation.distance_barrier import DistanceBarrier
from controllers.navigation.footstep_map import Footstep, FootstepMap

_NUDGE = 1e-10  # [rad] interval ends move out by this, as in exact.forbidden_intervals
_CELLS = 12  # first cells over the box
_DEPTH = 44  # halvings at most: 0.6 rad / 12 / 2^44 ~ 3e-15 rad
_ROOT_TOL = 1e-13  # [rad] root brackets closed to this
_ROOT_ITERS = 60


class ArcRows:
    """The K distance D-CBF rows ``f_i(x) = sd_i(q(x)) - rho_i >= 0`` of one stance on the
    footstep map (see the module docstring).

    Args:
        barrier: the distance barrier (its radii, shapes and point).
        step: the stance footstep.
        fmap: the footstep map.
        time: the stance's time [s]; the rows use the obstacles' poses at
            ``time + fmap.step_time``.
        rhs: (K,) ``(1 - gamma) h_i(p_k)`` [m].
    """

    def __init__(
        self,
        barrier: DistanceBarrier,
        step: Footstep,
        fmap: FootstepMap,
        time: float,
        rhs: np.ndarray,
    ) -> None:
        self.barrier, self.step, self.fmap = barrier, step, fmap
        self.rhs = np.asarray(rhs, dtype=float)
        self.rho = barrier.radius + self.rhs
        self.later = time + fmap.step_time
        self._centres = np.asarray(barrier.centres(self.later))
        self._axes, self._yaw = barrier.shapes()
        self._p = step.position
        self._arm = float(np.hypot(*(barrier.next_points(step, fmap, np.zeros(1))[0] - self._p)))
        self.gain = fmap.heading_gain
        self.kappa = self.gain * self.gain * self._arm  # |q''| [m/rad^2]

    def __len__(self) -> int:
        return len(self.rho)

    def points(self, x: np.ndarray) -> np.ndarray:
        """(n, 2) barrier points [m] of the next footstep for (n,) heading changes [rad]."""
        return self.barrier.next_points(self.step, self.fmap, np.asarray(x, dtype=float))

    def margins(self, x: float | np.ndarray) -> np.ndarray:
        """(K,) ``f_i(x)`` [m] for one heading change; (G, K) for (G,) of them."""
        xs = np.atleast_1d(np.asarray(x, dtype=float))
        out = self.barrier.values_grid(self.points(xs), self.later) - self.rhs
        return out[0] if np.ndim(x) == 0 else out

    def reach(self) -> np.ndarray:
        """(K,) lower bound [m] of ``f_i`` over every heading (the broad phase): the arc lies
        within ``|o|`` of the stance foot, the ellipse within its larger semi-axis of its
        centre, and ``sd`` is 1-Lipschitz."""
        gap = np.hypot(*(self._centres - self._p).T)
        return gap - self._axes.max(axis=1) - self._arm - self.rho

    def _eval(self, x: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(f, f')`` of rows ``idx`` at heading changes ``x``, (n,) each."""
        q = self.points(x)
        d, n = distance_and_normal(q, self._centres[idx], self._axes[idx], self._yaw[idx])
        r = q - self._p
        slope = self.gain * (n[:, 1] * r[:, 0] - n[:, 0] * r[:, 1])  # n . (g J r)
        return d - self.rho[idx], slope

    def forbidden(self, dphi_max: float) -> tuple[np.ndarray, np.ndarray]:
        """Disjoint open intervals ``(lo, hi)`` [rad], sorted, whose union is where some row
        fails within ``[-dphi_max, dphi_max]``, each end moved out by ``_NUDGE``."""
        cand = np.flatnonzero(self.reach() <= 0.0)
        if not len(cand):
            return np.zeros(0), np.zeros(0)
        grid = np.linspace(-dphi_max, dphi_max, _CELLS + 1)
        xs = np.repeat(grid[None, :], len(cand), axis=0)
        ids = np.repeat(cand[:, None], len(grid), axis=1)
        f, df = (v.reshape(xs.shape) for v in self._eval(xs.ravel(), ids.ravel()))
        cells = _Cells(
            xs[:, :-1].ravel(),
            xs[:, 1:].ravel(),
            f[:, :-1].ravel(),
            f[:, 1:].ravel(),
            df[:, :-1].ravel(),
            df[:, 1:].ravel(),
            ids[:, :-1].ravel(),
        )
        lo: list[np.ndarray] = []
        hi: list[np.ndarray] = []
        for depth in range(_DEPTH + 1):
            safe, bad, root = cells.classify(self.kappa)
            lo.append(cells.a[bad])
            hi.append(cells.b[bad])
            if root.any():
                r_lo, r_hi = self._roots(cells.take(root))
                lo.append(r_lo)
                hi.append(r_hi)
            rest = ~(safe | bad | root)
            if not rest.any():
                break
            cells = cells.take(rest)
            if depth == _DEPTH:  # a tangency to rounding: decided by the end values
                neg = np.minimum(cells.fa, cells.fb) < 0.0
                lo.append(cells.a[neg])
                hi.append(cells.b[neg])
                break
            mid = 0.5 * (cells.a + cells.b)
            fm, dm = self._eval(mid, cells.idx)
            cells = cells.halves(mid, fm, dm)
        return merged(np.concatenate(lo) - _NUDGE, np.concatenate(hi) + _NUDGE)

    def _roots(self, cells: _Cells) -> tuple[np.ndarray, np.ndarray]:
        """The failing part ``(lo, hi)`` of each cell with one root (monotone, the ends'
        signs differ): safeguarded Newton on the bracket, all cells at once."""
        a, b, fa = cells.a.copy(), cells.b.copy(), cells.fa
        left_bad = fa < 0.0  # f < 0 on [a, root)
        span = np.where(fa != cells.fb, fa - cells.fb, 1.0)
        x = np.clip(a + (b - a) * fa / span, a, b)  # the chord's root
        for _ in range(_ROOT_ITERS):
            f, df = self._eval(x, cells.idx)
            same = (f < 0.0) == left_bad  # x on the a side of the root
            a, b = np.where(same, x, a), np.where(same, b, x)
            with np.errstate(divide="ignore", invalid="ignore"):
                newton = x - f / df
            ok = (newton >= a) & (newton <= b)
            step = np.where(ok, newton, 0.5 * (a + b)) - x
            x = x + step
            if np.all((b - a <= _ROOT_TOL) | (np.abs(step) <= _ROOT_TOL) | (f == 0.0)):
                break
        # x: the root to _ROOT_TOL (a Newton step that small, or a bracket that small)
        return np.where(left_bad, cells.a, x), np.where(left_bad, x, cells.b)


class _Cells:
    """Cells ``[a, b]`` of rows ``idx`` with ``f`` and ``f'`` at both ends, (n,) each."""

    __slots__ = ("a", "b", "da", "db", "fa", "fb", "idx")

    def __init__(self, a, b, fa, fb, da, db, idx) -> None:
        self.a, self.b, self.fa, self.fb, self.da, self.db, self.idx = a, b, fa, fb, da, db, idx

    def take(self, mask: np.ndarray) -> _Cells:
        return _Cells(**{k: getattr(self, k)[mask] for k in self.__slots__})

    def halves(self, mid: np.ndarray, fm: np.ndarray, dm: np.ndarray) -> _Cells:
        cat = np.concatenate
        return _Cells(
            cat((self.a, mid)),
            cat((mid, self.b)),
            cat((self.fa, fm)),
            cat((fm, self.fb)),
            cat((self.da, dm)),
            cat((dm, self.db)),
            cat((self.idx, self.idx)),
        )

    def classify(self, kappa: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(safe, bad, root)`` masks: ``f >= 0`` on the whole cell, ``f < 0`` on the whole
        cell, exactly one root inside (monotone, ends of opposite signs)."""
        w = self.b - self.a
        bend = 0.5 * kappa * w * w
        # F = f + kappa (x - a)^2 / 2 is convex: F(b) = fb + bend, F'(b) = db + kappa w
        fb_, db_ = self.fb + bend, self.db + kappa * w
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(db_ > self.da, (fb_ - db_ * w - self.fa) / (self.da - db_), 0.0)
        u = np.clip(np.nan_to_num(u), 0.0, w)
        # the larger of the two tangents, least over the cell: at their crossing or an end
        low = np.minimum(
            np.maximum(self.fa + self.da * u, fb_ + db_ * (u - w)),
            np.minimum(np.maximum(self.fa, fb_ - db_ * w), np.maximum(self.fa + self.da * w, fb_)),
        )
        low = low - bend
        high = np.minimum(np.maximum(self.fa, self.fb + bend), np.maximum(self.fa + bend, self.fb))
        mono = (self.da - kappa * w > 0.0) | (self.db + kappa * w < 0.0)
        pos, neg = (self.fa >= 0.0) & (self.fb >= 0.0), (self.fa < 0.0) & (self.fb < 0.0)
        safe = (low > 0.0) | (mono & pos)
        bad = ~safe & ((high < 0.0) | (mono & neg))
        root = mono & ~safe & ~bad
        return safe, bad, root


def merged(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The union of open intervals ``(lo_j, hi_j)`` as disjoint sorted ones (touching ones
    joined: the cells' shared ends are nudged into overlaps)."""
    if not len(lo):
        return lo, hi
    order = np.argsort(lo, kind="stable")
    lo, hi = lo[order], np.maximum.accumulate(hi[order])
    start = np.concatenate(([True], lo[1:] > hi[:-1]))  # a new run begins past the reach
    end = np.concatenate((start[1:], [True]))
    return lo[start], hi[end]


def feasible_intervals(
    lo: np.ndarray, hi: np.ndarray, dphi_max: float
) -> list[tuple[float, float]]:
    """The closed intervals of ``[-dphi_max, dphi_max]`` outside every open ``(lo_j, hi_j)``
    (sorted by ``lo``), left to right."""
    out, at = [], -dphi_max
    for a, b in zip(lo.tolist(), hi.tolist(), strict=True):
        if a >= at and at <= dphi_max:
            out.append((at, min(a, dphi_max)))
        at = max(at, b)
    if at <= dphi_max:
        out.append((at, dphi_max))
    return [(a, b) for a, b in out if a <= b and math.isfinite(a)]
