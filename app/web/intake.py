"""The door of the web app's websocket: client messages of the wrong shape never reach viser.

viser 1.1 (pinned) casts a GUI value with the input's own type (``float(x)``, ``tuple(x)``) and
stores whatever that gives; a value it cannot cast raises in its handler task (an asyncio
traceback in the log), and one it can (a 10^6-element list for a vector, a 40 MB string) is
stored and broadcast to every tab. So :func:`install` vets each incoming message before viser
dispatches it:

- ``GuiUpdateMessage``: only ``value`` may change, and it must have the input's kind: a boolean
  for a checkbox or button, a finite number within the input's ``min``/``max`` for a slider or a
  number, a tuple of as many finite numbers for a vector, a string of at most
  :data:`app.web.bounds.MAX_TEXT` characters for a text, one of the options for a dropdown;
- ``TransformControlsUpdateMessage``: 4 and 3 finite numbers (``wxyz``, ``position``);
- ``ScenePointerMessage``: a ray of 3 and 3 finite numbers, at most a few screen points.

A refused message changes nothing; it is reported (at most once a second, so a flooding client
cannot flood every tab with toasts) as ``field = value: expected ...``. Uploads and share
requests are refused by :mod:`app.web.guard`; the edits themselves pass :mod:`app.web.bounds`.
"""

from __future__ import annotations

import logging
import math
import threading
import time
import warnings
from collections.abc import Callable
from typing import Any

from app.web.bounds import MAX_TEXT, short

log = logging.getLogger("stepsafe.web")


def _shown(value: object) -> str:
    return short(value, 40)


def _number(v: object) -> bool:
    if isinstance(v, bool) or not isinstance(v, int | float):
        return False
    try:
        return math.isfinite(float(v))
    except OverflowError:
        return False


def _numbers(v: object, n: int) -> bool:
    return isinstance(v, list | tuple) and len(v) == n and all(_number(x) for x in v)


def _in(v: float, lo: object, hi: object) -> bool:
    return (lo is None or v >= lo) and (hi is None or v <= hi)


def gui_value_problem(handle: Any, updates: object) -> str | None:
    """What is wrong with a ``GuiUpdateMessage``'s ``updates`` for GUI input ``handle``
    (``"label = value: expected ..."``), or None."""
    label = getattr(handle, "label", "input")
    if not isinstance(updates, dict) or set(updates) != {"value"}:
        return f"{label}: only its value may be set (got {_shown(updates)})"
    new, cur = updates["value"], handle.value
    shown = f"{label} = {_shown(new)}"
    lo, hi = getattr(handle, "min", None), getattr(handle, "max", None)
    if isinstance(cur, bool):
        return None if isinstance(new, bool) else f"{shown}: expected true or false"
    if isinstance(cur, int | float):
        if not _number(new):
            return f"{shown}: expected a finite number"
        if not _in(float(new), lo, hi):
            return f"{shown}: expected a number in [{lo}, {hi}]"
        return None
    if isinstance(cur, str):
        options = getattr(handle, "options", None)
        if not isinstance(new, str):
            return f"{shown}: expected a string"
        if options is not None and new not in options:
            return f"{shown}: expected one of the listed options"
        if len(new) > MAX_TEXT:
            return f"{label} = <text of {len(new)} characters>: expected at most {MAX_TEXT}"
        return None
    if isinstance(cur, tuple):
        if not _numbers(new, len(cur)):
            return f"{shown}: expected {len(cur)} finite numbers"
        for i, x in enumerate(new):
            lo_i = lo[i] if isinstance(lo, tuple) else lo
            hi_i = hi[i] if isinstance(hi, tuple) else hi
            if not _in(float(x), lo_i, hi_i):
                return f"{shown}: expected numbers in [{lo}, {hi}]"
        return None
    return f"{shown}: this input takes no value from a client"


