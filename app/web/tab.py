"""One browser tab: its own panel (:class:`~app.web.panel.Panel`), drawing, selection and toasts.

Every tab edits the same :class:`~app.web.live.LiveSession`, but what a tab is *doing* is its
own: the path being drawn, the ground-click mode, the selected obstacle, the values typed and not
yet applied. Typed values commit together per form (Enter in a field, or the form's Apply
button); a value that does not parse is refused here, at once, and its field shows the session's
value again; a value the session refuses reverts when the frame showing the edit's outcome
arrives (its ticket, ``Frame.edits_done``). Between commits a field is rewritten only when the
session's value itself changes, so another tab's edit shows and one's own typing is not undone.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
import viser

from app.web import edits
from app.web.bounds import short
from app.web.frame import Frame
from app.web.inputs import format_number, format_points, parse_points, path_spacing, pick_scene
from app.web.panel import Panel, edit_for, field_keys, parse_field
from app.web.status import (
    alert_markdown,
    counter_markdown,
    history_arrays,
    limits_markdown,
    messages_markdown,
    state_markdown,
    status_markdown,
)
from app.web.tab_clicks import GroundClicks
from controllers.errors import StepsafeError


class TabHost(Protocol):
    """What a tab needs of the web app that holds it (:class:`app.web.gui.WebApp`)."""

    live: Any
    """the :class:`~app.web.live.LiveSession` every tab edits"""
    catalogue: dict[str, Callable[[], Any]]
    """the scene picker's allow-list: label -> loader"""

    def rescan(self) -> None:
        """Read the user folder again for the picker."""
        ...


log = logging.getLogger("stepsafe.web")

TOAST_REPEAT = 10.0
"""[s] a toast's text is not shown again in the same tab within this long."""


