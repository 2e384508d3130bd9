"""The live session's supervisor: an unexpected exception stops the run once, not the app.

Whatever raises where it should not (a tick, the planner called in it, an edit, the preview, a
frame's capture, the renderer, a GUI callback) is handed to :meth:`Supervisor.fault`. The first
fault of an episode is logged with its traceback and becomes the session's :attr:`fault` text
(shown in the status panel and as one message); later faults of the same episode are only
counted, so a renderer that fails on every frame logs once, not hundreds of times. The session
pauses and keeps the last good state; only Reset (back to the last scene that was drawn without
error) and Load end the episode (:meth:`Supervisor.clear`).
"""

from __future__ import annotations

import logging
import threading

log = logging.getLogger("stepsafe.live")

RECOVER_HINT = "press Reset or Load"


class Supervisor:
    """Fault state of one live session (thread-safe).

    Attributes:
        fault: what stopped the session (``"where: Type: message"``), or None while healthy.
        repeats: faults seen since the episode's first (counted, not logged).
        episodes: fault episodes so far (for tests and benches).
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.fault: str | None = None
        self.repeats = 0
        self.episodes = 0

    def fault_text(self, where: str, exc: BaseException) -> str:
        text = f"{type(exc).__name__}: {exc}"
        if len(text) > 300:  # a message may quote a huge value
            text = text[:297] + "..."
        return f"{where}: {text}"

    def record(self, where: str, exc: BaseException) -> str | None:
        """Note a fault; returns the text to show if it opens an episode, else None (it is
        then counted only)."""
        with self._lock:
            if self.fault is not None:
                self.repeats += 1
                log.debug("%s (again, %d since the first)", where, self.repeats)
                return None
            self.fault = self.fault_text(where, exc)
            self.repeats = 0
            self.episodes += 1
        log.error("%s: the session is paused (%s)", self.fault, RECOVER_HINT, exc_info=exc)
        return self.fault

    def clear(self) -> None:
        """End the episode (Reset or Load succeeded)."""
        with self._lock:
            self.fault = None
            self.repeats = 0
