"""Every live edit is bounded: the values the issue found accepted (or fatal) are refused with
one line and change nothing; frames stay small whatever the path; the websocket door refuses
values of the wrong kind for every input."""

from __future__ import annotations

import math

import numpy as np
import pytest
import viser

from app.web import edits
from app.web.frame import MAX_PATH_SAMPLES, path_samples
from app.web.gui import WebApp
from app.web.inputs import default_scene, parse_points
from app.web.intake import gui_value_problem, message_problem
from app.web.live import LiveSession


@pytest.fixture
def live():
    return LiveSession(default_scene(), preview=4)


def state(live: LiveSession) -> tuple:
    p = live.planner
    return (p.obstacles, p.path, p.config, live.speed, live.preview_n)


def refused(live: LiveSession, edit: edits.Edit) -> str:
    """Apply ``edit``; it must change nothing and cause no fault. Returns its message."""
    before = state(live)
    live.submit(edit)
    live.apply_pending()
    assert state(live) == before
    assert live.supervisor.fault is None
    return live.frame().messages[-1][2]


def points(text: str) -> edits.SetPath:
    return edits.SetPath(parse_points(text))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (points("0,0; 1e9,0"), "path: points[1][0] = 1000000000.0: must be <= 10000"),
        (points("1e308,0; -1e308,0"), "path: points[0][0] = 1e+308: must be <= 10000"),
        (points("-1e5,0; 1e5,0"), "path: points[0][0] = -100000.0: must be >= -10000"),
        (points("0,0; 20000,0"), "path: points[1][0] = 20000.0: must be <= 10000"),
        (points("-1e4,0; 1e4,0"), "path: length = 20000: must be <= 1000 m"),
        (points("0,0; 1e400,0"), "path: points must be finite numbers"),
        (
            edits.SetParameters(dphi_max=1e308),
            "PlannerConfig.dphi_max = 1e+308: must be in (0, 3.2]",
        ),
        (
            edits.SetParameters(dphi_max=0.5),
            "PlannerConfig.dphi_max = 0.5: exceeds the walker's max_turn = 0.3",
        ),
        (edits.SetParameters(p=9.2e18), "PlannerConfig.p = 9.2e+18: must be in [0.001, 1e+08]"),
        (edits.SetParameters(gamma=math.nan), "gamma = nan: must be a finite number"),
        (edits.SetVelocity(1, 99.0, 0.0), 'obstacle "crossing": speed = 99: must be <= 10 m/s'),
        (
            edits.ShapeObstacle(1, 50.0, 0.3),
            'obstacle "crossing": semi-axes = (50.0, 0.3): must be <= 10 m',
        ),
        (
            edits.ShapeObstacle(1, 1e308, 0.3),
            'obstacle "crossing": semi_axes[0] = 1e+308: must be <= 10000',
        ),
        (
            edits.MoveObstacle(1, 2.0, 1.0, 1e308),
            'obstacle "crossing": yaw = 1e+308: must be <= 1000',
        ),
        (edits.AddObstacle(True, 2.0), "obstacle x, y = True: must be a finite number"),
        (edits.SetPreview(True), "preview = True: must be an integer in [0, 40]"),
        (edits.DeleteObstacle(10**30), "obstacle 1000000000000000000000000000000: no such ..."),
    ],
)
def test_unbounded_edits_are_refused_in_one_line(live, edit, message):
    text = refused(live, edit)
    assert text == message or (message.endswith("...") and text.startswith(message[:-3]))


def test_a_path_of_ten_thousand_points_is_the_most_a_scene_holds(live):
    text = "; ".join(f"{0.01 * i:.2f}, 0" for i in range(10_001))
    with pytest.raises(edits.EditError, match="path points: more than 10000 points"):
        parse_points(text)
    many = tuple((0.01 * i, 0.0) for i in range(10_001))
    assert refused(live, edits.SetPath(many)) == "path: 10001 points: at most 10000 allowed"


