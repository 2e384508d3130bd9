"""Desired paths and the path error the D-CLF drives to zero (paper Section IV-D, eq. 27).

Two kinds of path:

* :class:`FunctionPath` is the paper's ``p_y = zeta(p_x)`` (a line or a sinusoid) with the
  vertical error ``e = p_y - zeta(p_x)`` of eq. 27 (:mod:`controllers.navigation.function_path`,
  re-exported here, as :class:`PathPoint` and :class:`PathTracker` from
  :mod:`controllers.navigation.path_point`).
* :class:`PolylinePath` is a path someone drew: a polyline, or a cubic spline through the
  points, open or closed, that may turn back on itself. Its error is the signed cross-track
  distance (positive on the left of the direction of travel), matching the sign of eq. 27
  for a path running along ``+x``.

Both end. ``path.tracker()`` gives a stateful :class:`PathTracker` that follows the progress
along the path (arc length [m]) and only searches a window around it, so a robot near a
U-turn or a loop's crossing keeps its branch; ``tracker.reached_end`` says when it is done.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np

from controllers.errors import check
from controllers.navigation.function_path import (
    FUNCTION_PATH_RANGES,
    FunctionPath,
    FunctionTracker,
)
from controllers.navigation.path_point import PathPoint, PathTracker
from controllers.navigation.polyline import dedupe, spline_vertices

__all__ = [
    "FUNCTION_PATH_RANGES",
    "FunctionPath",
    "FunctionTracker",
    "PathPoint",
    "PathTracker",
    "PolylinePath",
    "PolylineTracker",
]


@dataclass(frozen=True)
class PolylinePath:
    """A drawn path through ``points`` [m]: a polyline, or a cubic spline through the points.

    ``closed=True`` joins the last point back to the first (a loop). Repeated consecutive
    points are dropped (and a last point equal to the first when closed). The spline uses
    chord-length parameters (periodic when closed, natural ends otherwise) and is flattened to
    a fine polyline, which is what the error is measured against.
    """

    points: tuple[tuple[float, float], ...]
    closed: bool = False
    interpolation: Literal["linear", "spline"] = "linear"

    def __post_init__(self) -> None:
        raw = np.asarray(self.points, dtype=float)
        check(raw.ndim == 2 and raw.shape[1] == 2, "PolylinePath.points", self.points, "(N, 2)")
        check(bool(np.all(np.isfinite(raw))), "PolylinePath.points", self.points, "finite")
        check(
            self.interpolation in ("linear", "spline"),
            "PolylinePath.interpolation",
            self.interpolation,
            "'linear' or 'spline'",
        )
        object.__setattr__(self, "points", tuple(map(tuple, raw.tolist())))
        pts = dedupe(raw, self.closed)
        need = 3 if self.closed else 2
        check(
            len(pts) >= need,
            "PolylinePath.points",
            self.points,
            f"must hold at least {need} distinct points",
        )
        _ = self._geometry  # build (and fail) at construction

    @cached_property
    def _geometry(self) -> tuple:
        pts = dedupe(np.asarray(self.points, dtype=float), self.closed)
        if self.interpolation == "spline":
            pts = spline_vertices(pts, self.closed)
        verts = np.vstack((pts, pts[:1])) if self.closed else pts
        start = verts[:-1]
        delta = np.diff(verts, axis=0)
        seg = np.linalg.norm(delta, axis=1)
        s0 = np.concatenate(([0.0], np.cumsum(seg)[:-1]))
        return verts, start, delta, seg, s0, s0[-1] + seg[-1]

    @property
    def vertices(self) -> np.ndarray:
        """(M, 2) vertices of the polyline the error is measured against [m] (closed: repeats
        the first at the end)."""
        return self._geometry[0]

    @property
    def length(self) -> float:
        """Arc length [m] (one lap when closed)."""
        return float(self._geometry[5])

    def point_at(self, s: float | np.ndarray) -> np.ndarray:
        """(..., 2) path point at arc length ``s`` [m] (wrapping when closed, clamped if open)."""
        verts, _, _, _, s0, total = self._geometry
        s = np.asarray(s, dtype=float)
        s = np.mod(s, total) if self.closed else np.clip(s, 0.0, total)
        knots = np.concatenate((s0, [total]))
        return np.stack([np.interp(s, knots, verts[:, 0]), np.interp(s, knots, verts[:, 1])], -1)

    def sample(self, n: int) -> np.ndarray:
        """(n, 2) points evenly spaced in arc length [m], for drawing (closed: first = last)."""
        check(n >= 2, "PolylinePath.sample n", n, "must be >= 2")
        return self.point_at(np.linspace(0.0, self.length, n))

    def tracker(
        self,
        *,
        lookahead: float = 1.0,
        lookbehind: float = 0.25,
        laps: float | None = 1.0,
        start: float | None = 0.0,
    ) -> PolylineTracker:
        """A tracker searching ``[progress - lookbehind, progress + lookahead]`` [m].

        The progress starts at arc length ``start`` [m] (``None``: wherever the first point is
        closest, over the whole path). A closed path ends after ``laps`` laps from where it was
        first located (``None``: never).
        """
        return PolylineTracker(
            self, lookahead=lookahead, lookbehind=lookbehind, laps=laps, start=start
        )

    def project(self, point: np.ndarray, s_lo: float, s_hi: float) -> PathPoint:
        """Closest path point to ``point`` (2,) [m] with arc length in ``[s_lo, s_hi]`` [m].

        For a closed path the window is in unwrapped arc length and must be shorter than a
        lap. The sign of the error at a vertex uses the mean of the two segments' directions.
        """
        _, start, delta, seg, _, total = self._geometry
        m = len(seg)
        base = math.floor(s_lo / total) * total if self.closed else 0.0
        idx, lo_seg, ends = self._laps(base)
        if ends is None:
            hit = (lo_seg + seg[idx] >= s_lo) & (lo_seg <= s_hi)
            first, last = (0, 0) if not hit.any() else (0, len(idx))
        else:  # sorted: the segments with "end >= s_lo and start <= s_hi" are an index range
            first = int(np.searchsorted(ends, s_lo, side="left"))
            last = int(np.searchsorted(lo_seg, s_hi, side="right"))
            hit = slice(first, last)
        if first >= last:  # window beyond an open path's ends: clamp to them
            hit = slice(0, 1) if s_hi < 0.0 else slice(len(idx) - 1, len(idx))
            s_lo, s_hi = -math.inf, math.inf
        idx, lo_seg = idx[hit], lo_seg[hit]
        a, d, length = start[idx], delta[idx], seg[idx]
        t = np.einsum("ij,ij->i", point - a, d) / length**2
        t = np.minimum(np.maximum(t, _clip01((s_lo - lo_seg) / length)), 1.0)
        t = np.minimum(t, _clip01((s_hi - lo_seg) / length))
        q = a + t[:, None] * d
        dist = np.linalg.norm(point - q, axis=1)
        j = int(np.argmin(dist))
        i, tj = int(idx[j]), float(t[j])
        tangent = d[j] / length[j]
        neighbour = i - 1 if tj <= 0.0 else i + 1 if tj >= 1.0 else None
        if neighbour is not None and (self.closed or 0 <= neighbour < m):
            mean = tangent + delta[neighbour % m] / seg[neighbour % m]
            if np.linalg.norm(mean) > 1e-9:  # a full U-turn vertex keeps its own direction
                tangent = mean / np.linalg.norm(mean)
        r = point - q[j]
        side = tangent[0] * r[1] - tangent[1] * r[0]
        if dist[j] > 1e-12:
            sign = 1.0 if side >= 0.0 else -1.0
            grad = sign * r / dist[j]
        else:
            sign, grad = 1.0, np.array([-tangent[1], tangent[0]])
        return PathPoint(
            sign * float(dist[j]),
            grad,
            float(lo_seg[j] + tj * length[j]),
            q[j],
            math.atan2(tangent[1], tangent[0]),
        )

    def _laps(self, base: float) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Segment indices (M',) with their start and end arc lengths [m] (M',), sorted
        (``None`` for the ends in the unlikely case they are not).

        Open: every segment once (``base`` is 0). Closed: every segment on the lap starting
        at unwrapped arc length ``base`` and on the next one. Kept per ``base``: a tracker
        stays on one or two laps.
        """
        cache = self.__dict__.setdefault("_laps_cache", {})
        out = cache.get(base)
        if out is None:
            _, _, _, seg, s0, total = self._geometry
            m = len(seg)
            if self.closed:
                idx = np.concatenate((np.arange(m), np.arange(m)))
                offs = np.concatenate((np.full(m, base), np.full(m, base + total)))
            else:
                idx, offs = np.arange(m), np.zeros(m)
            lo_seg = s0[idx] + offs
            ends = lo_seg + seg[idx]
            # each end is the next start up to rounding, so they are sorted unless a segment
            # is shorter than the rounding: then searchsorted would not give the window
            if not np.all(np.diff(ends) >= 0.0):
                ends = None
            if len(cache) >= 8:
                cache.clear()
            out = cache[base] = (idx, lo_seg, ends)
        return out


