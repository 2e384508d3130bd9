"""The live session headless: edits applied as the GUI queues them, the biped stepped tick by
tick, the trace and previews checked, exports loaded back, failures reported not raised."""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import threading
import time

import numpy as np
import pytest

from app.commands.cli import main as cli_main
from app.runs.trace import CSV_COLUMNS
from app.scenes.scene import loads_scene
from app.web import edits
from app.web.inputs import default_scene
from app.web.live import LiveSession
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle, Static, Waypoints


@pytest.fixture
def live():
    return LiveSession(default_scene(), preview=8)


def apply(live: LiveSession, *items: edits.Edit) -> None:
    for e in items:
        live.submit(e)
    live.apply_pending()


def last_message(live: LiveSession) -> str:
    messages = live.frame().messages
    return messages[-1][2] if messages else ""


def test_opens_at_the_start_with_a_decision_and_a_preview(live):
    f = live.frame()
    assert len(live.trace.rows) == 1 and live.trace.rows[0].status == "optimal"
    assert not f.status.playing and f.status.step == 0
    assert len(f.preview) == 8
    # The preview starts with the footstep the planner just chose.
    chosen = live.decision.next_step
    assert f.preview[0] == pytest.approx([chosen.x, chosen.y, chosen.heading])


def test_playing_walks_the_biped_and_records_play_format_rows(live):
    apply(live, edits.Play())
    live.advance(4.5)
    rows = live.trace.rows
    assert 8 <= len(rows) <= 12  # step time 0.45 s
    assert [r.side for r in rows[:4]] == ["left", "right", "left", "right"]
    assert all(b.time > a.time for a, b in itertools.pairwise(rows))
    assert rows[-1].x > rows[0].x + 0.6  # it walked forward
    assert not any(r.collision or r.fallen for r in rows)
    table = list(csv.reader(io.StringIO(live.trace_csv())))
    assert table[0] == CSV_COLUMNS and len(table) == len(rows) + 1
    doc = json.loads(live.trace_json())
    assert doc["format"] == "stepsafe-trace/1" and len(doc["rows"]) == len(rows)
    assert doc["model"] == "mujoco"
    # The frame carries copies, not views of MjData.
    f = live.frame()
    assert not np.shares_memory(f.xpos, live.biped.data.xpos)


def test_an_obstacle_dropped_ahead_changes_the_preview_which_stays_out_of_it(live):
    apply(live, edits.Play())
    live.advance(2.0)
    apply(live, edits.Pause())
    before = live.frame().preview.copy()
    ahead = before[4, :2] + np.array([0.0, 0.05])
    apply(live, edits.AddObstacle(float(ahead[0]), float(ahead[1]), 0.25, 0.25))
    f = live.frame()
    assert len(f.obstacles) == 3
    assert f.edit_stamp is not None
    assert not np.allclose(f.preview, before)
    # Every planned footstep lies outside the new (uninflated) obstacle.
    new = f.obstacles[-1].ellipse
    assert not new.contains(f.preview[:, :2]).any()
    assert new.contains(before[4:5, :2]).all()  # the old plan stepped into it


def test_moving_an_obstacle_while_dragging_moves_it_at_once_and_refreshes_preview(live):
    t = live.biped.time
    stamp = live.frame().version
    before = live.frame().preview.copy()
    apply(live, *(edits.MoveObstacle(0, 1.2 + 0.01 * k, 0.2) for k in range(5)))
    f = live.frame()
    assert f.version > stamp
    assert f.centres[0] == pytest.approx([1.24, 0.2])
    assert live.planner.obstacles[0].center_at(t) == pytest.approx([1.24, 0.2])
    assert not np.allclose(f.preview, before)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (edits.ShapeObstacle(0, -0.2, 0.3), "semi-axes = (-0.2, 0.3): must both be > 0"),
        (edits.MoveObstacle(0, math.nan, 1.0), "obstacle x, y = nan: must be a finite number"),
        (
            edits.SetPath(((1.0, 2.0),)),
            "path: PolylinePath.points = ((1.0, 2.0),): must hold at least 2 distinct points",
        ),
        (edits.MoveObstacle(1, 0.0, 0.0), 'obstacle "crossing": would be dropped onto the robot'),
        (edits.AddObstacle(0.05, 0.1), 'obstacle "obstacle 3": would be dropped onto the robot'),
        (edits.SetParameters(gamma=1.5), "PlannerConfig.gamma = 1.5: must be in (0, 1]"),
        (
            edits.SetParameters(dphi_max=0.5),
            "PlannerConfig.dphi_max = 0.5: exceeds the walker's max_turn = 0.4",
        ),
        (edits.SetParameters(p=math.inf), "p = inf: must be a finite number"),
        (edits.DeleteObstacle(7), "obstacle 7: no such obstacle (have 2)"),
        (edits.SetSpeed(0.0), "speed = 0.0: must be in (0, 8]"),
    ],
)
def test_bad_edits_are_refused_with_a_message_and_change_nothing(live, edit, message):
    obstacles, path, config = live.planner.obstacles, live.planner.path, live.planner.config
    apply(live, edit)
    assert last_message(live) == message
    assert live.planner.obstacles == obstacles
    assert live.planner.path == path and live.planner.config == config
    apply(live, edits.SingleStep())  # the session goes on
    live.advance(2.0)
    assert len(live.trace.rows) == 2


