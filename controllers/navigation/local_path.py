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
        return self.project_xy(points[:, 0], points[:, 1], near, window)

    def project_xy(
        self, x: np.ndarray, y: np.ndarray, near: np.ndarray | None = None, window: int = 3
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`project` of the points ``(x, y)`` ((M,) each) [m]."""
        table, seg_s, seg_ds, seg_h = self._segments()
        nseg = len(seg_s)
        if near is None:
            seg = np.broadcast_to(np.arange(nseg), (len(x), nseg))
        else:
            s = self.s
            spacing = (s[-1] - s[0]) / nseg
            j0 = np.floor((np.asarray(near) - s[0]) / spacing).astype(int)
            seg = np.clip(j0[:, None] + np.arange(-window, window + 1)[None, :], 0, nseg - 1)
        ax, ay, sdx, sdy, seg2 = table  # per segment (S,) each
        dx, dy = sdx[seg], sdy[seg]  # (M, W) each
        rx = x[:, None] - ax[seg]
        ry = y[:, None] - ay[seg]
        t = np.clip((rx * dx + ry * dy) / seg2[seg], 0.0, 1.0)
        ex, ey = rx - t * dx, ry - t * dy
        dist2 = ex * ex + ey * ey
        flat = np.arange(len(x)) * seg.shape[1] + np.argmin(dist2, axis=1)  # the closest
        j = seg.ravel()[flat]
        progress = seg_s[j] + t.ravel()[flat] * seg_ds[j]
        cross = sdx[j] * ey.ravel()[flat] - sdy[j] * ex.ravel()[flat]
        error = np.copysign(np.sqrt(dist2.ravel()[flat]), cross)
        return progress, error, seg_h[j]

    def _segments(self) -> tuple:
        """Per segment: (5, S) its start ``(x, y)``, direction ``(dx, dy)`` and squared length
        (floored); (S,) its start arc length, arc length span and heading [rad]; computed once
        (the path is fixed for a decision and projected at every step of the search)."""
        out = self.__dict__.get("_seg")
        if out is None:
            verts, s = self.vertices, self.s
            a = verts[:-1]
            d = verts[1:] - a
            seg2 = np.maximum(d[:, 0] ** 2 + d[:, 1] ** 2, 1e-18)
            out = (
                np.array((a[:, 0], a[:, 1], d[:, 0], d[:, 1], seg2)),
                s[:-1],
                s[1:] - s[:-1],
                np.arctan2(d[:, 1], d[:, 0]),
            )
            object.__setattr__(self, "_seg", out)
        return out


def _points(path: FunctionPath | PolylinePath, s: np.ndarray) -> np.ndarray:
    """(n, 2) path points at arc lengths ``s`` (n,) [m] within the path."""
    if isinstance(path, PolylinePath):
        return np.asarray(path.point_at(s), dtype=float).reshape(-1, 2)
    xs, ss = path.arc_table
    x = np.interp(s, ss, xs)
    return np.column_stack((x, path.zeta(x)))
