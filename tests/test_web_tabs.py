"""The GUI tells the truth: typed values apply on commit only and a refused one reverts, each tab
draws and selects on its own, the status is final when the run stops, infeasible steps are
counted (not toasted), the camera frames the scene left of the panel, footprints are soles."""

from __future__ import annotations

import asyncio
import time

import numpy as np
import pytest
import viser
from viser._gui_handles import GuiEvent

from app.commands.benches.ws_client import ViserClient
from app.scenes.scene import load_shipped, shipped_scenes
from app.web import edits
from app.web.camera import FOV, PANEL_PX, VIEWPORT_ASPECT, framing_view, project, scene_box
from app.web.gui import WebApp
from app.web.inputs import default_scene, parse_number
from app.web.live import LiveSession
from app.web.serve import start_app
from robot.mjcf import foot_geometry


@pytest.fixture
def two_tabs():
    """Server + session + two tabs' panels (on the server's GUI; browser tabs get theirs on
    ``client.gui``), no threads: the test pumps edits and renders frames itself."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    live = LiveSession(default_scene(), preview=6)
    app = WebApp(server, live)
    a = app.open_tab("a", server.gui, server.scene)
    b = app.open_tab("b", server.gui, server.scene)
    yield live, app, a, b
    server.stop()


def pump(live: LiveSession, app: WebApp) -> None:
    live.apply_pending()
    app.render(live.frame())


def click(handle) -> None:
    for cb in handle._impl.update_cb:
        cb(GuiEvent(client=None, client_id=None, target=handle))


def enter(tab, form: str) -> None:
    """Press Enter in a field of ``form``: viser fires the form's on_submit."""
    handle = tab.ui.forms[form]
    for cb in handle._submit_cb:
        cb(GuiEvent(client=None, client_id=None, target=handle))


def queued(live: LiveSession) -> list:
    """The edits waiting in the session's queue (taken out)."""
    out = []
    while not live._edits.empty():
        out.append(live._edits.get_nowait()[0])
    return out


def test_typing_a_decimal_sends_nothing_until_enter(two_tabs):
    live, _, a, _ = two_tabs
    for text in ("0", "0.", "0.9"):  # what the field holds after each keystroke
        a.ui.fields["gamma"].value = text
    assert live._edits.empty() and not a.toasts
    enter(a, "planner")
    assert queued(live) == [edits.SetParameters(gamma=0.9)]  # one edit, only the edited field


def test_a_value_that_does_not_parse_is_refused_and_reverts(two_tabs):
    live, _, a, _ = two_tabs
    a.ui.fields["p"].value = "1e400"
    a.ui.fields["c3"].value = "0.2"
    enter(a, "planner")
    assert a.ui.fields["p"].value == "10000"  # the session's value, at once
    assert a.toasts[-1] == ("warning", "p (CLF slack weight) = '1e400': must be a finite number")
    assert queued(live) == [edits.SetParameters(c3=0.2)]  # the field that parsed still applies
    with pytest.raises(edits.EditError, match=r"preview = '2.5': must be a whole number"):
        parse_number("preview", "2.5", integer=True)
    assert parse_number("x", " -1e-3 ") == -1e-3


def test_a_value_the_session_refuses_reverts_and_is_not_sent_again(two_tabs):
    live, app, a, _ = two_tabs
    a.ui.fields["gamma"].value = "2"
    click(a.ui.apply_planner)
    app.render(live.frame())  # a frame from before the edit was applied: the typing stays
    assert a.ui.fields["gamma"].value == "2"
    pump(live, app)  # the frame with the refusal
    assert live.planner.config.gamma == 0.3
    assert a.ui.fields["gamma"].value == "0.3"
    assert a.toasts[-1][0] == "warning" and "gamma" in a.toasts[-1][1]
    a.ui.fields["c3"].value = "0.2"
    enter(a, "planner")
    assert queued(live) == [edits.SetParameters(c3=0.2)]  # not the stale gamma = 2


def test_the_same_refusal_is_toasted_once(two_tabs):
    live, app, a, _ = two_tabs
    for _ in range(3):
        a.ui.fields["speed"].value = "0"
        click(a.ui.apply_run)
        pump(live, app)
    assert [t for t in a.toasts if "speed" in t[1]] == [
        ("warning", "speed = 0.0: must be in (0, 8]")
    ]
    assert a.ui.fields["speed"].value == "1"


