"""The scenario runner: shipped scenes stay collision-free, runs are deterministic, collisions
and clearances are measured correctly, and an interrupted run keeps a valid trace."""

import csv
import io
import json
import math

import numpy as np
import pytest

from app.runs.session import CollisionMonitor, Session, StepWalker, run_scenario
from app.scenes.scene import load_scene, loads_scene, shipped_scenes
from controllers.navigation.distance import distance_lower_bound, signed_distance
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle
from controllers.navigation.planner import PlannerConfig


@pytest.mark.parametrize("name", shipped_scenes())
def test_shipped_scenes_other_than_the_paper_figures_use_the_default_planner(name):
    scene = load_scene(name)
    if name.startswith("fig"):  # the paper's (gamma, c3, p, dphi_max) are written out
        return
    assert scene.planner == PlannerConfig()


@pytest.mark.parametrize("name", shipped_scenes())
def test_shipped_scene_runs_without_collision_on_the_footstep_map(name):
    trace = run_scenario(load_scene(name), model="step")
    s = trace.summary()
    assert s["collisions"] == 0
    assert s["falls"] == 0
    assert s["steps"] >= 2
    assert s["reached_end"]
    # The safety margin the planner keeps: every footstep outside the inflated obstacles.
    assert all(r.min_barrier is None or r.min_barrier >= -1e-9 for r in trace.rows)


def test_same_scene_and_seed_give_byte_identical_traces():
    scene = load_scene("crowd").with_(footstep_noise=0.01, seed=7, steps=40)
    a, b = run_scenario(scene), run_scenario(scene)
    assert a.to_csv() == b.to_csv()
    assert a.to_json() == b.to_json()
    other = run_scenario(scene.with_(seed=8))
    assert other.to_csv() != a.to_csv()  # the seed really drives the noise


def test_trace_csv_and_json_agree_and_hold_the_scene():
    trace = run_scenario(load_scene("fig7b"), model="step", steps=15)
    rows = list(csv.DictReader(io.StringIO(trace.to_csv())))
    doc = json.loads(trace.to_json())
    assert len(rows) == len(doc["rows"]) == 15
    assert doc["scene"]["name"] == "fig7b"
    assert doc["summary"]["steps"] == 15
    assert "solve_time" not in rows[0] and "solve_time" not in doc["summary"]
    for r, j in zip(rows, doc["rows"], strict=True):
        assert float(r["x"]) == j["x"] and r["side"] == j["side"]
        assert len(j["barriers"]) == 3
        if j["min_barrier"] is not None:
            assert j["min_barrier"] == min(j["barriers"])
            assert int(r["min_barrier_obstacle"]) == int(np.argmin(j["barriers"]))
    timed = json.loads(trace.to_json(timings=True))
    assert all(r["solve_time"] > 0 for r in timed["rows"])


def test_rows_follow_the_footstep_map():
    """On the step model with no noise, touchdown k+1 is the map's prediction from row k."""
    scene = load_scene("fig7a")
    trace = run_scenario(scene, model="step", steps=30)
    fmap = scene.footstep_map
    for r0, r1 in zip(trace.rows, trace.rows[1:], strict=False):
        step = Footstep(r0.x, r0.y, r0.heading, r0.side)
        # an in-place step carries the heading change of a "turn_in_place" fallback
        nxt = fmap.turn_in_place(step, r0.dphi) if r0.stop else fmap.next(step, r0.dphi)
        assert (r1.x, r1.y, r1.side) == pytest.approx((nxt.x, nxt.y, nxt.side), abs=1e-12)
        assert r1.time == pytest.approx(r0.time + fmap.step_time)


def test_signed_distance_matches_brute_force():
    rng = np.random.default_rng(0)
    for _ in range(20):
        c = tuple(rng.uniform(-2, 2, 2))
        axes = tuple(rng.uniform(0.1, 1.5, 2))
        yaw = float(rng.uniform(-3, 3))
        e = Ellipse(c, axes, yaw)
        boundary = e.sample(20000)
        pts = rng.uniform(-4, 4, (30, 2))
        brute = np.min(np.linalg.norm(pts[:, None] - boundary[None], axis=2), axis=1)
        sign = np.where(e.contains(pts), -1.0, 1.0)
        got = signed_distance(pts, c, axes, yaw)
        np.testing.assert_allclose(got, sign * brute, atol=2e-3 * max(axes))
        assert np.all(distance_lower_bound(pts, c, axes) <= got + 1e-12)