def message_problem(message: Any, gui_handle: Callable[[str], Any]) -> str | None:
    """What is wrong with an incoming client ``message``, or None to let viser have it.
    ``gui_handle(uuid)`` is the GUI input of that uuid (None: unknown, left to viser)."""
    kind = type(message).__name__
    if kind == "GuiUpdateMessage":
        handle = gui_handle(message.uuid) if isinstance(message.uuid, str) else None
        return None if handle is None else gui_value_problem(handle, message.updates)
    if kind == "TransformControlsUpdateMessage":
        if not (_numbers(message.wxyz, 4) and _numbers(message.position, 3)):
            pose = f"({_shown(message.wxyz)}, {_shown(message.position)})"
            return f"gizmo {_shown(message.name)} pose = {pose}: expected 4 and 3 finite numbers"
        return None
    if kind == "ScenePointerMessage":
        ray = (message.ray_origin, message.ray_direction)
        screen = message.screen_pos
        ok = all(r is None or _numbers(r, 3) for r in ray)
        ok = ok and isinstance(screen, list | tuple) and 0 < len(screen) <= 2
        ok = ok and all(_numbers(p, 2) for p in screen)
        if not ok:
            return f"click ray = {_shown(ray)}: expected 3 and 3 finite numbers"
        return None
    return None


class _Throttle:
    """Report at most once per ``period`` [s]; count what it held back."""

    def __init__(self, report: Callable[[str, str], None], period: float = 1.0) -> None:
        self._report, self._period = report, period
        self._lock = threading.Lock()
        self._last = -math.inf
        self.refused = 0
        self.held = 0

    def __call__(self, text: str) -> None:
        with self._lock:
            self.refused += 1
            now = time.monotonic()
            if now - self._last < self._period:
                self.held += 1
                return
            self._last, held, self.held = now, self.held, 0
        more = f" (and {held} more refused)" if held else ""
        self._report("warning", f"refused: {text}{more}")


def install(server: Any, report: Callable[[str, str], None]) -> _Throttle:
    """Vet every client message of ``server`` (a ``viser.ViserServer``) before viser
    dispatches it to the server's handlers; refusals go to ``report(level, text)``, throttled.
    Returns the throttle (its ``refused`` counts the messages refused); pass it to
    :func:`install_client` for each client's own GUI."""
    throttle = _Throttle(report)
    # viser's decoder warns with the whole value when a field has the wrong shape (megabytes for
    # a hostile list); such messages are refused here anyway.
    warnings.filterwarnings("ignore", message=r"\[viser\] .* does not match annotation")
    interface = server._websock_server  # noqa: SLF001 (viser 1.1: no public accessor; pinned)
    handles = server.gui._gui_input_handle_from_uuid  # noqa: SLF001 (same)
    _vet(interface, handles, throttle)
    return throttle


def install_client(client: Any, throttle: _Throttle) -> None:
    """The same for one client's own GUI (``client.gui``): viser hands every message of a
    client both to the server's handlers and to that client's connection, so a per-tab panel
    needs its own door. Call once the client's panel exists."""
    connection = client._websock_connection  # noqa: SLF001 (viser 1.1: no public accessor)
    handles = client.gui._gui_input_handle_from_uuid  # noqa: SLF001 (same)
    _vet(connection, handles, throttle)


def _vet(owner: Any, handles: dict, throttle: _Throttle) -> None:
    """Wrap ``owner``'s message dispatch so that ``message_problem`` runs first."""
    dispatch = owner._handle_incoming_message  # noqa: SLF001 (same)

    async def vetted(client_id: int, message: Any) -> None:
        try:
            problem = message_problem(message, handles.get)
        except Exception as exc:  # a message shape viser's decoder let through
            problem = f"{type(message).__name__}: malformed ({type(exc).__name__})"
        if problem is not None:
            throttle(problem)
            return
        await dispatch(client_id, message)

    owner._handle_incoming_message = vetted  # noqa: SLF001 (same)
