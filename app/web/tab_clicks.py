"""A tab's clicks on the ground: drawing a path point by point, or placing a new obstacle.

:class:`GroundClicks` is the part of :class:`app.web.tab.Tab` that arms the tab's scene for
clicks (only the tab that clicked gets them), turns a click ray into a ground point, keeps the
path being drawn (its sketch, shown in this tab only) and submits the finished path or the
new obstacle as an edit.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from app.web import edits
from app.web.bounds import MAX_POINTS
from app.web.inputs import format_points


class GroundClicks:
    """Ground-click state and actions of a tab (mixed into :class:`app.web.tab.Tab`, which
    provides ``ui``, ``scene``, ``submit`` and ``_guarded``)."""

    sketch: list[tuple[float, float]] | None
    """the path points clicked so far (None: not drawing)"""
    click_mode: str | None
    """what the next ground click does: ``"path"``, ``"add"`` or None"""
    ui: Any
    scene: Any
    submit: Callable[[edits.Edit], None]
    _guarded: Callable[[Callable[[], None]], None]
    _path_edit: Callable[[Any], edits.SetPath]

    def start_click(self, mode: str) -> None:
        """Arm this tab's next ground clicks: a path point each (``path``) or one new obstacle
        (``add``)."""
        self.scene.remove_click_callback(self._on_ground_click)
        self.click_mode = mode
        if mode == "path":
            self.sketch = []
            self._draw_sketch()
        self.scene.on_click()(self._on_ground_click)

    def _on_ground_click(self, event) -> None:
        self._guarded(lambda: self.ground_click(event.ray_origin, event.ray_direction))

    def ground_click(self, origin, direction) -> None:
        """A click ray (world frame) in this tab's mode: a path point or a new obstacle."""
        o, d = np.asarray(origin, dtype=float), np.asarray(direction, dtype=float)
        if d[2] >= -1e-9:
            raise edits.EditError("click the ground (the ray misses it)")
        x, y, _ = o - d * (o[2] / d[2])
        if self.click_mode == "add":
            self.click_mode = None
            self.scene.remove_click_callback(self._on_ground_click)
            self.submit(edits.AddObstacle(float(x), float(y)))
        elif self.click_mode == "path" and self.sketch is not None:
            if len(self.sketch) >= MAX_POINTS:
                raise edits.EditError(f"path: at most {MAX_POINTS} points: press Finish drawing")
            self.sketch.append((float(x), float(y)))
            self._draw_sketch()
            self.ui.points.value = format_points(np.array(self.sketch))

    def finish_path(self) -> None:
        self.scene.remove_click_callback(self._on_ground_click)
        self.click_mode = None
        points = tuple(self.sketch or ())
        self.clear_sketch()
        self.submit(self._path_edit(points))

    def clear_sketch(self) -> None:
        self.sketch = [] if self.click_mode == "path" else None
        self._draw_sketch()

    def _draw_sketch(self) -> None:
        """The path being drawn, in this tab's scene only."""
        pts = np.array(self.sketch or [], dtype=float).reshape(-1, 2)
        p3 = np.column_stack((pts, np.full(len(pts), 0.02)))
        self.scene.add_point_cloud(
            "/sketch/points", p3, colors=(250, 200, 0), point_size=0.08, visible=bool(len(pts))
        )
        if len(pts) >= 2:
            self.scene.add_line_segments(
                "/sketch/line", np.stack((p3[:-1], p3[1:]), axis=1), colors=(250, 200, 0)
            )
        else:
            self.scene.remove_by_name("/sketch/line")