def test_an_obstacle_on_the_committed_footstep_is_refused(live):
    for _ in range(3):  # stand just after a touchdown: the swing foot is down behind
        apply(live, edits.SingleStep())
        live.advance(5.0)
    nxt = live.decision.next_step
    apply(live, edits.AddObstacle(nxt.x + 0.1, nxt.y, 0.12, 0.12, name="late"))
    assert last_message(live) == 'obstacle "late": would be dropped onto the robot\'s next footstep'
    assert len(live.planner.obstacles) == 2


def test_parameters_apply_at_the_next_step_not_the_committed_one(live):
    apply(live, edits.Play())
    live.advance(1.0)
    committed = live.decision
    apply(live, edits.SetParameters(dphi_max=0.02, gamma=0.5))
    assert live.decision is committed  # this step's decision stands
    n = len(live.trace.rows)
    live.advance(3.0)
    later = live.trace.rows[n:]
    assert later and all(abs(r.dphi) <= 0.02 + 1e-12 for r in later)
    assert live.frame().config["gamma"] == "0.5"  # as the panel shows it


def test_single_step_runs_to_the_next_touchdown_then_pauses(live):
    apply(live, edits.SingleStep())
    live.advance(10.0)
    assert len(live.trace.rows) == 2 and not live.playing


def test_reset_restarts_the_edited_scene(live):
    apply(live, edits.Play(), edits.DeleteObstacle(0))
    live.advance(2.0)
    apply(live, edits.Reset())
    assert len(live.trace.rows) == 1 and live.biped.time == 0.0
    assert [o.name for o in live.planner.obstacles] == ["crossing"]


def test_a_fall_is_reported_and_reset_on_request(live):
    apply(live, edits.Play())
    live.advance(2.0)
    live.biped.push((0.0, 600.0, 0.0), 0.3)
    live.advance(3.0)
    assert live.fallen and not live.playing and live.trace.rows[-1].fallen
    assert live.frame().status.fallen
    assert "the robot fell at t = " in last_message(live)
    apply(live, edits.Play())
    assert last_message(live) == "the robot fell: reset first"
    apply(live, edits.Reset(), edits.Play())
    live.advance(1.0)
    assert not live.fallen and live.playing


def test_drawn_path_replaces_the_path_and_the_robot_follows_it(live):
    pts = ((0.0, 0.1), (1.0, 0.1), (1.5, -1.0))
    apply(live, edits.SetPath(pts, interpolation="spline"))
    assert live.planner.path.points == pts
    assert live.frame().path_points == pytest.approx(np.array(pts))
    apply(live, edits.Play())
    live.advance(8.0)
    assert live.trace.rows[-1].y < -0.1  # it turned to the right with the path


def test_scene_export_loads_and_plays(live, tmp_path):
    apply(
        live,
        edits.MoveObstacle(0, 2.5, -0.6, 0.4),
        edits.SetVelocity(0, 0.0, 0.1),
        edits.ShapeObstacle(1, 0.4, 0.2),
        edits.SetParameters(gamma=0.4),
    )
    scene = loads_scene(live.scene_toml())
    o0, o1 = scene.obstacles
    assert o0.motion == ConstantVelocity((0.0, 0.1)) and o0.ellipse.yaw == pytest.approx(0.4)
    assert o0.center_at(0.0) == pytest.approx([2.5, -0.6])
    assert o1.ellipse.semi_axes == (0.4, 0.2) and scene.planner.gamma == 0.4
    path = tmp_path / "edited.toml"
    path.write_text(live.scene_toml())
    assert cli_main(["play", str(path), "--model", "step", "--steps", "5"]) == 0


def test_moves_and_velocities_keep_the_motion_consistent():
    t = 4.0
    walker = Obstacle(Ellipse((1.0, 1.0), (0.2, 0.2)), ConstantVelocity((0.1, -0.2)))
    moved = edits.MoveObstacle(0, 3.0, 3.0).after(walker, t)
    assert moved.center_at(t) == pytest.approx([3.0, 3.0])
    assert moved.motion == walker.motion
    faster = edits.SetVelocity(0, 0.5, 0.0).after(walker, t)
    assert faster.center_at(t) == pytest.approx(walker.center_at(t))
    assert faster.center_at(t + 1) == pytest.approx(walker.center_at(t) + np.array([0.5, 0.0]))
    stopped = edits.SetVelocity(0, 0.0, 0.0).after(walker, t)
    assert stopped.motion == Static() and stopped.center_at(9.0) == pytest.approx(
        walker.center_at(t)
    )
    shuttle = Obstacle(Ellipse((0.0, 0.0), (0.2, 0.2)), Waypoints(((0.0, 0.0), (2.0, 0.0)), 0.5))
    shifted = edits.MoveObstacle(0, 1.0, 1.0).after(shuttle, 1.0)
    assert shifted.motion.points == ((0.5, 1.0), (2.5, 1.0))  # waypoints travel with it
    assert shifted.center_at(1.0) == pytest.approx([1.0, 1.0])


