"""The live session behind the web app: one thread owns the MuJoCo biped and the planner.

:class:`LiveSession` drives :class:`robot.biped.Biped` tick by tick (``command`` + ``tick``) so
the motion is continuous, and calls the planner (eq. 30) at every touchdown, recording the same
:class:`~app.runs.trace.TraceRow` as ``stepsafe play``. GUI callbacks never touch it: they
:meth:`~LiveSession.submit` an edit (:mod:`app.web.edits`), and the loop thread applies it between
ticks (an obstacle moves at once; planner parameters take effect at the next touchdown, the
decision of the current step being already committed). After every touchdown, and once after
each batch of applied edits, the footstep preview is planned again on the footstep map.

The loop runs in real time times ``speed`` on a wall-clock budget: it ticks until the
simulation catches up with the wall clock or one frame period runs out, then publishes a
:class:`~app.web.frame.Frame` (copies, never live ``MjData`` views) for the renderer. Any
exception in an edit or a tick is caught, logged and reported in the frame; a fall pauses the
run until a reset.
"""

from __future__ import annotations

import logging
import math
import queue
import threading
import time

import numpy as np

from app.runs.session import CollisionMonitor
from app.runs.trace import Trace
from app.scenes.scene import Scene, dump_scene, loads_scene, scene_to_document
from app.web import edits
from app.web.frame import Frame, FrameCache, build_row
from controllers.navigation.footstep_map import Footstep
from controllers.navigation.planner import Decision, NavigationPlanner

log = logging.getLogger("stepsafe.live")

_MAX_LAG = 0.25  # [s] of simulated time the loop may fall behind before it drops time