def test_each_tab_draws_and_selects_on_its_own(two_tabs):
    live, app, a, b = two_tabs
    points_b = b.ui.points.value
    a.start_click("path")
    for x, y in ((0.0, 0.1), (1.5, 0.1)):
        a.ground_click((x, y - 3.0, 3.0), (0.0, 3.0, -3.0))  # a ray down onto (x, y)
    assert np.array(a.sketch) == pytest.approx(np.array([(0.0, 0.1), (1.5, 0.1)]))
    assert b.sketch is None and b.click_mode is None and b.ui.points.value == points_b
    b.start_click("path")
    b.ground_click((4.0, 1.0, 2.0), (0.0, 0.0, -1.0))
    assert len(a.sketch) == 2 and np.array(b.sketch) == pytest.approx(np.array([(4.0, 1.0)]))
    # Selection: a picks the crossing obstacle, b keeps the pillar, frames do not undo either.
    a.ui.obstacle.value = "1: crossing"
    pump(live, app)
    assert (a.ui.obstacle.value, b.ui.obstacle.value) == ("1: crossing", "0: pillar")
    assert a.ui.fields["vy"].value == "-0.12" and b.ui.fields["vy"].value == "0"
    b.ui.fields["a"].value = "0.4"
    click(b.ui.apply_obstacle)
    pump(live, app)
    assert [o.ellipse.semi_axes for o in live.planner.obstacles] == [(0.4, 0.25), (0.3, 0.3)]
    assert b.ui.fields["a"].value == "0.4" and a.ui.fields["a"].value == "0.3"
    a.finish_path()
    pump(live, app)
    assert np.array(live.planner.path.points) == pytest.approx(np.array([(0.0, 0.1), (1.5, 0.1)]))
    assert np.array(b.sketch) == pytest.approx(np.array([(4.0, 1.0)]))  # b still drawing its own


def test_ground_clicks_reach_only_the_tab_that_clicked():
    served = start_app(port=0, playing=False, preview=2)
    url = f"ws://127.0.0.1:{served.port}"

    async def run():
        a, b = ViserClient(url), ViserClient(url)
        await a.connect()
        await a.receive_for(1.0)
        ((_, tab_a),) = served.web.tabs.items()  # a's own panel, built on connect
        await b.connect()
        await asyncio.gather(a.receive_for(1.0), b.receive_for(1.0))
        (tab_b,) = [t for t in served.web.tabs.values() if t is not tab_a]
        for client, tab in ((a, tab_a), (b, tab_b)):  # both press Draw, each in its panel
            uuid = tab.ui.draw_path._impl.uuid
            await client.send(
                {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": True}}
            )
        await asyncio.gather(a.receive_for(0.5), b.receive_for(0.5))
        for x in (0.5, 1.0, 1.5):  # three clicks on the ground, in tab a only
            await a.send(
                {
                    "type": "ScenePointerMessage",
                    "event_type": "click",
                    "ray_origin": (x, 0.2, 2.0),
                    "ray_direction": (0.0, 0.0, -1.0),
                    "screen_pos": ((0.5, 0.5),),
                    "modifier": None,
                }
            )
            # a user's clicks come tenths of a second apart; sent back to back within a
            # millisecond, two were once recorded in the other order (a fresh-clone CI run)
            await a.receive_for(0.2)
        await asyncio.gather(a.receive_for(1.0), b.receive_for(1.0))
        sketches = (list(tab_a.sketch or ()), tab_b.sketch)
        await a.close()
        await b.close()
        return sketches

    try:
        sketch_a, sketch_b = asyncio.run(run())
    finally:
        served.stop()
    assert np.array(sketch_a) == pytest.approx(np.array([(0.5, 0.2), (1.0, 0.2), (1.5, 0.2)]))
    assert sketch_b == []  # b is drawing too, and got none of a's clicks


def run_to_the_end(live: LiveSession, app: WebApp, limit: float = 120.0) -> None:
    """Play, rendering after every 0.25 s simulated (much faster than 10 renders/s)."""
    live.submit(edits.Play())
    pump(live, app)
    while live.playing and live.biped.time < limit:
        live.advance(0.25)
        app.render(live.frame())


def test_the_status_is_final_at_the_path_end_and_counts_fallbacks(two_tabs):
    live, app, a, _ = two_tabs
    run_to_the_end(live, app)
    assert live.reached_end and not live.fallen
    k = len(live.trace.rows) - 1
    assert (
        f"| state | reached the path end at step {k}, Reset to replay |" in a.ui.status_md.content
    )
    assert "**Reached the path end**: the robot stopped." in a.ui.alert_md.content
    rows = live.trace.rows
    # blocked and unavoidable are the horizon planner's answers, counted by state
    not_optimal = sum(r.status not in ("optimal", "blocked", "unavoidable") for r in rows)
    kinds = {}
    for r in rows:
        if r.fallback != "none":
            kinds[r.fallback] = kinds.get(r.fallback, 0) + 1
    assert kinds  # the default scene has fallback steps (the test needs some)
    text = ", ".join(f"{kind} {n}" for kind, n in kinds.items())
    states = [
        f"{s} {n}"
        for s in ("evading", "blocked", "unavoidable")
        if (n := sum(r.planner_state == s for r in rows))
    ]
    tail = f"; steps {', '.join(states)}" if states else ""
    assert a.ui.counter_md.content == (
        f"steps not optimal: **{not_optimal}**; fallbacks: {text}{tail}"
    )
    assert not a.toasts  # no toast per infeasible step


def test_the_status_says_paused_at_the_step_after_step(two_tabs):
    live, app, a, _ = two_tabs
    click(a.ui.step)
    pump(live, app)
    assert "| state | running |" in a.ui.status_md.content
    while live.playing:
        live.advance(0.05)
        app.render(live.frame())
    assert "| state | paused at step 1 |" in a.ui.status_md.content


def test_spline_and_closed_follow_the_loaded_scene(two_tabs):
    live, app, a, _ = two_tabs
    a.ui.spline.value = a.ui.closed.value = True  # ticked, never applied
    a.ui.picker.value = "loop"
    click(a.ui.load)
    pump(live, app)
    assert (a.ui.closed.value, a.ui.spline.value) == (True, True)  # the loop's own path
    a.ui.picker.value = "fig8"
    click(a.ui.load)
    pump(live, app)
    assert (a.ui.closed.value, a.ui.spline.value) == (False, False)


@pytest.mark.parametrize("name", ["playground", *shipped_scenes()])
def test_the_camera_frames_the_scene_left_of_the_panel(name):
    scene = default_scene() if name == "playground" else load_shipped(name)
    live = LiveSession(scene, preview=0)
    lo, hi = scene_box(live.frame())
    position, look_at = framing_view(lo, hi)
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (0, hi[2])]
    )
    uv = project(corners, position, look_at, fov=FOV, aspect=VIEWPORT_ASPECT)
    free = 1.0 - PANEL_PX / 1280
    assert np.all(np.isfinite(uv))
    assert uv[:, 0].min() >= 0.0 and uv[:, 0].max() <= free  # nothing under the panel
    assert uv[:, 1].min() >= 0.0 and uv[:, 1].max() <= 1.0
    # ... and it fills the free part well: not a speck in the middle.
    assert max((uv[:, 0].max() - uv[:, 0].min()) / free, np.ptp(uv[:, 1])) > 0.8
    path = live.frame().path
    assert np.all((lo[:2] <= path.min(axis=0)) & (path.max(axis=0) <= hi[:2]))


