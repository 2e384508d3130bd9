"""Signed distance from points to an ellipse, for the collision monitor (positive outside,
negative inside [m]). The one implementation is :mod:`controllers.navigation.distance`; this
keeps the monitor's (N,) call shape."""

from __future__ import annotations

import numpy as np

from controllers.navigation.distance import distance_lower_bound, signed_distance

__all__ = ["distance_lower_bound", "ellipse_signed_distance"]


def ellipse_signed_distance(
    points: np.ndarray, center: tuple[float, float], semi_axes: tuple[float, float], yaw: float
) -> np.ndarray:
    """(N,) signed distance [m] from ``points`` (N, 2) [m] to the ellipse boundary
    (:func:`controllers.navigation.distance.signed_distance`)."""
    return signed_distance(np.atleast_2d(np.asarray(points, dtype=float)), center, semi_axes, yaw)
