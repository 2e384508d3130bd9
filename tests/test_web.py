"""The viser server on port 0: the GUI handles exist, their callbacks queue the edits they say,
the page is served, websocket clients drive the session, and stopping frees the port."""

from __future__ import annotations

import asyncio
import dataclasses
import json
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import viser
from viser._gui_handles import GuiEvent
from viser._scene_handles import TransformControlsEvent

from app.commands.benches.ws_client import ViserClient
from app.scenes.scene import shipped_scenes
from app.web import edits
from app.web.gui import WebApp
from app.web.inputs import default_scene, parse_points, scene_catalogue
from app.web.live import LiveSession
from app.web.serve import start_app
from controllers.navigation.config import PlannerConfig


@pytest.fixture
def app():
    """Server + session + GUI, no threads: the test pumps edits and renders frames itself.
    ``web`` here is one tab's panel built on the server's GUI (a browser tab gets its own on
    ``client.gui``), with the app's attributes reachable as ``web.app``."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    live = LiveSession(default_scene(), preview=6)
    app = WebApp(server, live)
    tab = app.open_tab("test", server.gui, server.scene)
    yield server, live, TabView(app, tab)
    server.stop()


class TabView:
    """A tab's widgets (``web.play``), state (``web.sketch``) and methods, and the app's
    (``web.view``, ``web.latencies``, ``web.render``)."""

    def __init__(self, app: WebApp, tab) -> None:
        self.app, self.tab = app, tab

    def __getattr__(self, name):
        for owner in (self.tab.ui, self.tab, self.app):
            if hasattr(owner, name):
                return getattr(owner, name)
        raise AttributeError(name)


def typed(web, key: str, text: str) -> None:
    """Type ``text`` into field ``key`` (the browser sends the text; nothing is applied)."""
    web.fields[key].value = text


def submit(web, form: str) -> None:
    """Press Enter in a field of ``form`` (viser fires the form's on_submit)."""
    for cb in web.forms[form]._submit_cb:
        cb(GuiEvent(client=None, client_id=None, target=web.forms[form]))


def click(handle) -> None:
    """Fire a GUI handle's callbacks as a click or an edit from a browser would."""
    for cb in handle._impl.update_cb:
        cb(GuiEvent(client=None, client_id=None, target=handle))


def pump(live: LiveSession, web) -> None:
    live.apply_pending()
    web.render(live.frame())


def test_handles_exist_and_the_scene_is_drawn(app):
    _, live, web = app
    pump(live, web)
    for name in ("play", "pause", "step", "reset"):
        assert getattr(web, name) is not None
    # the run's and the obstacle's fields, and one per field the planner's config declares
    planner = {f.name for f in dataclasses.fields(PlannerConfig)}
    assert set(web.fields) == {"speed", "preview_n", "a", "b", "vx", "vy"} | planner
    assert web.fields["barrier"].options == ("distance", "containment")  # a choice: a dropdown
    assert len(web.view._gizmos) == 2
    assert web.view.mirror.geom_count > 10
    assert web.obstacle.options == ("0: pillar", "1: crossing")
    assert "step / time" in web.status_md.content
    assert web.frames_sent == 1


def test_run_buttons_do_what_they_say(app):
    _, live, web = app
    click(web.play)
    pump(live, web)
    assert live.playing
    click(web.pause)
    pump(live, web)
    assert not live.playing
    click(web.step)
    pump(live, web)
    live.advance(5.0)
    assert len(live.trace.rows) == 2 and not live.playing
    click(web.reset)
    pump(live, web)
    assert len(live.trace.rows) == 1


def test_typed_fields_set_parameters_speed_and_preview_on_commit(app):
    _, live, web = app
    typed(web, "gamma", "0.55")
    typed(web, "dphi_max", "0.2")
    typed(web, "speed", "2.5")
    typed(web, "preview_n", "3")
    assert live._edits.empty()  # typing applies nothing
    submit(web, "planner")  # Enter in a planner field
    click(web.apply_run)  # the run form's Apply button
    pump(live, web)
    assert live.planner.config.gamma == 0.55 and live.planner.config.dphi_max == 0.2
    assert live.speed == 2.5
    assert len(live.frame().preview) == 3
    # Syncing the GUI from the session's state does not echo edits back.
    assert live._edits.empty()


def test_gizmo_drag_moves_the_obstacle_and_refreshes_the_preview(app):
    _, live, web = app
    pump(live, web)
    before = live.frame().preview.copy()
    g = web.view._gizmos[0]
    for phase, x in (("start", 0.9), ("update", 1.0), ("end", 1.1)):
        g.position = (x, 0.15, 0.0)
        for cb in g._impl_aux.update_cb:
            cb(TransformControlsEvent(client=None, client_id=None, target=g, phase=phase))
    pump(live, web)
    assert live.frame().centres[0] == pytest.approx([1.1, 0.15])
    assert not np.allclose(live.frame().preview, before)
    assert web.view.dragging == set()
    assert web.latencies  # the edit's frame was flushed


def test_obstacle_panel_edits_and_refusals(app):
    _, live, web = app
    pump(live, web)
    web.obstacle.value = "1: crossing"
    assert web.fields["a"].value == "0.3" and web.fields["b"].value == "0.3"
    typed(web, "a", "0.45")
    submit(web, "obstacle")
    pump(live, web)
    assert live.planner.obstacles[1].ellipse.semi_axes == (0.45, 0.3)
    typed(web, "b", "-1")
    submit(web, "obstacle")
    pump(live, web)
    assert live.planner.obstacles[1].ellipse.semi_axes == (0.45, 0.3)
    assert "semi-axes = (0.45, -1.0): must both be > 0" in web.messages_md.content
    assert web.fields["b"].value == "0.3"  # the refused value reverted
    typed(web, "vx", "0.2")
    click(web.apply_obstacle)
    pump(live, web)
    assert live.planner.obstacles[1].motion.velocity == (0.2, -0.12)  # vy kept
    click(web.delete_obstacle)
    pump(live, web)
    assert [o.name for o in live.planner.obstacles] == ["pillar"]
    assert web.obstacle.options == ("0: pillar",)


def test_clicking_the_ground_draws_a_path_and_adds_obstacles(app):
    _, live, web = app
    click(web.draw_path)
    for x, y in ((0.0, 0.1), (1.5, 0.1), (2.0, 1.0)):
        web.ground_click((x, y - 3.0, 3.0), (0.0, 3.0, -3.0))  # a ray down onto (x, y)
    drawn = np.array([(0.0, 0.1), (1.5, 0.1), (2.0, 1.0)])
    assert np.array(parse_points(web.points.value)) == pytest.approx(drawn, abs=0.006)
    click(web.finish_path)
    pump(live, web)
    assert np.array(live.planner.path.points) == pytest.approx(drawn)
    click(web.add_obstacle)
    web.ground_click((3.0, 3.0, 2.0), (0.0, 0.0, -1.0))
    pump(live, web)
    assert live.planner.obstacles[-1].center_at(0.0) == pytest.approx([3.0, 3.0])
    # A one-point path is refused and the old path kept.
    click(web.draw_path)
    web.ground_click((5.0, 5.0, 2.0), (0.0, 0.0, -1.0))
    click(web.finish_path)
    pump(live, web)
    assert len(live.planner.path.points) == 3
    assert "must hold at least 2 distinct points" in web.messages_md.content


def test_edited_points_text_applies_and_bad_text_is_refused(app):
    _, live, web = app
    pump(live, web)
    # The sine path is offered as points on it, ~0.5 m apart, from start to end.
    offered = np.array(parse_points(web.points.value))
    assert offered[0] == pytest.approx([0.0, 0.0], abs=0.01)
    assert offered[-1, 0] == pytest.approx(7.0, abs=0.01)
    assert offered[:, 1] == pytest.approx(0.4 * np.sin(2 * np.pi * offered[:, 0] / 7.0), abs=0.01)
    assert 12 <= len(offered) <= 18
    web.points.value = "0, 0.1; 2, 0.1; 3, -1"
    click(web.apply_points)
    pump(live, web)
    assert live.planner.path.points == ((0.0, 0.1), (2.0, 0.1), (3.0, -1.0))
    assert web.points.value == "0.00, 0.10; 2.00, 0.10; 3.00, -1.00"
    web.points.value = "0, 0.1; oops"
    click(web.apply_points)
    pump(live, web)
    assert web.toasts[-1] == ("warning", "path point 2 = 'oops': expected 'x, y'")
    assert web.points.value == "0.00, 0.10; 2.00, 0.10; 3.00, -1.00"  # reverted


def test_downloads_are_the_session_exports(app):
    _, live, web = app
    click(web.csv)
    assert web.last_download == ("trace.csv", live.trace_csv().encode())
    click(web.json)
    assert web.last_download[0] == "trace.json"
    click(web.toml)
    assert web.last_download == ("scene.toml", live.scene_toml().encode())


def test_picker_lists_only_shipped_scenes_and_the_user_folder(app, tmp_path):
    (tmp_path / "mine.toml").write_text(default_scene_text())
    (tmp_path / "notes.txt").write_text("x")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "deep.toml").write_text(default_scene_text())
    labels = list(scene_catalogue(tmp_path))
    assert labels == ["playground (default)", *shipped_scenes(), "user: mine.toml"]
    _, live, web = app
    web.picker.value = "fig8"
    click(web.load)
    pump(live, web)
    assert live.scene.name == "fig8" and len(live.planner.obstacles) == 1
    assert len(web.view._gizmos) == 1