class LiveSession:
    """A scene walked live by the MuJoCo biped; see the module docstring.

    Args:
        scene: the scene to open.
        preview: footsteps planned ahead for the preview.
        speed: simulated seconds per wall second.
        frame_rate: frames published per wall second while running [Hz].
        playing: start running at once.
    """

    def __init__(
        self,
        scene: Scene,
        *,
        preview: int = 10,
        speed: float = 1.0,
        frame_rate: float = 30.0,
        playing: bool = False,
    ) -> None:
        from robot.biped import Biped

        self.biped = Biped()
        self.preview_n = edits.preview_of(edits.SetPreview(preview))
        self.speed = edits.speed_of(edits.SetSpeed(speed))
        self.frame_rate = frame_rate
        self._edits: queue.SimpleQueue = queue.SimpleQueue()
        self._submit_lock = threading.Lock()
        self._submitted = 0  # edits submitted so far (the last ticket handed out)
        self.edits_done = 0  # edits taken from the queue and applied or refused so far
        self._wake = threading.Event()
        self._lock = threading.RLock()
        self._frame_ready = threading.Condition()
        self._frame: Frame | None = None
        self._frame_version = 0
        self._edit_stamp: float | None = None  # submission time of the last applied batch
        self._preview_stale = False
        self._frame_cache = FrameCache()
        self._messages: list[tuple[int, str, str]] = []  # (id, level, text)
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.ticked_wall = 0.0  # wall time spent ticking [s]
        self.lagging = False  # the loop dropped time to keep up (see _run_budget)
        self._open(scene)
        self.playing = playing
        self._publish()

    # --- the scene ---------------------------------------------------------------------------
    def _open(self, scene: Scene) -> None:
        self.scene = scene
        self.planner = NavigationPlanner(
            scene.planner,
            footstep_map=self.biped.footstep_map,
            path=scene.path,
            obstacles=scene.obstacles,
        )
        self._restart()

    def _restart(self) -> None:
        """Stand at the scene's start; empty trace; obstacles back at their t = 0 poses."""
        sc = self.scene
        self.planner.reset()
        self.tracker = self.planner.path.tracker()
        self.monitor = CollisionMonitor(self.planner.obstacles)
        self.trace = Trace(
            scene=scene_to_document(self.current_scene()),
            model="mujoco",
            obstacle_names=tuple(o.name for o in self.planner.obstacles),
        )
        x, y = self.biped.footstep_map.centre(sc.start)
        first = self.biped.reset(x=float(x), y=float(y), heading=sc.start.heading)
        self.monitor.observe(self.biped.collision_points(), self.biped.time)
        self.fallen = False
        self.reached_end = False
        self.single_step = False
        self.decision: Decision | None = None
        self.preview: tuple[Footstep, ...] = ()
        self._touchdown(first, first.heading, self.biped.time)
        self._anchor()

    def current_scene(self) -> Scene:
        """The scene as edited so far (what the TOML export writes)."""
        return self.scene.with_(
            obstacles=tuple(self.planner.obstacles),
            path=self.planner.path,
            planner=self.planner.config,
        )

    # --- edits ---------------------------------------------------------------------------------
    def submit(self, edit: edits.Edit) -> int:
        """Queue an edit (any thread); the loop applies it before its next tick. Returns its
        ticket: the first frame whose ``edits_done`` reaches it shows the edit's outcome."""
        with self._submit_lock:  # tickets in queue order
            self._submitted += 1
            self._edits.put((edit, time.perf_counter()))
            ticket = self._submitted
        self._wake.set()
        return ticket

    def apply_pending(self) -> int:
        """Apply every queued edit (the loop calls this; tests may too). Returns how many."""
        batch = []
        while True:
            try:
                batch.append(self._edits.get_nowait())
            except queue.Empty:
                break
        if not batch:
            if self._messages != list(self.frame().messages):
                self._publish()  # a message reported from another thread
            return 0
        # A drag sends a move per mouse event: only the latest move of a run counts.
        keep = [
            item
            for item, nxt in zip(batch, [*batch[1:], (None, 0.0)], strict=True)
            if not (
                isinstance(item[0], edits.MoveObstacle)
                and isinstance(nxt[0], edits.MoveObstacle)
                and nxt[0].index == item[0].index
            )
        ]
        with self._lock:
            for edit, _ in keep:
                try:
                    self._apply(edit)
                except edits.EditError as exc:
                    self.report("warning", str(exc))
                except Exception as exc:  # a bug must not kill the session
                    log.exception("edit %r failed", edit)
                    self.report("error", f"{type(exc).__name__}: {exc}")
            if self._preview_stale:  # once for the batch, not once per edit in it
                try:
                    self._refresh_preview()
                except Exception as exc:
                    log.exception("preview failed")
                    self.report("error", f"preview: {type(exc).__name__}: {exc}")
            self._edit_stamp = batch[0][1]  # the oldest edit's: the conservative latency
            self.edits_done += len(batch)
            self._publish()
        return len(batch)

    def _apply(self, edit: edits.Edit) -> None:
        t = self.biped.time
        obstacles = list(self.planner.obstacles)
        if isinstance(edit, edits.MoveObstacle | edits.ShapeObstacle | edits.SetVelocity):
            edits.obstacle_index(obstacles, edit.index)
            new = edits.obstacle_after(obstacles[edit.index], edit, t)
            edits.refuse_if_on_robot(new, t, self.biped.collision_points(), self._next_sole())
            obstacles[edit.index] = new
            self._set_obstacles(obstacles)
        elif isinstance(edit, edits.AddObstacle):
            new = edits.new_obstacle(edit, t, len(obstacles))
            edits.refuse_if_on_robot(new, t, self.biped.collision_points(), self._next_sole())
            self._set_obstacles([*obstacles, new])
        elif isinstance(edit, edits.DeleteObstacle):
            edits.obstacle_index(obstacles, edit.index)
            del obstacles[edit.index]
            self._set_obstacles(obstacles)
        elif isinstance(edit, edits.SetPath):
            self.planner.set_path(edits.path_from_points(edit))
            self.tracker = self.planner.path.tracker()
            self.reached_end = False
            self._preview_stale = True
        elif isinstance(edit, edits.SetParameters):
            # The current step's decision is committed already, so this acts at the next one.
            self.planner.set_config(edits.config_after(self.planner.config, edit))
            self._preview_stale = True
        elif isinstance(edit, edits.Play):
            if self.fallen:
                raise edits.EditError("the robot fell: reset first")
            self.playing, self.single_step = True, False
            self._anchor()
        elif isinstance(edit, edits.Pause):
            self.playing = False
        elif isinstance(edit, edits.SingleStep):
            if self.fallen:
                raise edits.EditError("the robot fell: reset first")
            self.playing, self.single_step = True, True
            self._anchor()
        elif isinstance(edit, edits.Reset):
            self.playing = False
            self._restart()
        elif isinstance(edit, edits.SetSpeed):
            self.speed = edits.speed_of(edit)
            self._anchor()
        elif isinstance(edit, edits.SetPreview):
            self.preview_n = edits.preview_of(edit)
            self._preview_stale = True
        elif isinstance(edit, edits.LoadScene):
            if not isinstance(edit.scene, Scene):
                raise edits.EditError(f"scene {edit.scene!r}: not a scene")
            self.playing = False
            self._open(edit.scene)
        else:
            raise edits.EditError(f"unknown edit {edit!r}")

    def _next_sole(self) -> np.ndarray | None:
        """(4, 2) sole corners [m] of the footstep committed at the last touchdown."""
        if self.decision is None:
            return None
        n = self.decision.next_step
        return edits.sole_corners(n.x, n.y, n.heading)

    def _set_obstacles(self, obstacles: list) -> None:
        self.planner.set_obstacles(obstacles)
        self.monitor.obstacles = self.planner.obstacles
        self.trace.obstacle_names = tuple(o.name for o in self.planner.obstacles)
        self._preview_stale = True

    def report(self, level: str, text: str) -> None:
        """Keep a message for the UI (``level``: info, warning, error)."""
        if level != "info":
            log.warning("%s", text)
        with self._lock:
            mid = self._messages[-1][0] + 1 if self._messages else 1
            self._messages = [*self._messages[-19:], (mid, level, text)]
        self._wake.set()

    # --- stepping ------------------------------------------------------------------------------
    def _touchdown(self, footstep: Footstep, yaw: float, t: float, fallen: bool = False) -> None:
        """Record touchdown k and decide step k+1 (eq. 30) at it; command the biped."""
        decision = None if fallen else self.planner.decide(footstep, t)
        row = build_row(self, footstep, yaw, t, decision, fallen)
        self.trace.append(row)
        self.decision = decision
        self.landing = (footstep, t)
        if fallen:
            self.fallen, self.playing = True, False
            self.report("error", f"the robot fell at t = {t:.2f} s: press Reset")
            self.preview = ()
            return
        assert decision is not None
        # Infeasible steps and fallbacks are counted in the status panel (Status.not_optimal,
        # Status.fallbacks), not reported one message per step.
        self.reached_end = bool(decision.reached_end or self.tracker.reached_end)
        self.trace.reached_end = self.reached_end
        if self.reached_end:
            self.playing = False
            self.report("info", f"reached the end of the path at step {row.step}")
        self.monitor.start_swing()
        self.biped.command(decision.dphi, in_place=decision.stop)
        if self.single_step:
            self.playing = self.single_step = False
        self._refresh_preview()

    def _refresh_preview(self) -> None:
        """The committed next footstep, then the planner rolled out on the footstep map."""
        self._preview_stale = False
        if self.decision is None or self.fallen or self.preview_n == 0:
            self.preview = ()
            return
        nxt = self.decision.next_step
        later = self.landing[1] + self.biped.footstep_map.step_time
        rest = self.planner.preview(nxt, later, self.preview_n - 1) if self.preview_n > 1 else []
        self.preview = (nxt, *rest)

    def tick(self) -> None:
        """One control tick of the biped, collision checks, and the touchdown if one happened."""
        b = self.biped
        td = b.tick()
        self.monitor.observe(b.collision_points(), b.time)
        if td is not None:
            self._touchdown(td.footstep, float(td.yaw), float(td.time))
        elif b.fallen:
            x, y = (float(v) for v in b.collision_points()[-1])  # the pelvis
            last = self.landing[0]
            where = Footstep(x, y, last.heading, "right" if last.side == "left" else "left")
            self._touchdown(where, math.nan, b.time, fallen=True)

    def advance(self, seconds: float) -> None:
        """Simulate ``seconds`` [s] at once (no pacing) while playing; for tests and benches."""
        with self._lock:
            end = self.biped.time + seconds
            while self.playing and self.biped.time < end - 1e-9:
                self.tick()
            self._publish()

    def _anchor(self) -> None:
        self._wall0, self._sim0 = time.perf_counter(), self.biped.time

    def _run_budget(self) -> bool:
        """Tick until the simulation reaches wall time x speed or a frame period runs out.
        Returns whether anything changed (a tick, or the lagging flag)."""
        start, was_lagging, ticks = time.perf_counter(), self.lagging, 0
        deadline = start + 1.0 / self.frame_rate
        target = self._sim0 + (start - self._wall0) * self.speed
        dt = self.biped.gait.config.control_dt
        while self.playing and self.biped.time + 0.5 * dt < target:
            self.tick()
            ticks += 1
            if time.perf_counter() > deadline:
                break
        self.ticked_wall += time.perf_counter() - start
        if self.playing and target - self.biped.time > _MAX_LAG * self.speed:
            self._anchor()  # too slow: drop time rather than run ever further behind
            self.lagging = True
        else:
            self.lagging = False
        return ticks > 0 or self.lagging != was_lagging

    # --- the thread ----------------------------------------------------------------------------
    def start(self) -> None:
        """Run the loop in a background thread (daemon; :meth:`stop` joins it)."""
        if self._thread is not None:
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._loop, name="stepsafe-live", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    def _loop(self) -> None:
        period = 1.0 / self.frame_rate
        next_frame = time.perf_counter()
        while not self._stop.is_set():
            try:
                self.apply_pending()
                with self._lock:
                    # Only ticks change the state here (edits publish their own frame): an
                    # unchanged frame would only be drawn again for nothing.
                    if self.playing and self._run_budget():
                        self._publish()
            except Exception as exc:  # keep the loop (and the app) alive
                log.exception("simulation loop failed")
                with self._lock:
                    self.playing = False
                    self.report("error", f"simulation: {type(exc).__name__}: {exc} (paused)")
                    self._publish()
            # Sleep to the next frame, waking at once for an edit.
            now = time.perf_counter()
            next_frame = max(next_frame + period, now)
            self._wake.wait(next_frame - now if self.playing else 0.5)
            self._wake.clear()

    # --- frames and exports --------------------------------------------------------------------
    def _publish(self) -> None:
        with self._lock:
            self._frame_version += 1
            frame = Frame.capture(
                self,
                self._frame_version,
                self._edit_stamp,
                tuple(self._messages),
                cache=self._frame_cache,
            )
        with self._frame_ready:
            self._frame = frame
            self._frame_ready.notify_all()

    def frame(self) -> Frame:
        """The latest frame."""
        assert self._frame is not None
        return self._frame

    def wait_frame(self, after: int, timeout: float) -> Frame:
        """The first frame newer than version ``after``, or the latest after ``timeout`` [s]."""
        with self._frame_ready:
            self._frame_ready.wait_for(lambda: self._frame.version > after, timeout)
            return self._frame

    def trace_csv(self) -> str:
        with self._lock:
            self.trace.scene = scene_to_document(self.current_scene())
            return self.trace.to_csv()

    def trace_json(self) -> str:
        with self._lock:
            self.trace.scene = scene_to_document(self.current_scene())
            return self.trace.to_json()

    def scene_toml(self) -> str:
        """The edited scene as TOML that ``stepsafe play`` accepts (checked by loading it)."""
        with self._lock:
            scene = self.current_scene()
        text = dump_scene(scene.with_(model="mujoco"))
        try:
            loads_scene(text, source="export")
        except Exception as exc:
            raise edits.EditError(f"cannot export this scene: {exc}") from None
        return text