def test_collision_monitor_uses_the_obstacle_pose_at_each_time():
    moving = Obstacle(Ellipse((0.0, 2.0), (0.3, 0.3)), ConstantVelocity((0.0, -1.0)))
    monitor = CollisionMonitor((moving,))
    monitor.observe(np.array([[0.0, 0.0]]), 0.0)
    assert not monitor.collision and monitor.clearance == pytest.approx(1.7)
    monitor.observe(np.array([[0.0, 0.0]]), 2.0)  # the obstacle has arrived
    assert monitor.collision and monitor.clearance == pytest.approx(-0.3, abs=1e-6)
    monitor.start_swing()
    assert not monitor.collision and math.isinf(monitor.clearance)


class _Blind:
    """A walker that ignores the planner and walks straight (to provoke a collision)."""

    name = "blind"

    def __init__(self):
        self.inner = StepWalker(FootstepMap())

    @property
    def footstep_map(self):
        return self.inner.footstep_map

    @property
    def limits(self):
        return self.inner.limits

    def reset(self, start, monitor):
        return self.inner.reset(start, monitor)

    checks_every_tick = False

    def command(self, dphi, *, length=None, side=0.0, in_place=False):
        self.inner.command(0.0)

    def tick(self, monitor):
        return self.inner.tick(monitor)


def test_a_footstep_inside_an_uninflated_obstacle_counts_as_a_collision():
    scene = loads_scene(
        'steps = 30\n[robot]\ny = 0.1\n[path]\nkind = "line"\n'
        "[[obstacles]]\ncenter = [1.5, 0.1]\nsemi_axes = [0.3, 0.3]\n"
    )
    trace = run_scenario(scene, walker=_Blind())
    hits = [r for r in trace.rows if r.collision]
    assert len(hits) >= 3
    for r in trace.rows:
        # the sole (0.24 x 0.13 m, along the heading) overlaps the 0.3 m disc: a collision; the
        # swing foot's path into the footstep may add some
        c, s = math.cos(r.heading), math.sin(r.heading)
        dx, dy = 1.5 - r.x, 0.1 - r.y
        local = np.clip([c * dx + s * dy, -s * dx + c * dy], [-0.12, -0.065], [0.12, 0.065])
        sole = math.hypot(c * dx + s * dy - local[0], -s * dx + c * dy - local[1]) < 0.3
        if sole:
            assert r.collision and r.clearance < 0.0
        elif r.collision:
            assert r.clearance_part == "swing"
    assert trace.summary()["collisions"] == len(hits)
    assert trace.model == "blind"
    assert trace.summary()["min_clearance_m"] < 0


def test_interrupted_run_keeps_complete_rows():
    scene = load_scene("fig5").with_(model="step")
    seen = []

    def stop_after_five(row):
        seen.append(row)
        if len(seen) == 5:
            raise KeyboardInterrupt

    trace = run_scenario(scene, on_step=stop_after_five)
    assert trace.interrupted and len(trace.rows) == 5
    doc = json.loads(trace.to_json())
    assert doc["summary"]["interrupted"] is True and len(doc["rows"]) == 5
    assert len(list(csv.DictReader(io.StringIO(trace.to_csv())))) == 5


def test_session_is_steppable_and_stops_at_its_length():
    session = Session(load_scene("corridor"), model="step", steps=4)
    rows = []
    while not session.done:
        rows.append(session.step())
    assert [r.step for r in rows] == [0, 1, 2, 3]
    with pytest.raises(Exception, match="the run is over"):
        session.step()


def test_duration_limits_simulated_time():
    scene = load_scene("fig5").with_(model="step", duration=3.0)
    trace = run_scenario(scene)
    times = [r.time for r in trace.rows]
    assert times[-1] >= 3.0 and times[-2] < 3.0
