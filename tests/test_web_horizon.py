"""The web app shows the horizon planner: the committed plan and its backup in the preview, the
planner's state in a banner with its reason, the inflation's parts, the walker's limits, and a
fixed step length held to those limits."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import pytest
import viser
from viser._gui_handles import GuiEvent

from app.scenes.scene import loads_scene
from app.web import edits
from app.web.frame import Frame
from app.web.gui import WebApp
from app.web.inputs import default_scene
from app.web.live import LiveSession
from app.web.planner_fields import planner_fields
from app.web.scene_view import _Batch
from app.web.status import inflation_text, state_markdown
from controllers.errors import ParameterError
from controllers.navigation.config import HORIZON_GAMMA, PAPER_GAMMA, PlannerConfig
from controllers.navigation.footstep_map import Footstep
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle
from controllers.results import PlannerState, Status

WALL = """
name = "wall"
model = "mujoco"
steps = 60
[robot]
x = 0.0
y = 0.0
heading = 0.0
side = "left"
[path]
kind = "line"
x_start = 0.0
x_end = 4.0
[[obstacles]]
name = "wall"
center = [1.0, 0.0]
semi_axes = [0.15, 3.0]
"""

BANNERS = {
    "tracking": "planner **tracking**: following the path",
    "evading": "planner **evading**: an obstacle constrains the plan",
    "blocked": "planner **BLOCKED**: no safe progress within the horizon; holding a safe stance",
    "unavoidable": "planner **UNAVOIDABLE**: no safe first step; taking the step that maximizes "
    "the time to collision",
}


@dataclass(frozen=True)
class Future(PlannerConfig):
    """A config with the horizon planner's fields, to show the panel follows the config."""

    mode: Literal["horizon", "paper"] = "horizon"
    horizon: int = 6
    speed_uncertainty: float = 0.05
    step_length: float | None = None