def test_the_loop_thread_survives_an_exception_and_stops_cleanly(live, monkeypatch):
    calls = {"n": 0}
    real_tick = live.biped.tick

    def flaky():
        calls["n"] += 1
        if calls["n"] == 3:
            raise RuntimeError("boom")
        return real_tick()

    monkeypatch.setattr(live.biped, "tick", flaky)
    live.start()
    try:
        live.submit(edits.SetSpeed(4.0))
        live.submit(edits.Play())
        deadline = time.monotonic() + 20
        while "boom" not in last_message(live) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert last_message(live) == "simulation: RuntimeError: boom (paused: press Reset or Load)"
        assert not live.playing and live.frame().status.fault == "simulation: RuntimeError: boom"
        live.submit(edits.Play())  # refused until Reset or Load: the state may be broken
        while "first" not in last_message(live) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert last_message(live) == "stopped on an error: press Reset or Load first"
        live.submit(edits.Reset())
        live.submit(edits.Play())  # alive: it plays on after the reset
        while len(live.trace.rows) < 3 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert len(live.trace.rows) >= 3 and live.frame().status.fault == ""
    finally:
        live.stop()
    assert not any(t.name == "stepsafe-live" for t in threading.enumerate())


def test_the_default_scene_is_walked_to_its_end_without_collision(live):
    apply(live, edits.Play())
    live.advance(60.0)  # pauses itself at the end of the path
    rows = live.trace.rows
    assert live.reached_end and not live.playing
    assert not any(r.collision or r.fallen for r in rows)
    # the exact distance barrier keeps less spare room than eq. 29's containment ellipses did
    assert min(r.clearance for r in rows if r.clearance is not None) > 0.02
    assert live.trace.summary()["reached_end"]


def test_the_web_trace_is_the_play_trace_of_the_same_scene(live):
    """The live loop (tick by tick) and ``stepsafe play`` (step by step) drive the same
    deterministic biped with the same planner: their rows must be equal, barrier values and
    clearances included (solve times excluded: wall clock)."""
    from app.runs.session import Session

    apply(live, edits.Play())
    live.advance(6.0)
    web = live.trace.rows
    session = Session(default_scene(), model="mujoco", steps=len(web))
    while not session.done:
        session.step()
    assert len(web) >= 12
    # The live row of the last touchdown may lack its swing's later ticks; compare the rest.
    # Both measure the whole body (robot.clearance), so the clearances and parts are equal too.
    assert session.trace.rows[: len(web) - 1] == web[:-1]
    # not the sole-corner monitor's "points"; a swing that never came within the clearance's
    # cutoff (all of them in these 6 s) names no part, a closer one a geom body
    assert all(r.clearance_part != "points" for r in web[1:-1])
    assert all((r.clearance_part == "") == (r.clearance >= 0.3) for r in web[1:-1])


def test_a_batch_of_edits_plans_the_preview_once_and_as_from_scratch(live, monkeypatch):
    calls = []
    real = live.planner.preview
    monkeypatch.setattr(live.planner, "preview", lambda *a, **k: calls.append(a) or real(*a, **k))
    apply(
        live,
        edits.MoveObstacle(0, 1.2, 0.2),
        edits.ShapeObstacle(1, 0.4, 0.2),
        edits.SetParameters(gamma=0.4),
        edits.SetPreview(6),
    )
    assert len(calls) == 1
    batched = live.frame().preview.copy()
    live.run.refresh_preview()  # planned again from the final state alone
    assert len(batched) == 6
    again = np.array([(s.x, s.y, s.heading) for s in live.run.preview])
    assert np.array_equal(batched, again)


def test_cached_frame_parts_equal_a_capture_from_scratch(live):
    from app.web.frame import Frame

    def same(a: Frame, b: Frame) -> None:
        for name in ("path", "path_points", "footsteps", "sides", "preview", "history"):
            assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
        assert a.status == b.status

    apply(live, edits.Play())
    for edit in (
        edits.SetPath(((0.0, 0.0), (1.0, 0.2), (2.0, -0.5))),
        edits.MoveObstacle(0, 1.5, -0.6),
        edits.Reset(),
        edits.Play(),
    ):
        live.advance(1.2)
        apply(live, edit)
        cached = live.frame()
        fresh = Frame.capture(live.snapshot(), cached.version, cached.edit_stamp, cached.messages)
        same(cached, fresh)
        assert not cached.footsteps.flags.writeable  # shared by frames: read-only
