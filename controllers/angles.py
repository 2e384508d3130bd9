"""Angle arithmetic shared by every stepsafe package (headings and yaws in [rad])."""

from __future__ import annotations

import math


def wrap(angle: float) -> float:
    """``angle`` [rad] wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