def test_the_initial_camera_is_the_framing_one_and_follows_a_load(two_tabs):
    live, app, a, _ = two_tabs
    lo, hi = scene_box(live.frame())
    position, _ = framing_view(lo, hi)
    assert app.server.initial_camera.position == pytest.approx(position)
    a.ui.picker.value = "corridor"
    click(a.ui.load)
    pump(live, app)
    lo, hi = scene_box(live.frame())
    position, _ = framing_view(lo, hi)
    assert app.server.initial_camera.position == pytest.approx(position)


def test_footprints_are_soles_at_their_yaw(two_tabs):
    live, app, _, _ = two_tabs
    live.submit(edits.Play())
    pump(live, app)
    live.advance(6.0)
    app.render(live.frame())
    frame = live.frame()
    batch = app.view._taken[True]
    mesh = batch._mesh
    assert mesh.extents[:2] == pytest.approx(
        (foot_geometry().length, foot_geometry().width)
    )  # the sole's size, x along the heading
    left = frame.footsteps[frame.sides]
    wxyz = np.asarray(batch._handle.batched_wxyzs, dtype=float)
    yaw = 2 * np.arctan2(wxyz[:, 3], wxyz[:, 0])
    assert len(left) >= 3
    assert np.allclose(np.angle(np.exp(1j * (yaw - left[:, 2]))), 0.0, atol=1e-6)
    pos = np.asarray(batch._handle.batched_positions, dtype=float)
    assert pos[:, :2] == pytest.approx(left[:, :2], abs=1e-6)
    preview = app.view._preview._mesh.visual.face_colors[:, :3]
    path_green = np.array([20, 160, 60])
    assert np.abs(preview.astype(int) - path_green).sum(axis=1).min() > 150  # far from the path


def test_loading_a_scene_reframes_the_camera_of_an_open_tab():
    served = start_app(port=0, playing=False, preview=2)
    url = f"ws://127.0.0.1:{served.port}"

    async def run() -> dict:
        c = ViserClient(url)  # its viewport: 640 x 480 (ws_client.CAMERA)
        await c.connect()
        await c.receive_for(1.0)
        tab = served.web.tabs[max(served.web.tabs)]
        for uuid, value in ((tab.ui.picker._impl.uuid, "corridor"), (tab.ui.load._impl.uuid, True)):
            await c.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})
        # viser's position setter also sends a look_at shifted with it, before ours: the
        # browser keeps the last of each, so read until a quiet half second after both came.
        got: dict = {}
        end = time.monotonic() + 10.0
        last = end
        while time.monotonic() < end and not (len(got) == 2 and time.monotonic() > last + 0.5):
            for m in await c.receive(0.5) or ():
                kind = m.get("type")
                # This tab's own camera (``initial`` marks the default for new tabs).
                if kind in ("SetCameraPositionMessage", "SetCameraLookAtMessage") and not m.get(
                    "initial"
                ):
                    got[kind] = m
                    last = time.monotonic()
        await c.close()
        return got

    try:
        got = asyncio.run(run())
        frame = served.live.frame()
    finally:
        served.stop()
    assert frame.scene.name == "corridor"
    lo, hi = scene_box(frame)
    position, look_at = framing_view(lo, hi, aspect=640 / 480, panel=0.6)
    assert np.array(got["SetCameraLookAtMessage"]["look_at"]) == pytest.approx(look_at)
    assert np.array(got["SetCameraPositionMessage"]["position"]) == pytest.approx(position)
