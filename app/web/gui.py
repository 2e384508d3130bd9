"""The web app: one :class:`~app.web.tab.Tab` per browser tab over a
:class:`~app.web.live.LiveSession`, the shared 3D scene, and the render thread.

GUI callbacks (run by viser on its thread pool) only build edits and
:meth:`~app.web.live.LiveSession.submit` them; they never touch MuJoCo or the planner. Each tab
gets its own panel when it connects (``server.on_client_connect``): what it draws, selects and
types is its own, while the scene (:class:`~app.web.scene_view.SceneView`) is shared. A render
thread waits for each new :class:`~app.web.frame.Frame`, draws the scene and every tab's panel in
one ``server.atomic()`` block, then flushes. New tabs, and every tab after a scene load, get a
camera that frames the path and the obstacles left of the panel (:mod:`app.web.camera`).

The scene picker offers only :func:`app.web.inputs.scene_catalogue`'s allow-list.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np
import viser

from app.web import edits, intake
from app.web.camera import PANEL_PX, framing_view, scene_box
from app.web.frame import Frame
from app.web.guard import refuse_client_uploads
from app.web.inputs import scene_catalogue
from app.web.live import LiveSession
from app.web.scene_view import SceneView, quat_yaw
from app.web.tab import Tab

log = logging.getLogger("stepsafe.web")


class WebApp:
    """The GUI of one live session on one viser server.

    Args:
        server: the viser server (the caller starts and stops it).
        live: the session; the caller starts and stops its loop.
        user_dir: the folder of user scenes offered by the picker.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        live: LiveSession,
        *,
        user_dir: Path | None = None,
        door: object | None = None,
    ) -> None:
        self.server, self.live = server, live
        self.door = door
        """the :mod:`app.web.intake` throttle of the server's message check (None: unchecked)"""
        self.user_dir = user_dir
        self.catalogue = scene_catalogue(user_dir)
        server.gui.configure_theme(control_width="large", show_share_button=False)
        self.view = SceneView(server, live.biped.model, on_gizmo=self._on_gizmo)
        self.latencies: deque[float] = deque(maxlen=10_000)  # [s] edit -> preview flushed
        self.frames_sent = 0
        self.tabs: dict[object, Tab] = {}
        self._tabs_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._drawn_stamp: float | None = None  # edit stamp of the last frame drawn
        first = live.frame()
        self._scene_key: object = first.scene  # what the camera was last framed for
        self.frame_camera(first)
        server.on_client_connect(self._connect)
        server.on_client_disconnect(lambda client: self.close_tab(client.client_id))

    # --- tabs -----------------------------------------------------------------------------------
    def open_tab(self, key: object, gui: viser.GuiApi, scene, client=None) -> Tab:
        """Build a tab's panel on ``gui`` (``client.gui``; tests may pass ``server.gui``) and
        show it the latest frame."""
        tab = Tab(self, gui, scene, client)
        tab.draw(self.live.frame())
        with self._tabs_lock:
            self.tabs[key] = tab
        return tab

    def close_tab(self, key: object) -> None:
        with self._tabs_lock:
            self.tabs.pop(key, None)

    def _connect(self, client: viser.ClientHandle) -> None:
        try:
            refuse_client_uploads(client)  # no input of this panel asks for a file
            self.open_tab(client.client_id, client.gui, client.scene, client)
            if self.door is not None:  # the tab's own inputs pass the same check
                intake.install_client(client, self.door)
        except Exception:
            log.exception("building a tab's panel failed")

    def rescan(self) -> None:
        """Pick up scenes saved into the user folder since start-up (still only that folder),
        in every tab's picker."""
        self.catalogue = scene_catalogue(self.user_dir)
        labels = tuple(self.catalogue)
        with self._tabs_lock:
            tabs = list(self.tabs.values())
        for tab in tabs:
            current = tab.ui.picker.value
            tab.ui.picker.options = labels
            tab.ui.picker.value = current if current in labels else labels[0]

    # --- the camera -----------------------------------------------------------------------------
    def frame_camera(self, frame: Frame, clients=()) -> None:
        """Frame the scene for new tabs (and their Reset View), and move the camera of
        ``clients`` (the tabs open when a new scene is loaded)."""
        lo, hi = scene_box(frame)
        position, look_at = framing_view(lo, hi)
        self.server.initial_camera.position = position
        self.server.initial_camera.look_at = look_at
        for client in clients:
            cam = client.camera
            try:
                width, height = cam.image_width, cam.image_height
            except AssertionError:  # viser: no camera reported yet (a new tab: initial camera)
                continue
            pose = (position, look_at)
            if width > 0 and height > 0:
                panel = min(0.6, PANEL_PX / width)
                pose = framing_view(lo, hi, aspect=width / height, panel=panel)
            # viser moves look_at along with position: set position first, then look_at.
            cam.position, cam.look_at = pose

    def _scene_loaded(self, frame: Frame) -> bool:
        """Whether ``frame`` shows a newly loaded scene (each load is a new start scene)."""
        if frame.scene is self._scene_key:
            return False
        self._scene_key = frame.scene
        return True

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
            except Exception as exc:  # drawing must never stop the app: a fault, logged once
                self.live.fault("render", exc, frame.version)

    def render(self, frame: Frame) -> None:
        """Draw ``frame`` into the scene and every tab's panel (one atomic block), then flush."""
        with self._tabs_lock:
            tabs = list(self.tabs.items())
        with self.server.atomic():
            self.view.draw(frame)
            for _, tab in tabs:
                tab.draw(frame)
            if self._scene_loaded(frame):
                self.frame_camera(frame, [t.client for _, t in tabs if t.client is not None])
        self.server.flush()
        self.frames_sent += 1
        if frame.edit_stamp != self._drawn_stamp:  # the first frame drawn with this batch
            self._drawn_stamp = frame.edit_stamp
            self.latencies.append(time.perf_counter() - frame.edit_stamp)
