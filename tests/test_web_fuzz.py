"""A websocket fuzz of the served web app: a few thousand random client messages of every type
viser takes (GUI values of wrong types, NaN/inf/1e308, huge lists and strings, gizmo drags,
ground clicks, uploads, share requests) leave the loop running, memory bounded, every value in
bounds and no traceback anywhere; a cross-origin connection is refused."""

from __future__ import annotations

import asyncio
import json
import logging
import math
import subprocess
import sys
import time

import pytest
import websockets

from app.commands.benches.fuzz import RESULT
from app.commands.benches.ws_client import ViserClient
from app.web import bounds, edits
from app.web.serve import start_app

MESSAGES_PER_TAB = 1000
TABS = 3


def rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


def test_random_messages_leave_the_session_running_and_bounded(caplog, capfd):
    caplog.set_level(logging.INFO)
    served = start_app(port=0, playing=True, preview=4)
    live, url = served.live, f"ws://127.0.0.1:{served.port}"
    try:
        rss0 = rss_mb()
        # The tabs run in a process of their own, as browsers do (sharing the server's
        # interpreter lock, their decoding alone would slow the server down).
        cmd = [sys.executable, "-m", "app.commands.benches.fuzz", url, "--clients", str(TABS)]
        cmd += ["--count", str(MESSAGES_PER_TAB), "--rate", "400", "--hostile", "0.5"]
        cmd += ["--run-buttons", "0", "--seconds", "120"]
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=180, check=True)
        line = next(x for x in out.stdout.splitlines() if x.startswith(RESULT))
        result = json.loads(line[len(RESULT) :])
        assert sum(result["sent"].values()) == TABS * MESSAGES_PER_TAB
        assert set(result["sent"]) == {
            "GuiUpdateMessage",
            "TransformControlsUpdateMessage",
            "ScenePointerMessage",
            "ViewerCameraMessage",
            "FileTransferStartUpload",
            "ShareUrlRequest",
        }
        assert result["reconnects"] == 0 and result["failed_tabs"] == 0  # none was dropped
        # (served while fuzzed; how much depends on the robot moving, which the fuzz's own
        # edits and the machine's load decide: 81 frames in one full-suite run, > 100 alone)
        assert result["packets"] > 0
        assert served.intake.refused > 500  # the hostile half, refused at the door

        # The loop kept running: no fault, and it walks on.
        assert live.supervisor.episodes == 0, live.supervisor.fault
        if live.fallen or live.reached_end:
            live.submit(edits.Reset())
        live.submit(edits.Play())
        # (whether it walked while fuzzed is the fuzz's business: its edits may have paused it
        # or slowed it, and under load it did not step at all in one full-suite run)
        t1 = live.biped.time
        end = time.monotonic() + 20
        while live.biped.time < t1 + 0.5 and time.monotonic() < end:
            time.sleep(0.05)
        assert live.biped.time >= t1 + 0.5

        # Every value the session holds is within the bounds; every GUI input kept its kind.
        scene = live.current_scene()
        bounds.check_config(scene.planner)
        bounds.check_obstacles(scene.obstacles)
        bounds.check_path(scene.path, drawn=False)
        for handle in served.server.gui._gui_input_handle_from_uuid.values():
            v = handle.value
            if isinstance(v, float):
                assert math.isfinite(v), handle.label
            elif isinstance(v, str):
                assert len(v) <= bounds.MAX_TEXT, handle.label
            elif isinstance(v, tuple):
                assert len(v) == 2 and all(math.isfinite(x) for x in v), handle.label
            else:
                assert isinstance(v, bool | int), (handle.label, type(v))

        grown = rss_mb() - rss0
        assert grown < 150.0, f"RSS grew {grown:.0f} MB"  # a 2e5 m path alone took ~500 MB

        # Only the page's own origin may connect.
        async def foreign() -> None:
            await ViserClient(url, origin="https://evil.example").connect()

        with pytest.raises(websockets.exceptions.InvalidStatus):
            asyncio.run(foreign())
    finally:
        served.stop()
    tracebacks = [r for r in caplog.records if r.exc_info or "Traceback" in r.getMessage()]
    assert tracebacks == []
    errors = [r.getMessage() for r in caplog.records if r.levelno >= logging.ERROR]
    assert errors == []
    assert "Traceback" not in capfd.readouterr().err  # viser prints its handlers' errors
