"""The paper's scenes for a few steps on the MuJoCo biped: no collision, no fall, and the
collision check really runs at every simulation tick."""

import itertools
import json

import pytest

from app.runs.session import BipedWalker, CollisionMonitor, Session, run_scenario
from app.scenes.scene import load_scene

pytest.importorskip("mujoco")


class CountingMonitor(CollisionMonitor):
    def __init__(self, obstacles):
        super().__init__(obstacles)
        self.calls = 0

    def observe(self, points, t):
        self.calls += 1
        assert points.shape == (9, 2)
        super().observe(points, t)


@pytest.mark.parametrize("name", ["fig5", "fig7a", "fig7b", "fig8"])
def test_paper_scene_on_the_biped(name):
    trace = run_scenario(load_scene(name), model="mujoco", steps=12)
    s = trace.summary()
    assert s["steps"] == 12 and s["falls"] == 0 and s["collisions"] == 0
    # Points move in near-straight lines between 10 ms checks: with a clearance above half the
    # largest motion between checks, no point can have dipped into an obstacle in between.
    motion = s["max_motion_between_checks_m"]
    assert 0.0 < motion < 0.05
    assert s["min_clearance_m"] is None or s["min_clearance_m"] > motion / 2
    assert all(r.status == "optimal" or r.fallback != "" for r in trace.rows)
    times = [r.time for r in trace.rows]
    assert all(b > a for a, b in itertools.pairwise(times))


def test_biped_walker_checks_every_tick():
    walker = BipedWalker()
    scene = load_scene("fig8")
    monitor = CountingMonitor(scene.obstacles)
    walker.reset(scene.start, monitor)
    t0 = walker.biped.time
    walker.command(0.0)
    while (landing := walker.tick(monitor)) is None:
        pass
    ticks = round((landing.time - t0) / walker.biped.gait.config.control_dt)
    assert monitor.calls == 1 + ticks and ticks > 10


def test_biped_runs_are_byte_identical():
    scene = load_scene("fig8")
    a = run_scenario(scene, model="mujoco", steps=8)
    b = run_scenario(scene, model="mujoco", steps=8)
    assert a.to_csv() == b.to_csv() and a.to_json() == b.to_json()


def test_a_fall_ends_the_run_with_a_fallen_row():
    walker = BipedWalker()
    session = Session(load_scene("fig5"), walker=walker, steps=30)
    while not session.done:
        row = session.step()
        if row.step == 3:  # a hard sideways shove during the next swing
            walker.biped.push((0.0, 600.0, 0.0), 0.3)
    last = session.trace.rows[-1]
    assert last.fallen and last.dphi is None and last.status == ""
    assert not any(r.fallen for r in session.trace.rows[:-1])
    s = session.trace.summary()
    assert s["falls"] == 1 and s["steps"] < 30 and not s["reached_end"]
    json.loads(session.trace.to_json())  # still valid JSON (no NaN)
