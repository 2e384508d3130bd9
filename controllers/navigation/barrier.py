"""The ellipse D-CBF rows (paper eqs. 29-30), for many obstacles at once.

For an obstacle with shape ``M`` and centre ``x0``, ``B(p) = (p - x0)^T M (p - x0) - 1``
(eq. 29). With the next footstep linearized as ``p_{k+1} = c + g dphi`` (eq. 26),

    B(p_{k+1}) = (g^T M g) dphi^2 + 2 g^T M (c - x0) dphi + (c - x0)^T M (c - x0) - 1,

a convex quadratic in ``dphi``; the exponential D-CBF condition is
``B(p_{k+1}) >= (1 - gamma) B(p_k)``. A moving obstacle gives a time-varying barrier: the left
side uses its centre at the next touchdown ``t + step_time``, the right side its centre now.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np

from controllers.errors import check
from controllers.navigation.clf import centre_affine
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.obstacles import ConstantVelocity, Obstacle, Waypoints
from controllers.navigation.problem import BarrierRows
from controllers.rates import check_gamma

_BLOCK_VALUES = 1 << 14  # barrier values computed at once by values_grid (128 kB: in cache)
_KEEP_TIMES = 8  # obstacle poses kept per barrier (a decision needs at most ~4 times)


class EllipseBarrier:
    """The D-CBF rows of K elliptic obstacles (already inflated), vectorized over K.

    Args:
        obstacles: the K obstacles whose ellipses the footsteps must stay out of.
        gamma: decay rate in (0, 1] of the exponential D-CBF [-].
    """

    def __init__(
        self,
        obstacles: Sequence[Obstacle],
        *,
        gamma: float,
        point: Literal["foot", "centre"] = "foot",
    ) -> None:
        check_gamma(gamma)
        check(point in ("foot", "centre"), "point", point, "'foot' or 'centre'")
        self.point = point
        self.obstacles = tuple(obstacles)
        self.gamma = float(gamma)
        m = np.array([o.ellipse.matrix for o in self.obstacles]).reshape(-1, 2, 2)
        self._m11, self._m12, self._m22 = m[:, 0, 0].copy(), m[:, 0, 1].copy(), m[:, 1, 1].copy()
        self._m12x2 = 2.0 * self._m12
        self._centres0 = np.array([o.ellipse.center for o in self.obstacles]).reshape(-1, 2)
        cv = [i for i, o in enumerate(self.obstacles) if isinstance(o.motion, ConstantVelocity)]
        self._cv = np.array(cv, dtype=int)
        self._cv_velocity = np.array(
            [self.obstacles[i].motion.velocity for i in cv], dtype=float
        ).reshape(-1, 2)
        self._waypoints = [
            i for i, o in enumerate(self.obstacles) if isinstance(o.motion, Waypoints)
        ]
        self._at: dict[float, np.ndarray] = {}  # centres at the last few times asked

    def __len__(self) -> int:
        return len(self.obstacles)

    def centres(self, t: float) -> np.ndarray:
        """(K, 2) obstacle centres at time ``t`` [s] [m] (read-only: shared between calls).

        One decision asks for the same few times (now, next touchdown, the one after) many
        times over, and a waypoint obstacle's pose is a Python search: keep the last few.
        """
        if not len(self._cv) and not self._waypoints:
            return self._centres0
        out = self._at.get(t)
        if out is None:
            if len(self._at) >= _KEEP_TIMES:
                self._at.clear()
            out = self._at[t] = self._centres_at(t)
            out.flags.writeable = False
        return out

    def _centres_at(self, t: float) -> np.ndarray:
        """(K, 2) centres at ``t`` [s] computed afresh [m]."""
        out = self._centres0.copy()
        out[self._cv] += self._cv_velocity * t  # constant velocity: vectorized
        for i in self._waypoints:
            out[i] = self.obstacles[i].center_at(t)
        return out

    def values(self, points: np.ndarray, t: float) -> np.ndarray:
        """(K,) ``B_i(p_i)`` for one (2,) point or (K, 2) points [m] at time ``t`` [s]."""
        q = np.asarray(points, dtype=float) - self.centres(t)
        qx, qy = q[..., 0], q[..., 1]
        return self._m11 * qx * qx + 2.0 * self._m12 * qx * qy + self._m22 * qy * qy - 1.0

    def values_grid(
        self, points: np.ndarray, t: float, *, only: np.ndarray | None = None
    ) -> np.ndarray:
        """(G, K) ``B_i`` of each of (G, 2) points [m] for every obstacle at time ``t`` [s]
        ((G, K') for the K' obstacle indices ``only``; the same floats as those columns).

        The same arithmetic as :meth:`values`, in place, in blocks of rows that stay in the
        CPU cache: the fallbacks evaluate 121 x K of these per candidate (4x faster at K=1000).
        """
        points = np.asarray(points, dtype=float)
        centres, m = self.centres(t), (self._m11, self._m12x2, self._m22)
        if only is not None:
            centres, m = centres[only], tuple(v[only] for v in m)
        out = np.empty((len(points), len(centres)))
        rows = max(1, _BLOCK_VALUES // max(1, len(centres)))
        for i in range(0, len(points), rows):
            block = points[i : i + rows]
            _values_block(block[:, 0], block[:, 1], centres, m, out[i : i + rows])
        return out

    def min_margins(self, points: np.ndarray, t: float, offset: np.ndarray) -> np.ndarray:
        """(M,) ``min_i (B_i(p_m) - offset_mi)`` for (M, 2) points [m] at time ``t`` [s] and
        offsets broadcastable to (M, K): the least margin of each point over the obstacles
        (:meth:`values_grid`'s, reduced)."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        m, k = len(points), len(self)
        offset = np.broadcast_to(np.asarray(offset, dtype=float), (m, k))
        rows = max(1, _BLOCK_VALUES // max(1, k))  # (rows, K) values at a time: in cache
        return np.concatenate(
            [np.zeros(0)]
            + [
                (self.values_grid(points[i : i + rows], t) - offset[i : i + rows]).min(axis=1)
                for i in range(0, m, rows)
            ]
        )

    def next_points(self, step: Footstep, fmap: FootstepMap, dphis: np.ndarray) -> np.ndarray:
        """(G, 2) barrier points of the next footstep on the (nonlinear) footstep map for
        each of (G,) ``dphis`` [rad].

        The foot and the centre point are both the stance foot plus an offset fixed in the
        new heading's frame, so one reference step gives them all.
        """
        ref = fmap.next(step, 0.0)
        c, s = math.cos(ref.heading), math.sin(ref.heading)
        d = self.where(ref, fmap) - step.position
        ox, oy = c * d[0] + s * d[1], -s * d[0] + c * d[1]  # in the heading frame
        phi = ref.heading + fmap.heading_gain * np.asarray(dphis, dtype=float)
        cp, sp = np.cos(phi), np.sin(phi)
        return step.position + np.column_stack((cp * ox - sp * oy, sp * ox + cp * oy))

    def where(self, step: Footstep, fmap: FootstepMap) -> np.ndarray:
        """(2,) the point of a footstep the barrier is evaluated at [m]."""
        return step.position if self.point == "foot" else fmap.centre(step)

    def affine(
        self, step: Footstep, fmap: FootstepMap, dphi0: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """The next barrier point ``c + g dphi`` linearized about ``dphi0`` [rad]: ``(c, g)``,
        (2,) each [m], [m/rad] (eq. 26 at the foot, :func:`centre_affine` at the centre)."""
        if self.point == "foot":
            return fmap.affine(step, dphi0)
        return centre_affine(fmap, step, dphi0)

    def rows(
        self,
        step: Footstep,
        fmap: FootstepMap,
        t: float,
        dphi0: float = 0.0,
        *,
        affine: tuple[np.ndarray, np.ndarray] | None = None,
        now: np.ndarray | None = None,
    ) -> BarrierRows:
        """D-CBF rows at stance ``step`` and time ``t`` [s], footstep linearized about ``dphi0``.

        ``affine`` (:meth:`affine` about ``dphi0``) and ``now`` ((K,) ``B_i`` at the stance's
        barrier point at ``t``) may be passed when the caller has them already.
        """
        c, g = self.affine(step, fmap, dphi0) if affine is None else affine
        q = c - self.centres(t + fmap.step_time)
        qx, qy = q[:, 0], q[:, 1]
        gx, gy = float(g[0]), float(g[1])
        m11, m12, m22 = self._m11, self._m12, self._m22
        alpha = m11 * (gx * gx) + m12 * (2.0 * gx * gy) + m22 * (gy * gy)
        beta = 2.0 * ((m11 * gx + m12 * gy) * qx + (m12 * gx + m22 * gy) * qy)
        delta = m11 * qx * qx + 2.0 * m12 * qx * qy + m22 * qy * qy - 1.0
        if now is None:
            now = self.values(self.where(step, fmap), t)
        return BarrierRows(alpha, beta, delta, (1.0 - self.gamma) * now)


def _values_block(
    px: np.ndarray,
    py: np.ndarray,
    centres: np.ndarray,
    m: tuple[np.ndarray, np.ndarray, np.ndarray],
    out: np.ndarray,
) -> None:
    """``out`` (n, K) <- ``B_i`` at the n points ``(px, py)`` [m] for the (K, 2) centres and
    the shapes ``m = (M11, 2 M12, M22)``, (K,) each [1/m^2]."""
    m11, m12x2, m22 = m
    qx = np.subtract.outer(px, centres[:, 0])
    qy = np.subtract.outer(py, centres[:, 1])
    np.multiply(m11, qx, out=out)
    out *= qx
    cross = m12x2 * qx
    cross *= qy
    out += cross
    np.multiply(m22, qy, out=cross)
    cross *= qy
    out += cross
    out -= 1.0
