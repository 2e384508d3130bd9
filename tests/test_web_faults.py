"""Fault injection into the served web app: an exception in a tick, a render, an edit or a
planner call pauses the session, is logged and shown once, and Reset recovers it; then a fresh
tab connects and is sent frames."""

from __future__ import annotations

import asyncio
import logging
import time

import pytest

from app.commands.benches.ws_client import ViserClient
from app.web import edits
from app.web.serve import start_app


def wait_for(condition, timeout: float = 20.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.02)
    return condition()


class InjectedError(RuntimeError):
    pass


def inject(served, monkeypatch, where: str) -> dict:
    """Make ``where`` raise ``Boom`` while ``state["on"]``; returns the state."""
    state = {"on": True, "raised": 0}
    live = served.live

    def wrap(real):
        def faulty(*args, **kwargs):
            if state["on"]:
                state["raised"] += 1
                raise InjectedError(f"injected into {where}")
            return real(*args, **kwargs)

        return faulty

    if where == "tick":
        monkeypatch.setattr(live.biped, "tick", wrap(live.biped.tick))
    elif where == "render":  # every frame fails to draw until switched off
        monkeypatch.setattr(served.web.view, "draw", wrap(served.web.view.draw))
    elif where == "edit":
        monkeypatch.setattr(edits.SetSpeed, "apply", wrap(edits.SetSpeed.apply))
    elif where == "planner":  # the decision at the next touchdown
        monkeypatch.setattr(live.planner, "decide", wrap(live.planner.decide))
    return state


@pytest.mark.parametrize("where", ["tick", "render", "edit", "planner"])
def test_a_fault_pauses_once_and_reset_recovers(where, monkeypatch, caplog):
    caplog.set_level(logging.WARNING)
    served = start_app(port=0, playing=False, speed=4.0, preview=4)
    live = served.live
    try:
        assert wait_for(lambda: served.web.frames_sent > 0)
        state = inject(served, monkeypatch, where)
        live.submit(edits.Play())
        if where == "edit":
            live.submit(edits.SetSpeed(2.0))
        assert wait_for(lambda: live.frame().status.fault != "")
        fault = live.frame().status.fault
        assert fault.endswith(f"InjectedError: injected into {where}")
        assert not live.playing
        # More frames while the fault lasts (refused edits publish): still one report.
        for _ in range(5):
            live.submit(edits.Play())
            time.sleep(0.1)
        assert wait_for(lambda: "first" in live.frame().messages[-1][2])
        assert live.frame().messages[-1][2] == "stopped on an error: press Reset or Load first"
        booms = [m for m in live.frame().messages if "InjectedError" in m[2]]
        assert len(booms) == 1 and booms[0][1] == "error"
        logged = [r for r in caplog.records if r.exc_info and "InjectedError" in r.getMessage()]
        assert len(logged) == 1, [r.getMessage() for r in caplog.records]
        assert live.supervisor.episodes == 1
        if where == "render":
            assert state["raised"] > 1  # it failed again, unreported

        state["on"] = False
        time_before = live.biped.time
        drawn = served.web.frames_sent
        live.submit(edits.Reset())
        live.submit(edits.Play())
        ok = wait_for(lambda: live.frame().status.fault == "" and live.biped.time > 0.5)
        assert ok, (live.supervisor.fault, live.supervisor.episodes, live.frame().messages[-3:])
        assert live.playing and live.biped.time != time_before
        assert wait_for(lambda: served.web.frames_sent > drawn + 3)  # drawing again
        from app.web.status import status_markdown

        assert "Reset or Load" not in status_markdown(live.frame().status)

        async def fresh_tab() -> ViserClient:
            tab = ViserClient(f"ws://127.0.0.1:{served.port}")
            await tab.connect()
            await tab.receive_for(1.5)
            await tab.close()
            return tab

        tab = asyncio.run(fresh_tab())
        assert tab.packets > 3 and "/robot/body1" in tab.seen and "/preview" in tab.seen
    finally:
        served.stop()


def test_a_frame_that_cannot_be_captured_keeps_the_last_good_one(monkeypatch):
    from app.web import frame as frame_module
    from app.web.inputs import default_scene
    from app.web.live import LiveSession

    live = LiveSession(default_scene(), preview=2)
    good = live.frame()
    real = frame_module.Frame.capture

    def broken(*args, **kwargs):
        raise MemoryError("injected")

    monkeypatch.setattr(frame_module.Frame, "capture", staticmethod(broken))
    live.submit(edits.MoveObstacle(0, 1.2, 0.2))
    live.apply_pending()
    shown = live.frame()
    assert shown.version > good.version and shown.status.fault == "frame: MemoryError: injected"
    assert shown.centres.tolist() == good.centres.tolist()  # the last good picture
    monkeypatch.setattr(frame_module.Frame, "capture", staticmethod(real))
    live.submit(edits.Reset())
    live.apply_pending()
    assert live.frame().status.fault == ""
    # Reset went back to the last scene published without error: the move never showed.
    assert live.frame().centres.tolist() == good.centres.tolist()
