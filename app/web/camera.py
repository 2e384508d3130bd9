"""A camera pose that frames the scene (the path and the obstacles) left of the GUI panel.

The viewer is a pinhole camera with vertical field of view ``fov`` [rad] over a viewport of
``aspect`` = width / height; the control panel covers the right ``panel`` fraction of the
viewport. :func:`framing_view` looks at the scene from the -y side, tilted down by
``elevation``, far enough that every corner of the scene's box projects into the part of the
viewport left of the panel, and shifted sideways so the box is centred in that part.
"""

from __future__ import annotations

import math

import numpy as np

from app.web.frame import Frame
from app.web.scene_view import OBSTACLE_HEIGHT

VIEWPORT_ASPECT = 1280 / 800
"""Assumed width / height of a new tab's viewport (a laptop screen)."""
PANEL_PX = 24 * 16 + 16
"""Width of viser's "large" control panel plus its margin [px]."""
FOV = 75.0 * math.pi / 180.0
"""viser's default vertical field of view [rad]."""


def scene_box(frame: Frame, margin: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """(3,) lower and upper corners [m] of what must be seen: the path, the obstacles (ellipse
    bounding boxes at their current centres, up to their drawn height) and the robot's start,
    grown by ``margin`` [m]."""
    pts = [frame.path, frame.xpos[1:2, :2]]
    for o, c in zip(frame.obstacles, frame.centres, strict=True):
        r = max(o.ellipse.semi_axes)
        pts.append(np.array([c - r, c + r]))
    xy = np.vstack([np.asarray(p, dtype=float).reshape(-1, 2) for p in pts])
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    lo, hi = xy.min(axis=0) - margin, xy.max(axis=0) + margin
    return np.array([lo[0], lo[1], 0.0]), np.array([hi[0], hi[1], OBSTACLE_HEIGHT])


def _basis(position: np.ndarray, look_at: np.ndarray) -> tuple[np.ndarray, ...]:
    """Camera axes (right, up, forward) in the world (z up)."""
    f = look_at - position
    f = f / np.linalg.norm(f)
    r = np.cross(f, (0.0, 0.0, 1.0))
    r = r / np.linalg.norm(r)
    return r, np.cross(r, f), f


def project(
    points: np.ndarray, position: np.ndarray, look_at: np.ndarray, *, fov: float, aspect: float
) -> np.ndarray:
    """(N, 2) viewport coordinates in [0, 1] (x right, y down) of (N, 3) world points seen
    by the camera; a point behind the camera gets NaN."""
    r, u, f = _basis(np.asarray(position, float), np.asarray(look_at, float))
    d = np.asarray(points, float) - position
    z = d @ f
    t = math.tan(fov / 2)
    x = (d @ r) / (z * t * aspect)
    y = (d @ u) / (z * t)
    out = np.column_stack((0.5 + 0.5 * x, 0.5 - 0.5 * y))
    out[z <= 1e-9] = np.nan
    return out


def framing_view(
    lo: np.ndarray,
    hi: np.ndarray,
    *,
    fov: float = FOV,
    aspect: float = VIEWPORT_ASPECT,
    panel: float = PANEL_PX / 1280,
    elevation: float = math.radians(50.0),
    fill: float = 0.9,
) -> tuple[np.ndarray, np.ndarray]:
    """(position, look_at) [m] of a camera that sees the box ``lo``..``hi`` (3,) [m] whole in
    the viewport's left ``1 - panel`` part, filling at most ``fill`` of it either way."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    centre = 0.5 * (lo + hi)
    view = np.array([0.0, -math.cos(elevation), math.sin(elevation)])  # from target to camera
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    free = 1.0 - panel  # the viewport's width fraction left of the panel
    # Bisect the distance: the box's projection shrinks as the camera backs away.
    near, far = 0.1, 1e4
    for _ in range(60):
        dist = math.sqrt(near * far)
        position = centre + dist * view
        uv = project(corners, position, centre, fov=fov, aspect=aspect)
        ok = np.all(np.isfinite(uv))
        if ok:
            width = (uv[:, 0].max() - uv[:, 0].min()) / free
            height = uv[:, 1].max() - uv[:, 1].min()
            ok = max(width, height) <= fill and uv[:, 1].min() >= 0.5 * (1 - fill)
            ok = ok and uv[:, 1].max() <= 1 - 0.5 * (1 - fill)
        near, far = (near, dist) if ok else (dist, far)
    dist = far
    position = centre + dist * view
    # Slide camera and target sideways until the box's middle is the middle of the free part;
    # the middle moves left monotonically as the camera slides right: bisect the slide [m].
    r, _, _ = _basis(position, centre)

    def middle(slide: float) -> float:
        uv = project(corners, position + slide * r, centre + slide * r, fov=fov, aspect=aspect)
        return 0.5 * (uv[:, 0].min() + uv[:, 0].max())

    left, right = -dist, dist
    for _ in range(60):
        slide = 0.5 * (left + right)
        left, right = (slide, right) if middle(slide) > 0.5 * free else (left, slide)
    slide = 0.5 * (left + right)
    return position + slide * r, centre + slide * r
