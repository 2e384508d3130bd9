"""The tick-level session, the one step driver: ticking to a touchdown is stepping, a fall is
handled in one place, an open-ended run goes past the path's end, and the web modules import
each other one way only."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest

from app.runs.session import BipedWalker, Landing, Session, StepWalker
from app.scenes.scene import load_scene
from controllers.navigation.footstep_map import Footstep
from controllers.navigation.paths import PolylinePath


def test_a_step_walker_session_records_a_touchdown_at_every_tick():
    scene = load_scene("corridor").with_(model="step", steps=6)
    stepped, ticked = Session(scene), Session(scene)
    rows = []
    while not stepped.done:
        rows.append(stepped.step())
    for row in rows:
        assert ticked.tick() == row  # the step model completes its step in one tick
    assert ticked.done and ticked.trace.rows == stepped.trace.rows


def test_ticking_a_biped_session_to_each_touchdown_gives_the_rows_of_step():
    pytest.importorskip("mujoco")
    scene = load_scene("fig8")
    stepped = Session(scene, model="mujoco", steps=5)
    while not stepped.done:
        stepped.step()
    ticked = Session(scene, model="mujoco", steps=5)
    biped = ticked.walker.biped
    dt = biped.gait.config.control_dt
    rows, ticks = [], []
    t_last = 0.0
    while not ticked.done:
        row = ticked.tick()
        if row is not None:
            rows.append(row)
            ticks.append(round((biped.time - t_last) / dt))
            t_last = biped.time
    assert rows == stepped.trace.rows and len(rows) == 5
    assert [r.step for r in rows] == [0, 1, 2, 3, 4]
    # Row 0 is the start stance (no tick); the first swing starts from standing, each later
    # one lasts about one step time.
    step_ticks = round(biped.footstep_map.step_time / dt)
    assert ticks[0] == 0 and ticks[1] >= step_ticks
    assert all(abs(n - step_ticks) <= 2 for n in ticks[2:])
    assert ticked.trace.max_motion_between_checks == stepped.trace.max_motion_between_checks
    with pytest.raises(Exception, match="the run is over"):
        ticked.tick()


def test_a_pushed_biped_falls_once_and_the_session_stops_commanding_it():
    pytest.importorskip("mujoco")
    walker = BipedWalker()
    commands = []
    real_command = walker.command
    walker.command = lambda dphi, **kw: commands.append(dphi) or real_command(dphi, **kw)
    session = Session(load_scene("fig5"), walker=walker, open_ended=True)
    while not session.done:
        row = session.tick()
        if row is not None and row.step == 2:
            walker.biped.push((0.0, 600.0, 0.0), 0.3)
    rows = session.trace.rows
    assert [r.fallen for r in rows] == [False] * (len(rows) - 1) + [True]
    last = rows[-1]
    assert last.dphi is None and last.status == "" and math.isnan(last.yaw)
    assert session.fallen and session.decision is None
    assert len(commands) == len(rows) - 1  # every touchdown but the fallen one
    # The fallen "footstep" is the pelvis, on the side of the foot that was to land.
    pelvis = walker.biped.collision_points()[-1]
    assert abs(last.x - pelvis[0]) < 0.3 and last.side != rows[-2].side


def test_a_swing_that_never_ends_is_reported_as_a_fall():
    pytest.importorskip("mujoco")
    walker = BipedWalker(max_step_time=0.1)  # shorter than any step
    session = Session(load_scene("fig8"), walker=walker, steps=10)
    rows = [session.step(), session.step()]
    assert session.done and rows[1].fallen and not rows[0].fallen
    dt = walker.biped.gait.config.control_dt
    assert 0.1 - 1e-9 < rows[1].time < 0.1 + dt + 1e-9  # the first tick past the limit


class _FallsAtThirdStep:
    """A step walker whose third step ends in a fall."""

    name = "falls"
    checks_every_tick = False

    def __init__(self, footstep_map):
        self.inner = StepWalker(footstep_map)
        self.commands = 0

    @property
    def footstep_map(self):
        return self.inner.footstep_map

    @property
    def limits(self):
        return self.inner.limits

    def reset(self, start, monitor):
        return self.inner.reset(start, monitor)

    def command(self, dphi, *, length=None, side=0.0, in_place=False):
        self.commands += 1
        self.inner.command(dphi, length=length, side=side, in_place=in_place)

    def tick(self, monitor):
        land = self.inner.tick(monitor)
        if self.commands == 3:
            return Landing(Footstep(land.footstep.x, 5.0, 0.0, "left"), math.nan, land.time, True)
        return land


def test_a_fallen_landing_ends_the_run_with_one_undecided_row():
    scene = load_scene("corridor").with_(model="step", steps=20)  # the path: y = 0
    walker = _FallsAtThirdStep(scene.footstep_map)
    session = Session(scene, walker=walker)
    while not session.done:
        session.step()
    rows = session.trace.rows
    assert len(rows) == 4 and rows[-1].fallen and walker.commands == 3
    assert rows[-1].dphi is None and rows[-1].barriers == ()
    # Cross-track error of a fallen row is measured at the fallen point itself (y = 5).
    assert abs(rows[-1].cross_track) == pytest.approx(5.0, abs=1e-6)
    assert session.trace.max_motion_between_checks is None  # checked at touchdowns only


def test_an_open_ended_run_goes_past_the_path_end_until_the_path_changes():
    scene = load_scene("corridor").with_(model="step", steps=3)
    session = Session(scene, open_ended=True)
    assert session.max_steps is None and session.duration is None
    while not session.reached_end:
        session.step()
        assert len(session.trace.rows) < 500
    n = len(session.trace.rows)
    assert n > 3 and not session.done  # neither the scene's length nor the end stops it
    session.step()
    assert session.reached_end and session.trace.reached_end
    here = session.trace.rows[-1]
    session.set_path(PolylinePath(points=((here.x, here.y), (here.x + 3.0, here.y))))
    assert not session.reached_end
    after = [session.step() for _ in range(5)]  # first the in-place step committed at the end
    assert not session.reached_end and not any(r.stop for r in after[1:])
    assert after[-1].x > here.x + 0.3  # then it walks on along the new path (in place: 0)


def test_open_ended_runs_have_no_length():
    with pytest.raises(Exception, match="an open-ended run has no length"):
        Session(load_scene("corridor"), model="step", steps=3, open_ended=True)


def _imports(path: Path) -> set[str]:
    """Every ``app.*`` module ``path`` imports, TYPE_CHECKING and function-level ones too."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
    return {m for m in out if m.startswith("app.")}


def test_no_import_cycles_between_app_modules():
    root = Path(__file__).parents[1]
    files = {
        ".".join(f.relative_to(root).with_suffix("").parts).removesuffix(".__init__"): f
        for f in (root / "app").rglob("*.py")
    }
    graph = {m: {d for d in _imports(f) if d in files and d != m} for m, f in files.items()}
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for d in sorted(graph[m]):
            assert state.get(d) != 1, "import cycle: " + " -> ".join([*path, m, d])
            if d not in state:
                visit(d, [*path, m])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])
    assert "app.web.live" not in graph["app.web.frame"] | graph["app.runs.session"]
