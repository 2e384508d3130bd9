"""Signed distance from points to an ellipse: how far a foot is from an (uninflated) obstacle.

Positive outside, negative inside, in metres. The barrier value (eq. 29) says *whether* a point
is inside; this says *by how much*, which is what a reader of a trace wants to see.
"""

from __future__ import annotations

import numpy as np


def ellipse_signed_distance(
    points: np.ndarray, center: tuple[float, float], semi_axes: tuple[float, float], yaw: float
) -> np.ndarray:
    """(N,) signed distance [m] from ``points`` (N, 2) [m] to the ellipse boundary.

    The closest boundary point of ``q`` (in the ellipse frame, first quadrant by symmetry) is
    ``x_i = a_i^2 q_i / (t + a_i^2)`` with ``t`` the root of
    ``F(t) = sum_i (a_i q_i / (t + a_i^2))^2 - 1``, which decreases on ``t > -min a_i^2``;
    ``t > 0`` outside and ``t < 0`` inside. We bracket the root and bisect (robust, 64 halvings
    reach double precision).
    """
    p = np.atleast_2d(np.asarray(points, dtype=float)) - np.asarray(center, dtype=float)
    c, s = np.cos(yaw), np.sin(yaw)
    # Rotate into the ellipse frame; a tiny offset keeps points on an axis off the degenerate
    # branch of F (the distance moves by about a nanometre).
    q = np.abs(np.stack([c * p[:, 0] + s * p[:, 1], -s * p[:, 0] + c * p[:, 1]], axis=1)) + 1e-9
    a2 = np.asarray(semi_axes, dtype=float) ** 2
    a = np.sqrt(a2)
    lo = np.full(len(q), -a2.min())
    hi = np.maximum(a.max() * np.linalg.norm(q, axis=1), 0.0)
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        f = ((a * q / (mid[:, None] + a2)) ** 2).sum(axis=1) - 1.0
        outside_root = f > 0.0
        lo = np.where(outside_root, mid, lo)
        hi = np.where(outside_root, hi, mid)
    t = 0.5 * (lo + hi)
    x = a2 * q / (t[:, None] + a2)
    dist = np.linalg.norm(q - x, axis=1)
    inside = ((q / a) ** 2).sum(axis=1) < 1.0
    return np.where(inside, -dist, dist)


def distance_lower_bound(
    points: np.ndarray, center: tuple[float, float], semi_axes: tuple[float, float]
) -> np.ndarray:
    """(N,) cheap lower bound [m] on :func:`ellipse_signed_distance` (centre distance minus
    the larger semi-axis), used to skip exact distances that cannot be the minimum."""
    p = np.atleast_2d(np.asarray(points, dtype=float)) - np.asarray(center, dtype=float)
    return np.linalg.norm(p, axis=1) - max(semi_axes)