def _clip01(x: np.ndarray) -> np.ndarray:
    """``np.clip(x, 0, 1)`` (np.clip's dispatch costs more than this on a few segments)."""
    return np.minimum(np.maximum(x, 0.0), 1.0)


class PolylineTracker:
    """Arc-length progress along a :class:`PolylinePath` (see :meth:`PolylinePath.tracker`).

    Every search covers only a window around the progress (initially ``start``), so the
    closest point never jumps to another branch of a path that turns back or crosses itself.
    A robot starting away from ``start`` drags the window along (``lookahead`` per update).
    """

    def __init__(
        self,
        path: PolylinePath,
        *,
        lookahead: float = 1.0,
        lookbehind: float = 0.25,
        laps: float | None = 1.0,
        start: float | None = 0.0,
    ) -> None:
        check(start is None or math.isfinite(start), "PolylineTracker.start", start, "finite")
        check(lookahead > 0.0, "PolylineTracker.lookahead", lookahead, "must be > 0")
        check(lookbehind >= 0.0, "PolylineTracker.lookbehind", lookbehind, "must be >= 0")
        if path.closed:
            check(
                lookahead + lookbehind < path.length,
                "PolylineTracker.lookahead + lookbehind",
                lookahead + lookbehind,
                f"must be shorter than the loop ({path.length:.3f} m)",
            )
        check(laps is None or laps > 0.0, "PolylineTracker.laps", laps, "must be > 0 or None")
        self.path = path
        self.lookahead = lookahead
        self.lookbehind = lookbehind
        self.laps = laps
        self.initial = start
        self.progress: float | None = None
        self.start: float | None = None

    def _window(self) -> tuple[float, float]:
        centre = self.progress if self.progress is not None else self.initial
        if centre is None:
            return 0.0, self.path.length * (1.0 - 1e-12 if self.path.closed else 1.0)
        return centre - self.lookbehind, centre + self.lookahead

    def locate(self, point: np.ndarray) -> PathPoint:
        return self.path.project(np.asarray(point, dtype=float), *self._window())

    def locate_many(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(error, heading)``, (n,) each [m], [rad]: :meth:`locate`'s at (n, 2) points."""
        found = [self.locate(p) for p in np.asarray(points, dtype=float)]
        return np.array([f.error for f in found]), np.array([f.heading for f in found])

    def update(self, point: np.ndarray) -> PathPoint:
        out = self.locate(point)
        if self.start is None:
            self.start = out.progress
        self.progress = out.progress
        return out

    @property
    def reached_end(self) -> bool:
        if self.progress is None:
            return False
        if not self.path.closed:
            return self.progress >= self.path.length - 1e-9
        if self.laps is None:
            return False
        return self.progress - self.start >= self.laps * self.path.length - 1e-9

    def reset(self) -> None:
        self.progress = None
        self.start = None
