"""The live loop behind the web app: one thread owns the run, GUI callbacks only queue edits.

:class:`LiveSession` adds to a :class:`~app.web.live_run.LiveRun` (an open-ended
:class:`~app.runs.session.Session` on the MuJoCo biped, ticked one control tick at a time so the
motion is continuous, recording the same :class:`~app.runs.trace.TraceRow` as ``stepsafe play``)
only the edit queue, the pacing, the frames and the messages. GUI callbacks never touch the run:
they :meth:`~LiveSession.submit` an edit (:mod:`app.web.edits`), and the loop thread applies it
between ticks (an obstacle moves at once; planner parameters take effect at the next
touchdown, the decision of the current step being already committed). After each batch of
applied edits the footstep preview is planned again, once.

The loop runs in real time times ``speed`` on a wall-clock budget: it ticks until the
simulation catches up with the wall clock or one frame period runs out, then publishes a
:class:`~app.web.frame.Frame` derived from a :class:`~app.web.frame.Snapshot` of copies (never
live ``MjData`` views) for the renderer. A fall pauses the run until a reset. Any unexpected
exception (a tick, the planner, an edit, the preview, a frame, the renderer) is a fault
(:mod:`app.web.supervisor`): the run pauses where it was, the error is logged and shown once,
and only Reset (to the last scene published without error) or Load go on.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import replace
from typing import TYPE_CHECKING

from app.runs.trace import Trace
from app.scenes.scene import Scene, dump_scene, loads_scene, scene_to_document
from app.web import edits
from app.web.frame import Frame, FrameCache, Snapshot
from app.web.live_run import LiveRun
from app.web.supervisor import RECOVER_HINT, Supervisor
from controllers.errors import StepsafeError
from controllers.navigation.planner import Decision, NavigationPlanner

if TYPE_CHECKING:  # mujoco is imported only when the run makes its biped
    from robot.biped import Biped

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
        self._frame_cache = FrameCache()
        self._messages: list[tuple[int, str, str]] = []  # (id, level, text)
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.supervisor = Supervisor()
        """the fault state (:mod:`app.web.supervisor`)"""
        self._recovered_version = 0  # the last frame published before the last recovery
        self.ticked_wall = 0.0  # wall time spent ticking [s]
        self.lagging = False  # the loop dropped time to keep up (see _run_budget)
        self.run = LiveRun(scene, preview=preview, speed=speed, report=self.report)
        """the run (only the loop thread, holding the lock, may touch it)"""
        self.run.playing = playing
        self._good_scene = scene  # the last scene published without error (Reset's target)
        self._publish()

    # --- read-only views of the run (GUI set-up, benches, tests) ------------------------------
    @property
    def biped(self) -> Biped:
        """The :class:`robot.biped.Biped` (its ``model`` for the mirror; ``time`` [s])."""
        return self.run.biped

    @property
    def planner(self) -> NavigationPlanner:
        return self.run.session.planner

    @property
    def trace(self) -> Trace:
        return self.run.session.trace

    @property
    def decision(self) -> Decision | None:
        return self.run.session.decision

    @property
    def scene(self) -> Scene:
        """The scene last opened (before edits)."""
        return self.run.scene

    @property
    def playing(self) -> bool:
        return self.run.playing

    @property
    def fallen(self) -> bool:
        return self.run.fallen

    @property
    def reached_end(self) -> bool:
        return self.run.session.reached_end

    @property
    def speed(self) -> float:
        return self.run.speed

    @property
    def preview_n(self) -> int:
        return self.run.preview_n

    def current_scene(self) -> Scene:
        """The scene as edited so far (what the TOML export writes)."""
        return self.run.session.current_scene()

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
        """Apply every queued edit (the loop calls this; tests may too). Returns how many.

        An edit that raises anything but :class:`~app.web.edits.EditError` is a fault
        (:meth:`fault`): the rest of the batch is refused until Reset or Load."""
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
                self._apply_one(edit)
            if self.run.preview_stale and self.supervisor.fault is None:
                try:  # once for the batch, not once per edit in it
                    self.run.refresh_preview()
                except Exception as exc:
                    self.fault("preview", exc)
            self._edit_stamp = batch[0][1]  # the oldest edit's: the conservative latency
            self.edits_done += len(batch)
            self._publish()
        return len(batch)

    def _apply_one(self, edit: edits.Edit) -> None:
        recovers = isinstance(edit, edits.Reset | edits.LoadScene)
        if self.supervisor.fault is not None and not (recovers or isinstance(edit, edits.Pause)):
            self.report("warning", f"stopped on an error: {RECOVER_HINT} first")
            return
        try:
            if not callable(getattr(edit, "apply", None)):
                raise edits.EditError(f"unknown edit {edit!r}")
            if recovers and self.supervisor.fault is not None:
                # Back to the last scene drawn without error, not to the edits that failed.
                if isinstance(edit, edits.Reset):
                    self.run.restart(self._good_scene)
                else:
                    edit.apply(self.run)
                self.supervisor.clear()
                self._recovered_version = self._frame_version  # later frames are new
            else:
                edit.apply(self.run)
        except StepsafeError as exc:  # a refused value (EditError, or a constructor's check)
            self.report("warning", str(exc))
        except Exception as exc:  # a bug must not kill the session
            self.fault(f"edit {type(edit).__name__}", exc)

    def fault(self, where: str, exc: BaseException, version: int | None = None) -> None:
        """An unexpected exception ``where`` (tick, edit, preview, render, ...): pause, keep the
        last good state, tell the user once (:class:`~app.web.supervisor.Supervisor`). Safe
        from any thread; never raises. ``version``: the frame it happened with (the renderer's);
        a frame from before the last recovery is no new fault."""
        with self._lock:
            if version is not None and version <= self._recovered_version:
                log.debug("%s with frame %d, from before the recovery: ignored", where, version)
                return
            text = self.supervisor.record(where, exc)
            self.run.pause()
            if text is not None:
                self._keep_message("error", f"{text} (paused: {RECOVER_HINT})")
            self._publish()

    def report(self, level: str, text: str) -> None:
        """Keep a message for the UI (``level``: info, warning, error)."""
        if level != "info":
            log.warning("%s", text)
        self._keep_message(level, text)

    def _keep_message(self, level: str, text: str) -> None:
        with self._lock:
            mid = self._messages[-1][0] + 1 if self._messages else 1
            self._messages = [*self._messages[-19:], (mid, level, text)]
        self._wake.set()

    # --- pacing --------------------------------------------------------------------------------
    def advance(self, seconds: float) -> None:
        """Simulate ``seconds`` [s] at once (no pacing) while playing; for tests and benches."""
        with self._lock:
            b = self.run.biped
            end = b.time + seconds
            while self.run.playing and b.time < end - 1e-9:
                self.run.tick()
            self._publish()

    def _run_budget(self) -> bool:
        """Tick until the simulation reaches wall time x speed or a frame period runs out.
        Returns whether anything changed (a tick, or the lagging flag)."""
        run, b = self.run, self.run.biped
        start, was_lagging, ticks = time.perf_counter(), self.lagging, 0
        deadline = start + 1.0 / self.frame_rate
        wall0, sim0 = run.anchor
        target = sim0 + (start - wall0) * run.speed
        dt = b.gait.config.control_dt
        while run.playing and b.time + 0.5 * dt < target:
            run.tick()
            ticks += 1
            if time.perf_counter() > deadline:
                break
        self.ticked_wall += time.perf_counter() - start
        if run.playing and target - b.time > _MAX_LAG * run.speed:
            run.reanchor()  # too slow: drop time rather than run ever further behind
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
                self.fault("simulation", exc)
            # Sleep to the next frame, waking at once for an edit.
            now = time.perf_counter()
            next_frame = max(next_frame + period, now)
            self._wake.wait(next_frame - now if self.playing else 0.5)
            self._wake.clear()

    # --- frames and exports --------------------------------------------------------------------
    def snapshot(self) -> Snapshot:
        """Copies of the run's state now."""
        with self._lock:
            return self.run.snapshot(lagging=self.lagging, edits_done=self.edits_done)

    def _publish(self) -> None:
        """Publish a frame of the run now; if that fails, the last good frame again with the
        fault and the messages (a fault, once)."""
        with self._lock:
            self._frame_version += 1
            fault = self.supervisor.fault
            try:
                frame = Frame.capture(
                    self.snapshot(),
                    self._frame_version,
                    self._edit_stamp,
                    tuple(self._messages),
                    cache=self._frame_cache,
                )
                if fault is None:
                    self._good_scene = self.run.session.current_scene()
            except Exception as exc:
                if self._frame is None:
                    raise  # nothing good to show yet: the scene cannot be opened
                if self.supervisor.record("frame", exc) is not None:
                    self.run.pause()
                    text = f"{self.supervisor.fault} (paused: {RECOVER_HINT})"
                    self._keep_message("error", text)
                frame = replace(
                    self._frame,
                    version=self._frame_version,
                    messages=tuple(self._messages),
                    status=replace(self._frame.status, playing=False),
                )
                fault = self.supervisor.fault
            if fault is not None:
                frame = replace(frame, status=replace(frame.status, playing=False, fault=fault))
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