@pytest.fixture
def served():
    """Server + session + one tab's panel, no threads: the test pumps and renders itself."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    live = LiveSession(default_scene(), preview=8)
    app = WebApp(server, live)
    tab = app.open_tab("t", server.gui, server.scene)
    yield live, app, tab
    server.stop()


def pump(live: LiveSession, app: WebApp) -> None:
    live.apply_pending()
    app.render(live.frame())


def enter(tab, form: str) -> None:
    handle = tab.ui.forms[form]
    for cb in handle._submit_cb:
        cb(GuiEvent(client=None, client_id=None, target=handle))


def last_message(live: LiveSession) -> str:
    messages = live.frame().messages
    return messages[-1][2] if messages else ""


def line(n: int, x0: float, y: float = 0.0) -> tuple[Footstep, ...]:
    """``n`` footsteps 0.1 m apart along x from ``x0``, sides alternating."""
    sides = ("right", "left")
    return tuple(Footstep(x0 + 0.1 * (i + 1), y, 0.0, sides[i % 2]) for i in range(n))


# --- the planner state banner -------------------------------------------------------------------


def test_the_banner_names_each_state_and_its_reason(served):
    live, _, _ = served
    status = live.frame().status
    assert status.planner_state == "tracking"  # the default scene's first step is free
    for state, text in BANNERS.items():
        assert state_markdown(dataclasses.replace(status, planner_state=state)) == text
    assert state_markdown(dataclasses.replace(status, planner_state="")) == ""  # fallen


def test_the_banner_shows_what_the_planner_reports_at_each_touchdown(served):
    """A walled-off path, the planner's decisions marked with each state in turn: each
    touchdown's frame shows that state's banner and table row."""
    live, app, tab = served
    live.submit(edits.LoadScene(loads_scene(WALL, source="wall")))
    pump(live, app)
    planner = live.planner
    decide = planner.decide
    status_of = {PlannerState.BLOCKED: Status.BLOCKED, PlannerState.UNAVOIDABLE: Status.UNAVOIDABLE}
    now = [PlannerState.TRACKING]  # the state the next decisions report

    def marking(step, time):
        dec = decide(step, time)
        return dataclasses.replace(dec, state=now[0], status=status_of.get(now[0], dec.status))

    planner.decide = marking  # the instance's: the session calls planner.decide
    for state in (PlannerState.EVADING, PlannerState.BLOCKED, PlannerState.UNAVOIDABLE):
        now[0] = state
        live.submit(edits.SingleStep())
        live.apply_pending()
        live.advance(1.0)
        app.render(live.frame())
        assert live.decision.state == state
        assert tab.ui.state_md.content == BANNERS[state.value]
        assert f"| planner | {state.value} |" in tab.ui.status_md.content
        if state in status_of:  # the planner's answer, not a failed program
            assert "INFEASIBLE" not in tab.ui.alert_md.content
    # (the real planner already evaded the wall at the first touchdown: evading counts it too)
    assert tab.ui.counter_md.content.endswith("blocked 1, unavoidable 1")
    assert live.trace.rows[-1].planner_state == "unavoidable"
    assert live.trace.rows[-1].status == "unavoidable"


def test_a_path_through_a_wall_is_reported_blocked(served):
    live, app, tab = served
    # the step model: a wall 6 m wide across the path blocks it within the horizon's reach (on
    # the step model 13 steps evading along it, then blocked, holding 0.3 m before it)
    live.submit(edits.LoadScene(loads_scene(WALL.replace('"mujoco"', '"step"'), source="wall")))
    live.submit(edits.Play())
    pump(live, app)
    live.advance(35.0)  # with the 0.39 s gait's limits still evading at 20 s, blocked by 35 s
    app.render(live.frame())
    assert live.decision.state == PlannerState.BLOCKED
    assert tab.ui.state_md.content == BANNERS["blocked"]
    assert not any(r.collision for r in live.trace.rows)  # it held a safe stance


def test_the_status_shows_the_inflations_parts(served):
    live, app, tab = served
    pump(live, app)
    inf = live.planner.inflation
    total = inf.footprint + inf.map_error + inf.margin  # what every footstep keeps clear
    row = next(r for r in tab.ui.status_md.content.splitlines() if "inflation" in r)
    assert row == (
        f"| inflation [m] | footprint {inf.footprint:.3g} + map error {inf.map_error:.3g} + "
        f"margin 0 = {total:.3g}; + centre offset {inf.centre_offset:.3g}, motion "
        f"{inf.motion:.3g} where they apply |"
    )
    assert inf.motion > 0  # the default scene's crossing obstacle moves
    # parts that do not add up to the total (another inflation model): all listed, then it
    odd = (("footprint", 0.1), ("swing", 0.05), ("total", 0.2))
    assert inflation_text(odd) == "footprint 0.1, swing 0.05; total 0.2"


# --- the committed horizon in the preview -------------------------------------------------------


def test_a_decision_with_a_plan_is_drawn_with_its_backup(served):
    live, app, _ = served
    run = live.run
    dec = live.decision
    plan = (dec.next_step, *line(4, dec.next_step.x, dec.next_step.y))
    backup = (dec.next_step, *line(2, dec.next_step.x, dec.next_step.y + 0.3))
    run.session.decision = dataclasses.replace(dec, plan=plan, backup=backup)
    run.refresh_preview(replan=False)  # as at the touchdown that decided it
    frame = Frame.capture(run.snapshot(lagging=False, edits_done=0), 99, None, ())
    app.render(frame)
    view = app.view
    assert view._preview.count == len(plan) and view._backup.count == len(backup)
    drawn = np.asarray(view._preview._handle.batched_positions)[:, :2]
    assert drawn == pytest.approx(np.array([(s.x, s.y) for s in plan]), abs=1e-6)
    drawn = np.asarray(view._backup._handle.batched_positions)[:, :2]
    assert drawn == pytest.approx(np.array([(s.x, s.y) for s in backup]), abs=1e-6)
    # no plan (a one-step decision): the rollout of preview_n steps again, and no backup
    run.session.decision = dataclasses.replace(dec, plan=(), backup=())
    run.refresh_preview(replan=False)
    app.render(Frame.capture(run.snapshot(lagging=False, edits_done=0), 100, None, ()))
    assert view._preview.count == 8 and view._backup.count == 0
    assert not view._backup._handle.visible


def test_after_an_edit_the_horizon_is_planned_again_from_the_committed_step(served):
    live, app, _ = served
    run = live.run
    dec = live.decision
    plan = (dec.next_step, *line(4, dec.next_step.x, dec.next_step.y + 0.5))
    backup = line(2, dec.next_step.x, -0.3)
    run.session.decision = dataclasses.replace(dec, plan=plan, backup=backup)
    live.submit(edits.MoveObstacle(0, 2.0, 1.2))
    pump(live, app)
    f = live.frame()
    # the committed step stands; the rest follows the edited scene, as long as the horizon
    assert len(f.preview) == len(plan)
    assert f.preview[0] == pytest.approx([dec.next_step.x, dec.next_step.y, dec.next_step.heading])
    later = live.planner.preview(dec.next_step, live.run.session.landing.time + 0.45, 4)
    assert f.preview[1:] == pytest.approx(np.array([(s.x, s.y, s.heading) for s in later]))
    assert f.backup == pytest.approx(np.array([(s.x, s.y, s.heading) for s in backup]))


class _Handle:
    def __init__(self) -> None:
        self.assigned: list[str] = []

    def __setattr__(self, name, value) -> None:
        if name != "assigned":
            self.assigned.append(name)
        object.__setattr__(self, name, value)


class _Scene:
    def __init__(self) -> None:
        self.created = 0
        self.handle = _Handle()

    def add_batched_meshes_trimesh(self, *_, **__):
        self.created += 1
        return self.handle


def test_footstep_batches_are_created_once_and_sent_only_when_they_change():
    scene = _Scene()
    batch = _Batch(scene, "/preview", mesh=None, lift=0.006)
    poses = np.array([(0.1, 0.0, 0.0), (0.2, 0.1, 0.1)])
    batch.set(poses)
    batch.set(poses.copy())  # the same footsteps: nothing sent
    assert scene.created == 1 and scene.handle.assigned == []
    batch.set(poses[:1])
    assert scene.created == 1
    assert scene.handle.assigned == ["batched_positions", "batched_wxyzs", "visible"]
    batch.set(np.zeros((0, 3)))
    assert scene.handle.assigned[-1] == "visible" and scene.handle.visible is False


# --- the walker's limits and the fixed step length ----------------------------------------------


def test_the_panel_shows_the_walkers_limits(served):
    live, app, tab = served
    pump(live, app)
    assert live.run.limits == StepLimits()  # the biped publishes the measured defaults
    assert tab.ui.limits_md.content == (
        "**Walker limits**: turn |dphi| <= 0.3 rad up to 0.1 m steps, 0.1 rad at 0.145 m; "
        "step length [-0.07, 0.145] m, changing <= 0.06 m per step; side step |s| <= 0.08 m "
        "at |length| <= 0.08 m after a step no longer; a step's turn limit binds the 2 turns "
        "before it"
    )


STEP_REFUSED = (
    "PlannerConfig.step_length = {!r}: outside the walker's [min_length, max_length] = "
    "[-0.07, 0.145] m"
)


@pytest.mark.parametrize("length", [0.3, 0.1451])
def test_a_fixed_step_length_outside_the_walkers_range_is_refused(length):
    with pytest.raises(ParameterError) as err:
        StepLimits().admit(PlannerConfig(mode="paper", step_length=length, dphi_max=0.1))
    assert str(err.value) == STEP_REFUSED.format(length)
    for ok in (None, 0.145, 0.05):
        StepLimits().admit(PlannerConfig(mode="paper", step_length=ok, dphi_max=0.1))


@pytest.mark.parametrize("length", [0.0, -0.05])
def test_a_fixed_step_length_walks_forward(length):
    with pytest.raises(ParameterError) as err:
        PlannerConfig(mode="paper", step_length=length)
    assert str(err.value) == f"PlannerConfig.step_length = {length!r}: must be in (0, 10]"


def test_a_step_length_edit_passes_the_same_validation_and_keeps_the_last_good_state():
    scene = default_scene()
    horizon = LiveSession(scene, preview=2)  # the horizon planner chooses its own lengths
    horizon.submit(edits.SetParameters(step_length=0.1))
    horizon.apply_pending()
    assert horizon.planner.config.step_length is None
    assert horizon.frame().messages[-1][2] == (
        "PlannerConfig.step_length = 0.1: fixes the paper mode's step length; the horizon "
        'planner chooses its own (set mode = "paper")'
    )
    live = LiveSession(scene.with_(planner=dataclasses.replace(scene.planner, mode="paper")))
    for length in (0.1, 0.3, math.inf, "0.1"):
        live.submit(edits.SetParameters(step_length=length))
        live.apply_pending()
    assert live.planner.config.step_length == 0.1  # the last good value
    messages = [m[2] for m in live.frame().messages[-3:]]
    assert messages == [
        STEP_REFUSED.format(0.3),
        "step_length = inf: must be a finite number",
        "step_length = '0.1': must be a finite number",
    ]
    live.submit(edits.SetParameters(step_length=None))  # back to the walker's nominal step
    live.apply_pending()
    assert live.planner.config.step_length is None


def test_a_typed_step_length_beyond_the_walker_is_refused_and_reverts(served):
    live, app, tab = served
    pump(live, app)
    tab.ui.fields["step_length"].value = "0.3"
    enter(tab, "planner")
    pump(live, app)
    assert tab.toasts[-1] == (  # the default scene runs the horizon planner
        "warning",
        "PlannerConfig.step_length = 0.3: fixes the paper mode's step length; the horizon "
        'planner chooses its own (set mode = "paper")',
    )
    assert tab.ui.fields["step_length"].value == ""  # the nominal step, as before
    assert live.planner.config.step_length is None


# --- the planner panel follows the config -------------------------------------------------------


def test_the_planner_fields_follow_the_config_new_fields_included():
    by_name = {f.name: f for f in planner_fields(Future)}
    assert set(by_name) == {f.name for f in dataclasses.fields(Future)}
    assert by_name["mode"].kind == "choice" and by_name["mode"].options == ("horizon", "paper")
    assert by_name["barrier"].options == ("distance", "containment")
    assert by_name["horizon"].kind == "int" and by_name["relinearize"].kind == "int"
    length = by_name["step_length"]
    assert (length.kind, length.optional, length.label) == (
        "float",
        True,
        "step_length [m] (empty: nominal)",
    )
    assert length.parse("  ") is None and length.parse("0.12") == 0.12
    assert length.format(None) == "" and length.format(0.12) == "0.12"
    with pytest.raises(ParameterError, match=r"^horizon \[steps\] = '4.5': must be a whole"):
        by_name["horizon"].parse("4.5")
    with pytest.raises(ParameterError, match=r"^horizon \[steps\] = '': not a number$"):
        by_name["horizon"].parse("")
    with pytest.raises(ParameterError, match=r"^mode = 'fast': expected one of horizon, paper$"):
        by_name["mode"].parse("fast")
    new = edits.SetParameters(mode="paper", horizon=8).config(Future(), StepLimits())
    assert (new.mode, new.horizon) == ("paper", 8)
    with pytest.raises(edits.EditError, match=r"^horizon = 8.0: must be a whole number$"):
        edits.SetParameters(horizon=8.0).config(Future())


def test_a_mode_switch_brings_its_default_gamma_unless_the_user_set_one():
    paper = edits.SetParameters(mode="paper").config(Future(), StepLimits())
    assert (paper.mode, paper.gamma) == ("paper", PAPER_GAMMA)
    back = edits.SetParameters(mode="horizon").config(paper, StepLimits())
    assert (back.mode, back.gamma) == ("horizon", HORIZON_GAMMA)
    mine = edits.SetParameters(gamma=0.45).config(Future(), StepLimits())
    assert edits.SetParameters(mode="paper").config(mine, StepLimits()).gamma == 0.45
    both = edits.SetParameters(mode="paper", gamma=0.8).config(Future(), StepLimits())
    assert both.gamma == 0.8


def test_choices_apply_with_the_form_and_bad_ones_are_refused(served):
    live, app, tab = served
    pump(live, app)
    assert tab.ui.fields["barrier"].value == "distance"
    tab.ui.fields["barrier"].value = "containment"
    assert live._edits.empty()  # choosing applies nothing until the form commits
    enter(tab, "planner")
    pump(live, app)
    assert live.planner.config.barrier == "containment"
    for bad, message in (
        (
            edits.SetParameters(barrier="nope"),
            "PlannerConfig.barrier = 'nope': 'distance' or 'containment'",
        ),
        (edits.SetParameters(barrier=3), "barrier = 3: expected one of distance, containment"),
        (edits.SetParameters(speed=1.0), "planner: no parameter 'speed'"),
    ):
        live.submit(bad)
        live.apply_pending()
        assert last_message(live) == message
    assert live.planner.config.barrier == "containment"


# --- edit latency: a drag does not rebuild the whole-body clearance model ----------------------


def test_moving_obstacles_measures_as_a_rebuilt_model_would():
    """The whole-body clearance moves its prisms for a drag or a new velocity (same shapes)
    instead of compiling its model again; what it measures then equals a model built for the
    moved obstacles (every pair measured); a new shape rebuilds."""
    from robot.biped import Biped
    from robot.clearance import WholeBodyClearance
    from robot.mjcf import model_path

    start = (
        Obstacle(Ellipse((1.0, 0.6), (0.3, 0.2), 0.4)),
        Obstacle(Ellipse((2.0, -0.8), (0.25, 0.25)), motion=ConstantVelocity((0.0, 0.1))),
    )
    moved = (
        Obstacle(Ellipse((0.7, 0.45), (0.3, 0.2), -1.1)),
        Obstacle(Ellipse((1.2, -0.5), (0.25, 0.25)), motion=ConstantVelocity((-0.2, 0.05))),
    )
    biped = Biped()
    biped.reset()
    qpos = biped.data.qpos.copy()
    body = WholeBodyClearance(model_path(), start)
    model = body.model
    body.set_obstacles(moved)
    assert body.model is model  # not compiled again
    fresh = WholeBodyClearance(model_path(), moved)
    for t in (0.0, 1.3):
        got, want = body.measure_all(qpos, t), fresh.measure_all(qpos, t)
        assert got[1:] == want[1:] and got[0] == pytest.approx(want[0], abs=1e-9)
    body.set_obstacles((moved[0], replace(moved[1], ellipse=Ellipse((1.2, -0.5), (0.4, 0.25)))))
    assert body.model is not model  # a new shape: a new model
