"""The vertices of a drawn path (:class:`controllers.navigation.paths.PolylinePath`): repeated
points dropped, and a cubic spline through the points flattened to a fine polyline."""

from __future__ import annotations

import itertools

import numpy as np

_SPLINE_SAMPLES = 24  # vertices per drawn segment when a spline is flattened to a polyline


def dedupe(points: np.ndarray, closed: bool) -> np.ndarray:
    """(N, 2) ``points`` [m] without consecutive repeats (nor a closing repeat when ``closed``)."""
    keep = np.concatenate(([True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-12))
    points = points[keep]
    if closed and len(points) > 1 and np.linalg.norm(points[-1] - points[0]) <= 1e-12:
        points = points[:-1]
    return points


def spline_vertices(points: np.ndarray, closed: bool) -> np.ndarray:
    """Vertices [m] of the cubic spline (natural, or periodic when ``closed``) through (N, 2)
    ``points``, parametrized by chord length, ``_SPLINE_SAMPLES`` per segment."""
    from scipy.interpolate import CubicSpline

    knots = np.vstack((points, points[:1])) if closed else points
    u = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(knots, axis=0), axis=1))))
    spline = CubicSpline(u, knots, bc_type="periodic" if closed else "natural", axis=0)
    fine = np.concatenate(
        [np.linspace(u0, u1, _SPLINE_SAMPLES, endpoint=False) for u0, u1 in itertools.pairwise(u)]
        + [u[-1:]]
    )  # the knots themselves are vertices: the path passes through the drawn points
    out = spline(fine)
    return dedupe(out[:-1] if closed else out, closed)
