"""The web app: viser GUI panels over a :class:`~app.web.live.LiveSession`, and the render thread.

GUI callbacks (run by viser on its thread pool) only build edits and
:meth:`~app.web.live.LiveSession.submit` them; they never touch MuJoCo or the planner. A render
thread waits for each new :class:`~app.web.frame.Frame` and draws it in one
``server.atomic()`` block (:class:`~app.web.scene_view.SceneView`), then flushes. Every tab sees
the same session, and every tab may edit it.

The scene picker offers only :func:`app.web.inputs.scene_catalogue`'s allow-list.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path

import numpy as np
import viser

from app.web import edits
from app.web.frame import Frame
from app.web.inputs import format_points, parse_points, path_spacing, scene_catalogue
from app.web.live import LiveSession
from app.web.scene_view import SceneView, quat_yaw
from controllers.errors import StepsafeError

log = logging.getLogger("stepsafe.web")


class WebApp:
    """The GUI of one live session on one viser server.

    Args:
        server: the viser server (the caller starts and stops it).
        live: the session; the caller starts and stops its loop.
        user_dir: the folder of user scenes offered by the picker.
    """

    def __init__(
        self, server: viser.ViserServer, live: LiveSession, *, user_dir: Path | None = None
    ) -> None:
        self.server, self.live = server, live
        self.user_dir = user_dir
        self.catalogue = scene_catalogue(user_dir)
        self.view = SceneView(server, live.biped.model, on_gizmo=self._on_gizmo)
        self._sync = threading.local()
        self._sketch: list[tuple[float, float]] | None = None
        self._click_mode: str | None = None
        self.latencies: deque[float] = deque(maxlen=10_000)  # [s] edit -> preview flushed
        self.frames_sent = 0
        self.last_download: tuple[str, bytes] | None = None
        self._seen_message = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_obstacles: tuple = ()
        self._last_config: dict = {}
        self._last_status = 0.0
        self._last_path: bytes = b""
        self._last_speed: float | None = None
        self._drawn_stamp: float | None = None  # edit stamp of the last frame drawn
        self._drawn_text: dict[str, str] = {}  # markdown handle name -> content sent
        self._drawn_history: np.ndarray | None = None
        self._build_gui()

    # --- GUI ------------------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        gui.configure_theme(control_width="large", show_share_button=False)
        gui.add_markdown("**stepsafe**: D-CBF footstep planning, MuJoCo biped")
        self.status_md = gui.add_markdown("")
        self.alert_md = gui.add_markdown("")
        self.plot = gui.add_uplot(
            data=(np.zeros(2), np.zeros(2), np.zeros(2)),
            series=(
                viser.uplot.Series(label="step"),
                viser.uplot.Series(label="min B", stroke="orange", scale="B"),
                viser.uplot.Series(label="V [m^2]", stroke="steelblue", scale="V"),
            ),
            scales={"x": {"time": False}, "B": {"auto": True}, "V": {"auto": True}},
            axes=({}, {"scale": "B"}, {"scale": "V", "side": 1}),
            title="barrier and V, last steps",
            aspect=2.0,
        )
        with gui.add_folder("Run"):
            self.play = self._button("Play", edits.Play)
            self.pause = self._button("Pause", edits.Pause)
            self.step = self._button("Step", edits.SingleStep)
            self.reset = self._button("Reset", edits.Reset)
            self.speed = gui.add_slider("Speed", 0.1, edits.MAX_SPEED, 0.1, self.live.speed)
            self._on(self.speed, lambda: edits.SetSpeed(float(self.speed.value)))
            self.preview_n = gui.add_slider(
                "Preview steps", 0, edits.MAX_PREVIEW, 1, self.live.preview_n
            )
            self._on(self.preview_n, lambda: edits.SetPreview(int(self.preview_n.value)))
        with gui.add_folder("Planner (next step)"):
            cfg = self.live.planner.config
            self.gamma = gui.add_slider("gamma", 0.01, 1.0, 0.01, cfg.gamma)
            self.c3 = gui.add_slider("c3", 0.0, 1.0, 0.01, cfg.c3)
            self.p = gui.add_number("p", cfg.p, min=1e-3, step=1.0)
            turn = self.live.biped.limits.max_turn  # the walker takes no larger turn
            self.dphi_max = gui.add_slider("dphi_max [rad]", 0.02, turn, 0.01, cfg.dphi_max)
            for name in ("gamma", "c3", "p", "dphi_max"):
                h = getattr(self, name)
                self._on(h, lambda name=name, h=h: edits.SetParameters(**{name: float(h.value)}))
        with gui.add_folder("Obstacles"):
            self.obstacle = gui.add_dropdown("Obstacle", ("-",))
            self.obstacle.on_update(lambda _: self._sync_obstacle_panel(force=True))
            self.axis_a = gui.add_number("a [m]", 0.3, step=0.05)
            self.axis_b = gui.add_number("b [m]", 0.3, step=0.05)
            self.vel = gui.add_vector2("velocity [m/s]", (0.0, 0.0), step=0.01)
            self._on(self.axis_a, self._shape_edit)
            self._on(self.axis_b, self._shape_edit)
            self._on(self.vel, self._velocity_edit)
            self.add_obstacle = gui.add_button("Add (click ground)")
            self.add_obstacle.on_click(lambda _: self._start_click("add"))
            self.delete_obstacle = gui.add_button("Delete selected")
            self._on(self.delete_obstacle, lambda: edits.DeleteObstacle(self._selected()))
        with gui.add_folder("Path"):
            self.draw_path = gui.add_button("Draw (click points)")
            self.draw_path.on_click(lambda _: self._start_click("path"))
            self.finish_path = gui.add_button("Finish drawing")
            self.finish_path.on_click(lambda _: self._finish_path())
            self.clear_path = gui.add_button("Clear drawing")
            self.clear_path.on_click(lambda _: self._clear_sketch())
            self.points = gui.add_text("Points x, y; ...", "")
            self.spline = gui.add_checkbox("Spline", False)
            self.closed = gui.add_checkbox("Closed", False)
            self.apply_points = gui.add_button("Apply points")
            self._on(self.apply_points, self._points_edit)
        with gui.add_folder("Scene and export"):
            labels = tuple(self.catalogue)
            self.picker = gui.add_dropdown("Scene", labels, initial_value=labels[0])
            self.load = gui.add_button("Load scene")
            self._on(self.load, lambda: edits.LoadScene(self.catalogue[self.picker.value]()))
            self.rescan = gui.add_button("Rescan user folder")
            self.rescan.on_click(lambda _: self._rescan())
            self.csv = gui.add_button("Download trace CSV")
            self.csv.on_click(lambda ev: self._download(ev, "trace.csv", self.live.trace_csv))
            self.json = gui.add_button("Download trace JSON")
            self.json.on_click(lambda ev: self._download(ev, "trace.json", self.live.trace_json))
            self.toml = gui.add_button("Download scene TOML")
            self.toml.on_click(lambda ev: self._download(ev, "scene.toml", self.live.scene_toml))
        self.messages_md = gui.add_markdown("")

    def _button(self, label: str, make: Callable[[], edits.Edit]) -> viser.GuiButtonHandle:
        h = self.server.gui.add_button(label)
        self._on(h, make)
        return h

    def _rescan(self) -> None:
        """Pick up scenes saved into the user folder since start-up (still only that folder)."""
        self.catalogue = scene_catalogue(self.user_dir)
        labels = tuple(self.catalogue)
        current = self.picker.value
        self.picker.options = labels
        self.picker.value = current if current in labels else labels[0]

    def _on(self, handle, make: Callable[[], edits.Edit]) -> None:
        """Submit ``make()`` when ``handle`` changes, unless the change is our own sync;
        a bad value is refused with a message (the session goes on)."""

        def callback(_event) -> None:
            if getattr(self._sync, "on", False):
                return
            try:
                self.live.submit(make())
            except StepsafeError as exc:  # a bad value, or a scene file that does not load
                self.live.report("warning", str(exc))
            except Exception as exc:
                log.exception("GUI callback failed")
                self.live.report("error", f"{type(exc).__name__}: {exc}")

        if isinstance(handle, viser.GuiButtonHandle):
            handle.on_click(callback)
        else:
            handle.on_update(callback)

    def _selected(self) -> int:
        try:
            return int(str(self.obstacle.value).split(":")[0])
        except ValueError:
            raise edits.EditError("no obstacle selected") from None

    def _shape_edit(self) -> edits.Edit:
        return edits.ShapeObstacle(
            self._selected(), float(self.axis_a.value), float(self.axis_b.value)
        )

    def _velocity_edit(self) -> edits.Edit:
        vx, vy = (float(v) for v in self.vel.value)
        return edits.SetVelocity(self._selected(), vx, vy)

    def _points_edit(self) -> edits.Edit:
        return edits.SetPath(
            parse_points(str(self.points.value)),
            closed=bool(self.closed.value),
            interpolation="spline" if self.spline.value else "linear",
        )

    def _on_gizmo(self, index: int, event: viser.TransformControlsEvent) -> None:
        """An obstacle gizmo moved: planar translation and yaw, at once."""
        g = event.target
        if event.phase == "start":
            self.view.dragging.add(index)
        x, y = float(g.position[0]), float(g.position[1])
        self.live.submit(edits.MoveObstacle(index, x, y, quat_yaw(np.asarray(g.wxyz))))
        # Redraw from the session's pose next frame: the move once applied, or the old pose
        # if the edit is refused (the gizmo snaps back).
        self.view.invalidate(index)
        if event.phase == "end":
            self.view.dragging.discard(index)

    # --- clicks on the ground -----------------------------------------------------------------
    def _start_click(self, mode: str) -> None:
        self.server.scene.remove_click_callback()
        self._click_mode = mode
        if mode == "path":
            self._sketch = []
            self.view.draw_sketch([])
        self.server.scene.on_click()(self._on_ground_click)

    def ground_click(self, origin, direction) -> None:
        """A click ray (world frame) in the current mode: a path point or a new obstacle."""
        o, d = np.asarray(origin, dtype=float), np.asarray(direction, dtype=float)
        if d[2] >= -1e-9:
            self.live.report("warning", "click the ground (the ray misses it)")
            return
        x, y, _ = o - d * (o[2] / d[2])
        if self._click_mode == "add":
            self._click_mode = None
            self.server.scene.remove_click_callback()
            self.live.submit(edits.AddObstacle(float(x), float(y)))
        elif self._click_mode == "path" and self._sketch is not None:
            self._sketch.append((float(x), float(y)))
            self.view.draw_sketch(self._sketch)
            self.points.value = format_points(np.array(self._sketch))

    def _on_ground_click(self, event) -> None:
        self.ground_click(event.ray_origin, event.ray_direction)

    def _finish_path(self) -> None:
        self.server.scene.remove_click_callback()
        self._click_mode = None
        points = tuple(self._sketch or ())
        self._clear_sketch()
        self.live.submit(
            edits.SetPath(
                points,
                closed=bool(self.closed.value),
                interpolation="spline" if self.spline.value else "linear",
            )
        )

    def _clear_sketch(self) -> None:
        self._sketch = [] if self._click_mode == "path" else None
        self.view.draw_sketch([])

    def _download(self, event, name: str, make: Callable[[], str]) -> None:
        try:
            content = make().encode("utf-8")
        except StepsafeError as exc:
            self.live.report("warning", str(exc))
            return
        self.last_download = (name, content)
        target = event.client if event.client is not None else self.server
        target.send_file_download(name, content, save_immediately=True)

    # --- rendering ------------------------------------------------------------------------------
    def start(self) -> None:
        self._stop.clear()
        self._thread = threading.Thread(
            target=self._render_loop, name="stepsafe-render", daemon=True
        )
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    def _render_loop(self) -> None:
        last = 0
        while not self._stop.is_set():
            frame = self.live.wait_frame(last, timeout=0.2)
            if frame.version == last:
                continue
            last = frame.version
            try:
                self.render(frame)
            except Exception as exc:  # drawing must never stop the app
                log.exception("render failed")
                self.live.report("error", f"render: {type(exc).__name__}: {exc}")

    def render(self, frame: Frame) -> None:
        """Draw ``frame`` (one atomic block), then flush."""
        with self.server.atomic():
            self.view.draw(frame)
            self._draw_gui(frame)
        self.server.flush()
        self.frames_sent += 1
        if frame.edit_stamp != self._drawn_stamp:  # the first frame drawn with this batch
            self._drawn_stamp = frame.edit_stamp
            self.latencies.append(time.perf_counter() - frame.edit_stamp)

    def _draw_gui(self, frame: Frame) -> None:
        self._sync.on = True
        try:
            if frame.obstacles != self._last_obstacles:
                self._last_obstacles = frame.obstacles
                names = tuple(f"{i}: {o.name}" for i, o in enumerate(frame.obstacles)) or ("-",)
                keep = self.obstacle.value if self.obstacle.value in names else names[0]
                self.obstacle.options = names
                self.obstacle.value = keep
                self._sync_obstacle_panel(force=True)
            key = frame.path.tobytes()
            if key != self._last_path and self._sketch is None:
                # Offer the path as editable points: the drawn ones, or the path every ~0.5 m.
                self._last_path = key
                pts = frame.path_points
                if not len(pts):
                    step = max(1, round(0.5 / max(path_spacing(frame.path), 1e-9)))
                    pts = np.vstack((frame.path[::step], frame.path[-1:]))
                self.points.value = format_points(pts)
            if frame.config != self._last_config:
                self._last_config = frame.config
                for k, v in frame.config.items():
                    getattr(self, k).value = v
            if frame.status.speed != self._last_speed:
                self._last_speed = self.speed.value = frame.status.speed
            now = time.perf_counter()
            if now - self._last_status > 0.1 or frame.edit_stamp != self._drawn_stamp:
                self._last_status = now
                self._draw_status(frame)
            self._draw_messages(frame)
        finally:
            self._sync.on = False

    def _sync_obstacle_panel(self, force: bool = False) -> None:
        try:
            i = self._selected()
        except edits.EditError:
            return
        obstacles = self._last_obstacles
        if not 0 <= i < len(obstacles):
            return
        o = obstacles[i]
        was = getattr(self._sync, "on", False)
        self._sync.on = True
        try:
            self.axis_a.value, self.axis_b.value = o.ellipse.semi_axes
            v = getattr(o.motion, "velocity", (0.0, 0.0))
            self.vel.value = tuple(float(c) for c in v)
        finally:
            self._sync.on = was

    def _draw_status(self, frame: Frame) -> None:
        from app.web.status import alert_markdown, history_arrays, status_markdown

        self._set_text("status_md", status_markdown(frame.status))
        self._set_text("alert_md", alert_markdown(frame.status))
        if frame.history is not self._drawn_history:  # a new array only at a touchdown
            self._drawn_history = frame.history
            data = history_arrays(frame.history)
            if data is not None:
                self.plot.data = data

    def _set_text(self, name: str, text: str) -> None:
        """Assign a markdown handle's content only when it changed (each assignment parses it)."""
        if self._drawn_text.get(name) != text:
            self._drawn_text[name] = text
            getattr(self, name).content = text

    def _draw_messages(self, frame: Frame) -> None:
        new = [m for m in frame.messages if m[0] > self._seen_message]
        if not new:
            return
        self._seen_message = new[-1][0]
        if any(level != "info" for _, level, _ in new):
            # A refused edit leaves the widget showing the refused value: show the state again.
            self._last_obstacles, self._last_config, self._last_speed = (), {}, None
        from app.web.status import messages_markdown

        self.messages_md.content = messages_markdown(frame.messages)
        for _, level, text in new:
            if level == "info":
                continue
            color = "red" if level == "error" else "yellow"
            for client in self.server.get_clients().values():
                client.add_notification(level, text, auto_close_seconds=5.0, color=color)
