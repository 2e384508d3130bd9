"""A local polyline of the path around the current progress, for measuring many candidate
points at once (the receding-horizon planner's progress and cross-track terms).

Sampled once per decision over ``[progress - behind, progress + ahead]`` (arc length [m]); an
open path's ends are continued along their tangents, so that walking past the end still
counts as progress (the tracker then reports the end reached). :meth:`LocalPath.project`
projects (M, 2) points on it at once: arc length, signed cross-track error (left positive, as
:class:`~controllers.navigation.paths.PathPoint`) and the path's heading there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.navigation.paths import FunctionPath, PolylinePath


@dataclass(frozen=True)
class LocalPath:
    """Vertices (S + 1, 2) [m] at arc lengths ``s`` (S + 1,) [m] (unwrapped, increasing)."""

    vertices: np.ndarray
    s: np.ndarray

    @staticmethod
    def around(
        path: FunctionPath | PolylinePath,
        progress: float,
        *,
        behind: float,
        ahead: float,
        spacing: float = 0.05,
    ) -> LocalPath:
        """The path over ``[progress - behind, progress + ahead]`` [m], ``spacing`` [m] apart."""
        n = max(2, math.ceil((behind + ahead) / spacing) + 1)
        s = np.linspace(progress - behind, progress + ahead, n)
        total = path.length
        closed = isinstance(path, PolylinePath) and path.closed
        inside = s if closed else np.clip(s, 0.0, total)
        pts = _points(path, inside)
        if not closed:  # continue the ends along their tangents
            for end, sign in ((0.0, -1.0), (total, 1.0)):
                beyond = (s - end) * sign > 0.0
                if beyond.any():
                    a = _points(path, np.array([end, end - sign * min(0.05, total)]))
                    t = (a[0] - a[1]) / max(np.linalg.norm(a[0] - a[1]), 1e-12)
                    pts[beyond] = a[0] + np.abs(s[beyond] - end)[:, None] * t
        return LocalPath(pts, s)

    def point_at(self, s: np.ndarray) -> np.ndarray:
        """(n, 2) local path points at arc lengths ``s`` (n,) [m] (clamped to the window)."""
        s = np.asarray(s, dtype=float)
        return np.column_stack(
            (np.interp(s, self.s, self.vertices[:, 0]), np.interp(s, self.s, self.vertices[:, 1]))
        )

    def project(
        self, points: np.ndarray, near: np.ndarray | None = None, window: int = 3
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(progress, error, heading)``, each (M,), of (M, 2) points [m]: the arc length of
        the closest local path point [m], the signed distance to it [m] (left positive) and
        the path's direction there [rad].

        ``near`` (M,) [m]: search only the ``2 window + 1`` segments about that arc length
        (a footstep's parent's progress: a step moves the centre less than ``window``
        segments), else every segment.
        """
        verts, s = self.vertices, self.s
        nseg = len(verts) - 1
        if near is None:
            seg = np.broadcast_to(np.arange(nseg), (len(points), nseg))
        else:
            spacing = (s[-1] - s[0]) / nseg
            j0 = np.floor((np.asarray(near) - s[0]) / spacing).astype(int)
            seg = np.clip(j0[:, None] + np.arange(-window, window + 1)[None, :], 0, nseg - 1)
        a = verts[seg]  # (M, W, 2)
        d = verts[seg + 1] - a
        seg2 = np.maximum(d[..., 0] ** 2 + d[..., 1] ** 2, 1e-18)
        rx = points[:, 0, None] - a[..., 0]
        ry = points[:, 1, None] - a[..., 1]
        t = np.clip((rx * d[..., 0] + ry * d[..., 1]) / seg2, 0.0, 1.0)
        ex, ey = rx - t * d[..., 0], ry - t * d[..., 1]
        dist2 = ex * ex + ey * ey
        k = np.argmin(dist2, axis=1)
        rows = np.arange(len(points))
        j = seg[rows, k]
        tj = t[rows, k]
        progress = s[j] + tj * (s[j + 1] - s[j])
        dx, dy = d[rows, k, 0], d[rows, k, 1]
        cross = dx * ey[rows, k] - dy * ex[rows, k]
        error = np.copysign(np.sqrt(dist2[rows, k]), cross)
        heading = np.arctan2(dy, dx)
        return progress, error, heading


def _points(path: FunctionPath | PolylinePath, s: np.ndarray) -> np.ndarray:
    """(n, 2) path points at arc lengths ``s`` (n,) [m] within the path."""
    if isinstance(path, PolylinePath):
        return np.asarray(path.point_at(s), dtype=float).reshape(-1, 2)
    xs, ss = path.arc_table
    x = np.interp(s, ss, xs)
    return np.column_stack((x, path.zeta(x)))