def test_frames_sample_any_path_at_most_max_samples_times(live):
    assert path_samples(1e6) == MAX_PATH_SAMPLES and path_samples(1.0) == 64
    assert path_samples(math.inf) == 200 and path_samples(None) == 200
    live.submit(edits.SetPath(((0.0, 0.0), (700.0, 0.0), (700.0, 290.0))))  # 990 m
    live.apply_pending()
    assert live.planner.path.length == pytest.approx(990.0)
    assert len(live.frame().path) == MAX_PATH_SAMPLES  # ~190 kB, not 19,800 samples


def test_gui_inputs_of_the_wrong_kind_are_refused_at_the_door():
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        live = LiveSession(default_scene(), preview=2)
        web = WebApp(server, live)
        ui = web.open_tab("tab", server.gui, server.scene).ui  # a tab's panel, as on connect
        gamma, p, vx = ui.fields["gamma"], ui.fields["p"], ui.fields["vx"]
        upload = {"name": "x.toml", "content": b"x"}
        # Typed values are text (parsed on commit by app.web.inputs.parse_number): the door
        # refuses anything else, and over-long text.
        cases = [
            (gamma, 1e308, f"{gamma.label} = 1e+308: expected a string"),
            (gamma, True, f"{gamma.label} = True: expected a string"),
            (p, math.nan, f"{p.label} = nan: expected a string"),
            (p, 10**400, f"{p.label} = 1000000000000000000000000000000000000...: expected a ..."),
            (vx, [1.0] * 10_000, f"{vx.label} = <list of 10000 items>: expected a string"),
            (vx, {"x": 1}, f"{vx.label} = {{'x': 1}}: expected a string"),
            (gamma, "x" * 500_000, f"{gamma.label} = <text of 500000 characters>: ..."),
            (ui.picker, "../../etc/passwd", "Scene = '../../etc/passwd': expected one of ..."),
            (ui.picker, upload, "Scene = {'name': 'x.toml', 'content': b'x'}: expected a ..."),
            (ui.points, "x" * 500_000, "Points x, y; ... = <text of 500000 characters>: ..."),
            (ui.spline, "yes", "Spline = 'yes': expected true or false"),
            (ui.play, None, "Play = None: expected true or false"),
        ]
        for handle, value, message in cases:
            text = gui_value_problem(handle, {"value": value})
            assert text is not None, (handle.label, value)
            assert text == message or text.startswith(message.removesuffix("...")), text
        assert gui_value_problem(gamma, {"value": "0.5"}) is None
        assert gui_value_problem(ui.picker, {"value": "fig8"}) is None
        assert gui_value_problem(gamma, {"min": 0.0}) == (
            f"{gamma.label}: only its value may be set (got {{'min': 0.0}})"
        )
    finally:
        server.stop()


def test_gizmo_poses_and_click_rays_must_be_finite_numbers():
    from viser import _messages as m

    def gizmo(wxyz, position):
        return m.TransformControlsUpdateMessage(name="/obstacles/0", wxyz=wxyz, position=position)

    assert message_problem(gizmo((1.0, 0, 0, 0), (1.0, 2.0, 0.0)), lambda _: None) is None
    bad = message_problem(gizmo((1.0, 0, 0, 0), (np.inf, 0.0, 0.0)), lambda _: None)
    assert (
        bad == "gizmo '/obstacles/0' pose = ((1.0, 0, 0, 0), (inf, 0.0, 0.0)): "
        "expected 4 and 3 finite numbers"
    )
    ray = m.ScenePointerMessage(
        "click", (0.0, 0.0, math.nan), (0.0, 0.0, -1.0), ((0.5, 0.5),), None
    )
    assert message_problem(ray, lambda _: None).startswith("click ray = ")


def test_picker_values_not_listed_are_one_line_and_load_nothing():
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        live = LiveSession(default_scene(), preview=2)
        web = WebApp(server, live)
        tab = web.open_tab("tab", server.gui, server.scene)
        tab.ui.picker.value = "../../etc/passwd"  # as if a client had set it past the door
        for cb in tab.ui.load._impl.update_cb:
            from viser._gui_handles import GuiEvent

            cb(GuiEvent(client=None, client_id=None, target=tab.ui.load))
        live.apply_pending()
        assert tab.toasts[-1] == (
            "warning",
            "scene = '../../etc/passwd': expected one of the listed scenes",
        )
        assert live.scene.name == "playground" and live.supervisor.fault is None
    finally:
        server.stop()