def test_rescan_offers_scenes_saved_into_the_user_folder_after_start(tmp_path):
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        live = LiveSession(default_scene(), preview=2)
        app = WebApp(server, live, user_dir=tmp_path)
        web = TabView(app, app.open_tab("test", server.gui, server.scene))
        assert "user: later.toml" not in web.picker.options
        text = default_scene_text().replace('name = "playground"', 'name = "later"', 1)
        (tmp_path / "later.toml").write_text(text)
        click(web.rescan)
        assert web.picker.options[-1] == "user: later.toml"
        web.picker.value = "user: later.toml"
        click(web.load)
        pump(live, web)
        assert live.scene.name == "later"
    finally:
        server.stop()


def default_scene_text() -> str:
    return (Path(__file__).parents[1] / "app" / "scenes" / "default.toml").read_text()


def test_served_page_websocket_tabs_and_port_freed():
    before = set(threading.enumerate())
    served = start_app(port=0, playing=False, preview=4)
    port = served.port
    try:
        html = urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10).read()
        assert b"<html" in html.lower()
        # The render thread creates the obstacle gizmos on its first frame; a pose update for a
        # gizmo that does not exist yet is dropped by viser, so wait for them (slow under load).
        end = time.monotonic() + 20.0
        while time.monotonic() < end and not served.web.view._gizmos:
            time.sleep(0.05)
        assert served.web.view._gizmos

        async def two_tabs() -> tuple[ViserClient, ViserClient]:
            a, b = ViserClient(f"ws://127.0.0.1:{port}"), ViserClient(f"ws://127.0.0.1:{port}")
            await a.connect()
            await a.receive_for(1.0)
            assert len(served.web.tabs) == 1  # a's own panel, built on connect
            uuid = next(iter(served.web.tabs.values())).ui.play._impl.uuid
            await b.connect()
            await asyncio.gather(a.receive_for(1.0), b.receive_for(1.0))
            assert len(served.web.tabs) == 2
            await a.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": True}})
            await a.send(
                {
                    "type": "TransformControlsUpdateMessage",
                    "name": "/obstacles/0",
                    "wxyz": (1.0, 0.0, 0.0, 0.0),
                    "position": (1.2, 0.3, 0.0),
                }
            )
            b.seen.clear()
            await asyncio.gather(a.receive_for(1.5), b.receive_for(1.5))
            await a.close()
            await b.close()
            return a, b

        a, b = asyncio.run(two_tabs())
        assert served.live.playing  # tab a pressed Play
        # The loop applies queued edits between ticks; on a loaded machine that can lag the
        # websocket by more than the 1.5 s listened above, so poll for it.
        end = time.monotonic() + 10.0
        while time.monotonic() < end and tuple(served.live.frame().centres[0]) != (1.2, 0.3):
            time.sleep(0.05)
        assert served.live.frame().centres[0] == pytest.approx([1.2, 0.3], abs=1e-9)
        assert "/preview" in b.seen and "/robot/body1" in b.seen  # tab b watched it
        assert a.packets > 5 and b.packets > 5
    finally:
        served.stop()

    def leftover() -> set[str]:
        return {t.name for t in set(threading.enumerate()) - before if t.is_alive()}

    end = time.monotonic() + 10.0  # threads may take a moment to notice the stop
    while leftover() and time.monotonic() < end:
        time.sleep(0.05)
    assert leftover() == set()
    with socket.socket() as s:
        # As a restarted server would: reusable despite closed connections in TIME_WAIT, but
        # only if nothing listens there any more.
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))
        s.listen()