class Tab(GroundClicks):
    """The panel and per-tab state of one client (its ground clicks: :class:`GroundClicks`).

    Args:
        app: the web app (session, scene view, catalogue).
        gui, scene: where this tab's widgets and sketch go (``client.gui``, ``client.scene``).
        client: the tab's viser client (None in tests: toasts are only recorded then).
    """

    def __init__(self, app: TabHost, gui: viser.GuiApi, scene, client=None) -> None:
        self.app, self.live, self.scene, self.client = app, app.live, scene, client
        self.ui = Panel(gui, tuple(app.catalogue))
        self.sketch = None  # points clicked so far
        self.click_mode = None  # "path", "add" or None
        self.toasts: deque[tuple[str, str]] = deque(maxlen=100)  # (level, text) shown
        self.last_download: tuple[str, bytes] | None = None
        self._lock = threading.RLock()  # draws (render thread) vs callbacks (thread pool)
        self._serial = threading.RLock()  # one callback action at a time in this tab
        self._frame: Frame | None = None  # the frame drawn last
        self._shown: dict[str, str] = {}  # field -> text written from the session
        self._session: dict[str, str] = {}  # field -> the session's value, formatted
        self._resync_at: int | None = None  # ticket of the last edit this tab submitted
        self._drawn_text: dict[str, str] = {}
        self._drawn_history: np.ndarray | None = None
        self._last_status = 0.0
        self._toasted: dict[str, float] = {}
        self._selection = ""  # the obstacle whose values the fields show
        messages = self.live.frame().messages
        self._seen_message = messages[-1][0] if messages else 0  # toast only what comes later
        self._wire()

    # --- wiring ---------------------------------------------------------------------------------
    def _wire(self) -> None:
        ui = self.ui
        for handle, make in (
            (ui.play, edits.Play),
            (ui.pause, edits.Pause),
            (ui.step, edits.SingleStep),
            (ui.reset, edits.Reset),
            (ui.delete_obstacle, lambda: edits.DeleteObstacle(self._selected())),
            (ui.load, self._load_edit),
        ):
            handle.on_click(lambda _e, make=make: self._guarded(lambda: self.submit(make())))
        for name, form in ui.forms.items():
            form.on_submit(lambda _e, name=name: self._guarded(lambda: self.commit(name)))
        for button, name in (
            (ui.apply_run, "run"),
            (ui.apply_planner, "planner"),
            (ui.apply_obstacle, "obstacle"),
            (ui.apply_points, "path"),
        ):
            button.on_click(lambda _e, name=name: self._guarded(lambda: self.commit(name)))
        ui.obstacle.on_update(lambda _e: self._obstacle_selected())
        ui.add_obstacle.on_click(lambda _e: self._guarded(lambda: self.start_click("add")))
        ui.draw_path.on_click(lambda _e: self._guarded(lambda: self.start_click("path")))
        ui.finish_path.on_click(lambda _e: self._guarded(self.finish_path))
        ui.clear_path.on_click(lambda _e: self._guarded(self.clear_sketch))
        ui.rescan.on_click(lambda _e: self.app.rescan())
        live = self.live
        for button, name, make in (
            (ui.csv, "trace.csv", live.trace_csv),
            (ui.json, "trace.json", live.trace_json),
            (ui.toml, "scene.toml", live.scene_toml),
        ):
            button.on_click(lambda e, name=name, make=make: self._download(e, name, make))

    def _load_edit(self) -> edits.Edit:
        """Load the picked scene (only the picker's allow-list: a crafted label is refused)."""
        return edits.LoadScene(pick_scene(self.app.catalogue, self.ui.picker.value))

    def _guarded(self, action: Callable[[], None]) -> None:
        """Run a callback's action, one at a time in this tab (viser runs callbacks on a thread
        pool; clicks share the sketch): a refused value becomes a toast in this tab, a value of
        the wrong kind a warning, anything else a fault of the session (paused, shown once)."""
        try:
            with self._serial:
                action()
        except StepsafeError as exc:  # a bad value, or a scene file that does not load
            self.toast("warning", str(exc))
        except (TypeError, ValueError, OverflowError) as exc:  # a value of the wrong kind
            self.toast("warning", f"expected a valid value ({short(str(exc), 80)})")
        except Exception as exc:
            self.live.fault("GUI callback", exc)

    def submit(self, edit: edits.Edit) -> None:
        """Queue ``edit``; the panel shows the session's values again once it is applied."""
        ticket = self.live.submit(edit)
        with self._lock:
            self._resync_at = ticket

    def toast(self, level: str, text: str) -> None:
        """A notification in this tab, unless the same text was shown here lately."""
        now = time.monotonic()
        if now - self._toasted.get(text, -1e9) < TOAST_REPEAT:
            return
        self._toasted = {t: s for t, s in self._toasted.items() if now - s < TOAST_REPEAT}
        self._toasted[text] = now
        self.toasts.append((level, text))
        if self.client is not None:
            color = "red" if level == "error" else "yellow"
            self.client.add_notification(level, text, auto_close_seconds=6.0, color=color)

    # --- committing typed values ----------------------------------------------------------------
    def commit(self, form: str) -> None:
        """Apply what the fields of ``form`` hold: an edit per changed value. A field that does
        not parse is refused and reverted; the others still apply."""
        if form == "path":
            try:
                points = parse_points(str(self.ui.points.value))
            except edits.EditError:
                with self._lock:  # show the session's path again
                    if self._frame is not None:
                        self._sync_path(self._frame, None, force=True)
                raise
            self.submit(self._path_edit(points))
            return
        values, refused = {}, []
        for key in field_keys(form):
            text = str(self.ui.fields[key].value)
            if text.strip() == self._session.get(key):
                continue  # not edited
            try:
                values[key] = parse_field(key, text)
            except edits.EditError as exc:
                refused.append(str(exc))
                self._revert(key)
        if form == "obstacle":
            self._commit_obstacle(values)
        else:
            for key, value in values.items():
                self.submit(edit_for(key, value, None))
        if refused:
            raise edits.EditError("; ".join(refused))

    def _commit_obstacle(self, values: dict[str, float]) -> None:
        if not values:
            return
        i = self._selected()
        frame = self._frame
        if frame is None or not 0 <= i < len(frame.obstacles):
            raise edits.EditError(f"obstacle {i}: no such obstacle")
        o = frame.obstacles[i]
        if "a" in values or "b" in values:
            a, b = o.ellipse.semi_axes
            self.submit(edits.ShapeObstacle(i, values.get("a", a), values.get("b", b)))
        if "vx" in values or "vy" in values:
            vx, vy = getattr(o.motion, "velocity", (0.0, 0.0))
            self.submit(edits.SetVelocity(i, values.get("vx", vx), values.get("vy", vy)))

    def _revert(self, key: str) -> None:
        """Show the session's value in field ``key`` again."""
        if key in self._session:
            self._write(key, self._session[key])

    def _write(self, key: str, text: str) -> None:
        self._shown[key] = text
        self.ui.fields[key].value = text

    def _path_edit(self, points) -> edits.SetPath:
        return edits.SetPath(
            tuple(points),
            closed=bool(self.ui.closed.value),
            interpolation="spline" if self.ui.spline.value else "linear",
        )

    # --- obstacles ------------------------------------------------------------------------------
    def _selected(self) -> int:
        try:
            return int(str(self.ui.obstacle.value).split(":")[0])
        except ValueError:
            raise edits.EditError("no obstacle selected") from None

    def _obstacle_selected(self) -> None:
        """A new selection shows that obstacle's values (a re-assigned same one changes
        nothing, so typing is not undone by another tab's edit of the obstacle list)."""
        with self._lock:
            if self._frame is not None and self.ui.obstacle.value != self._selection:
                self._selection = self.ui.obstacle.value
                self._sync_obstacle(self._frame, force=True)

    def _obstacle_values(self, frame: Frame) -> dict[str, str]:
        try:
            i = self._selected()
        except edits.EditError:
            return {}
        if not 0 <= i < len(frame.obstacles):
            return {}
        o = frame.obstacles[i]
        a, b = o.ellipse.semi_axes
        vx, vy = getattr(o.motion, "velocity", (0.0, 0.0))
        return {
            k: format_number(float(v))
            for k, v in zip(("a", "b", "vx", "vy"), (a, b, vx, vy), strict=True)
        }

    def _sync_obstacle(self, frame: Frame, force: bool) -> None:
        for key, text in self._obstacle_values(frame).items():
            self._sync_field(key, text, force)

    def _download(self, event, name: str, make: Callable[[], str]) -> None:
        try:
            content = make().encode("utf-8")
        except StepsafeError as exc:
            self.toast("warning", str(exc))
            return
        self.last_download = (name, content)
        if self.client is not None:
            self.client.send_file_download(name, content, save_immediately=True)

    # --- drawing a frame ------------------------------------------------------------------------
    def draw(self, frame: Frame) -> None:
        """Show ``frame`` in this tab's panel (the render thread calls this for every tab)."""
        with self._lock:
            previous, self._frame = self._frame, frame
            force = self._resync_at is not None and frame.edits_done >= self._resync_at
            if force:
                self._resync_at = None
            if previous is None or frame.obstacles != previous.obstacles:
                names = tuple(f"{i}: {o.name}" for i, o in enumerate(frame.obstacles)) or ("-",)
                keep = self.ui.obstacle.value if self.ui.obstacle.value in names else names[0]
                self.ui.obstacle.options = names
                self.ui.obstacle.value = keep
            self._sync_obstacle(frame, force)
            values = dict(frame.config)  # the planner's fields, formatted
            values["speed"] = format_number(frame.status.speed)
            values["preview_n"] = str(frame.status.preview_n)
            for key, text in values.items():
                self._sync_field(key, text, force)
            self._sync_path(frame, previous, force)
            now = time.perf_counter()
            # While running, the status is redrawn at most 10 times a second; a frame that
            # stops the run is always drawn (no later frame would correct it).
            if force or not frame.status.playing or now - self._last_status > 0.1:
                self._last_status = now
                self._draw_status(frame)
            self._draw_messages(frame)

    def _sync_field(self, key: str, text: str, force: bool) -> None:
        """Record the session's value of ``key``; write it into the field if it changed since
        last written (or ``force``: after this tab's commit)."""
        self._session[key] = text
        if force or self._shown.get(key) != text:
            self._write(key, text)

    def _sync_path(self, frame: Frame, previous: Frame | None, force: bool) -> None:
        changed = previous is None or not (
            np.array_equal(frame.path, previous.path)
            and np.array_equal(frame.path_points, previous.path_points)
            and (frame.path_closed, frame.path_spline)
            == (previous.path_closed, previous.path_spline)
        )
        if not (changed or force) or self.sketch is not None:
            return
        # Offer the path as editable points: the drawn ones, or the path every ~0.5 m; and its
        # style (a loaded scene's path sets both boxes, as any new path does).
        pts = frame.path_points
        if not len(pts):
            step = max(1, round(0.5 / max(path_spacing(frame.path), 1e-9)))
            pts = np.vstack((frame.path[::step], frame.path[-1:]))
        self.ui.points.value = format_points(pts)
        self.ui.closed.value = frame.path_closed
        self.ui.spline.value = frame.path_spline

    def _draw_status(self, frame: Frame) -> None:
        self._set_text("state_md", state_markdown(frame.status))
        self._set_text("limits_md", limits_markdown(frame.limits))
        self._set_text("status_md", status_markdown(frame.status))
        self._set_text("alert_md", alert_markdown(frame.status))
        self._set_text("counter_md", counter_markdown(frame.status))
        if frame.history is not self._drawn_history:  # a new array only at a touchdown
            self._drawn_history = frame.history
            data = history_arrays(frame.history)
            if data is not None:
                self.ui.plot.data = data

    def _set_text(self, name: str, text: str) -> None:
        """Assign a markdown handle's content only when it changed (each assignment parses it)."""
        if self._drawn_text.get(name) != text:
            self._drawn_text[name] = text
            getattr(self.ui, name).content = text

    def _draw_messages(self, frame: Frame) -> None:
        self._set_text("messages_md", messages_markdown(frame.messages))
        new = [m for m in frame.messages if m[0] > self._seen_message]
        if not new:
            return
        self._seen_message = new[-1][0]
        for _, level, text in new:
            if level != "info":  # refused edits and errors
                self.toast(level, text)