def _serve(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "app", "serve", "--port", "0", "--paused", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.parametrize("host", ["0.0.0.0", "127.0.0.1"])
def test_serve_prints_the_url_warns_on_all_interfaces_and_stops_on_ctrl_c(host):
    # Ctrl-C on all interfaces, SIGTERM on loopback: both stop cleanly.
    sig = signal.SIGINT if host == "0.0.0.0" else signal.SIGTERM
    proc = _serve("--host", host)
    try:
        line = ""
        while "open http" not in line:
            line = proc.stdout.readline()
            assert line, proc.stderr.read()
        url = re.search(r"http://[\d.]+:\d+", line).group(0)
        assert url.startswith("http://127.0.0.1:")
        assert urllib.request.urlopen(url, timeout=10).status == 200
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 0
    assert "stepsafe serve: stopped" in out
    warned = "warning: bound to all interfaces (0.0.0.0)" in err
    assert warned == (host == "0.0.0.0")
    assert "Traceback" not in err
    with pytest.raises(OSError):
        urllib.request.urlopen(url, timeout=2)


def test_serve_refuses_a_bad_scene_in_one_line(tmp_path):
    proc = _serve(str(tmp_path / "missing.toml"))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert (
        err.strip().splitlines()[-1]
        == f"stepsafe: error: {tmp_path / 'missing.toml'}: no such file"
    )


def test_bench_server_reports_its_figures_as_json(capsys):
    from app.commands.cli import main

    assert main(["bench", "server", "--json", "--clients", "2", "--seconds", "2"]) == 0
    out = capsys.readouterr().out
    report = json.loads(out)  # stdout is the report only (viser's banner goes to stderr)
    for run in ("baseline", "loaded"):
        r = report[run]
        assert r["realtime_ratio"] > 0 and r["frames_per_s"] > 0
        assert r["edit_to_preview_ms"]["n"] > 0  # edits were made and their frames sent
        # each drag re-planned the preview with one decide, never once per client
        assert r["replan_ms"]["n"] > 0 and 0 < r["replans_per_edit"] <= 1.0
    assert report["loaded"]["clients"] == 2 and report["loaded"]["packets_per_s"] > 0
    assert set(report["ratios"]) == {"realtime_ratio", "tick_load", "frames_per_s"}


def test_an_edit_frame_superseded_before_drawing_still_counts_its_latency(app):
    _, live, web = app
    pump(live, web)
    web.latencies.clear()
    live.submit(edits.MoveObstacle(0, 1.2, 0.2))
    live.apply_pending()
    live.submit(edits.Play())  # another batch, applied before the renderer ran
    live.apply_pending()
    live.advance(0.1)  # and frames of ticks on top
    web.render(live.frame())
    assert len(web.latencies) == 1  # the first frame drawn with the newest batch
    web.render(live.frame())
    live.advance(0.1)
    web.render(live.frame())
    assert len(web.latencies) == 1  # later frames of the same batch are not edits


class _CountingFrame:
    def __init__(self) -> None:
        self.writes = 0
        self._position, self._wxyz = None, None

    @property
    def position(self):
        return self._position

    @position.setter
    def position(self, value) -> None:
        self.writes += 1
        self._position = np.array(value)

    @property
    def wxyz(self):
        return self._wxyz

    @wxyz.setter
    def wxyz(self, value) -> None:
        self.writes += 1
        self._wxyz = np.array(value)


class _CountingScene:
    def __init__(self) -> None:
        self.frames: dict[str, _CountingFrame] = {}

    def add_frame(self, name: str, **_):
        return self.frames.setdefault(name, _CountingFrame())

    def add_mesh_trimesh(self, *_, **__) -> None:
        pass


def test_the_mirror_sends_only_the_poses_that_changed():
    from app.web.mirror import ModelMirror

    live = LiveSession(default_scene(), preview=2)
    scene = _CountingScene()
    mirror = ModelMirror(scene, live.biped.model)
    ids = mirror.body_ids
    xpos, xquat = live.biped.data.xpos.copy(), live.biped.data.xquat.copy()
    mirror.update(xpos, xquat)
    assert sum(f.writes for f in scene.frames.values()) == 2 * len(ids)
    mirror.update(xpos.copy(), xquat.copy())  # the same poses: nothing to send
    assert sum(f.writes for f in scene.frames.values()) == 2 * len(ids)
    moved = xpos.copy()
    moved[ids[1]] += (0.01, 0.0, 0.0)
    mirror.update(moved, xquat)
    assert sum(f.writes for f in scene.frames.values()) == 2 * len(ids) + 1
    for b in ids:  # every node holds the latest pose
        f = scene.frames[f"/robot/body{b}"]
        assert np.array_equal(f.position, moved[b]) and np.array_equal(f.wxyz, xquat[b])
