"""Scene files: loading, exact error messages, TOML round trip, and a fuzzed loader."""

import math
import os
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.scenes.scene import (
    MAX_SCENE_BYTES,
    dump_scene,
    load_scene,
    loads_scene,
    shipped_scenes,
)
from app.scenes.schema import SceneError
from controllers.navigation.obstacles import ConstantVelocity, Waypoints
from controllers.navigation.paths import FunctionPath, PolylinePath

BASE = """\
steps = 10
[path]
kind = "line"
"""


def error_of(text: str, source: str = "bad.toml") -> str:
    with pytest.raises(SceneError) as info:
        loads_scene(text, source=source)
    return str(info.value)


def test_every_shipped_scene_loads_and_round_trips():
    names = shipped_scenes()
    assert {"fig5", "fig7a", "fig7b", "fig8", "corridor", "crowd", "narrow_passage"} <= set(names)
    assert {"loop", "drawn_path"} <= set(names)
    for name in names:
        scene = load_scene(name)
        text = dump_scene(scene)
        assert loads_scene(text, source="dumped.toml") == scene
        assert dump_scene(loads_scene(text)) == text


def test_shipped_scenes_cover_every_feature():
    scenes = {n: load_scene(n) for n in shipped_scenes()}
    motions = {type(o.motion) for s in scenes.values() for o in s.obstacles}
    assert {ConstantVelocity, Waypoints} <= motions
    assert any(isinstance(s.path, PolylinePath) and s.path.closed for s in scenes.values())
    assert any(isinstance(s.path, PolylinePath) and not s.path.closed for s in scenes.values())
    assert scenes["fig5"].path == FunctionPath(
        kind="sine", amplitude=0.5, wavelength=4.0, x_end=8.0
    )
    assert scenes["fig5"].obstacles == ()


def test_missing_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SceneError) as info:
        load_scene("nope.toml")
    assert str(info.value) == "nope.toml: no such file"


def test_directory_is_not_a_scene(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d").mkdir()
    with pytest.raises(SceneError) as info:
        load_scene("d")
    assert str(info.value) == "d: is a directory, not a scene file"


def test_only_regular_files_are_read(tmp_path, monkeypatch):
    """A device or a FIFO may never end (``/dev/zero`` grew to 2 GB); neither is opened for
    reading past a check of the opened descriptor."""
    monkeypatch.chdir(tmp_path)
    os.mkfifo("pipe.toml")
    for name in ("/dev/zero", "pipe.toml"):
        with pytest.raises(SceneError) as info:
            load_scene(name)
        assert str(info.value) == f"{name}: cannot read: not a regular file"


def test_large_files_are_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("big.toml").write_text(BASE + "#" * MAX_SCENE_BYTES)
    with pytest.raises(SceneError) as info:
        load_scene("big.toml")
    assert str(info.value) == f"big.toml: too large (more than {MAX_SCENE_BYTES} bytes)"
    assert error_of("#" * (MAX_SCENE_BYTES + 1)).startswith("bad.toml: too large (")


NESTED_TOO_DEEPLY = "bad.toml: invalid TOML: arrays or tables nested too deeply"


@pytest.mark.parametrize(
    ("depth", "array", "table"),
    [
        (
            300,  # parses; the message printer must not recurse 300 levels
            "bad.toml: path.x_end = [[[[[[[[[...]]]]]]]]]: must be a number, not an array",
            "bad.toml: path.x_end = {a = {a = {a = {a = {a = {a = {a = {a = {a = ...}}}}}}}}}: "
            "must be a number, not a table",
        ),
        (600, NESTED_TOO_DEEPLY, NESTED_TOO_DEEPLY),  # tomllib: RecursionError past ~490
        (5000, NESTED_TOO_DEEPLY, NESTED_TOO_DEEPLY),
    ],
)
def test_deep_nesting_is_one_line(depth, array, table):
    assert error_of(BASE + "x_end = " + "[" * depth + "]" * depth) == array
    assert error_of(BASE + "x_end = " + "{a = " * depth + "1" + "}" * depth) == table


def test_malformed_toml():
    assert (
        error_of("steps = = 3\n") == "bad.toml: invalid TOML: Invalid value (at line 1, column 9)"
    )


def test_not_utf8(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bin.toml").write_bytes(b"name = '\xff'\n")
    with pytest.raises(SceneError) as info:
        load_scene("bin.toml")
    assert str(info.value) == "bin.toml: invalid TOML: not UTF-8 (byte 8)"


def test_path_with_fewer_than_two_points():
    text = 'steps = 3\n[path]\nkind = "points"\npoints = [[0.0, 0.0]]\n'
    assert error_of(text) == "bad.toml: path.points = [[0.0, 0.0]]: must have at least 2 items"


def test_closed_path_needs_three_distinct_points():
    text = 'steps = 3\n[path]\nkind = "points"\npoints = [[0, 0], [1, 0], [0, 0]]\nclosed = true\n'
    assert error_of(text) == (
        "bad.toml: path: PolylinePath.points = ((0.0, 0.0), (1.0, 0.0), (0.0, 0.0)): "
        "must hold at least 3 distinct points"
    )


def test_robot_inside_an_obstacle():
    text = BASE + "[[obstacles]]\ncenter = [5, 5]\nsemi_axes = [1, 1]\n"
    text += '[[obstacles]]\nname = "rock"\ncenter = [0.1, 0.0]\nsemi_axes = [0.5, 0.3]\n'
    assert error_of(text) == (
        'bad.toml: robot = [0.0, 0.0]: must not start inside obstacles[1] ("rock") '
        "(its sole reaches 0.300 m into it)"
    )
    text = text.replace('"rock"', '"two\\nlines"')  # the name is escaped: one line
    assert error_of(text) == (
        'bad.toml: robot = [0.0, 0.0]: must not start inside obstacles[1] ("two\\nlines") '
        "(its sole reaches 0.300 m into it)"
    )


def test_a_start_whose_toes_reach_into_an_obstacle_is_refused():
    # the foot centre is 4 cm outside, the toes (0.12 m ahead of it) 8 cm inside
    text = BASE + "[[obstacles]]\ncenter = [0.54, 0.0]\nsemi_axes = [0.5, 0.5]\n"
    assert error_of(text) == (
        "bad.toml: robot = [0.0, 0.0]: must not start inside obstacles[0] "
        "(its sole reaches 0.080 m into it)"
    )


@pytest.mark.parametrize(
    ("snippet", "message"),
    [
        ("duration = nan\n", "bad.toml: duration = nan: must be a finite number"),
        ("footstep_noise = inf\n", "bad.toml: footstep_noise = inf: must be a finite number"),
        ("seed = -1\n", "bad.toml: seed = -1: must be >= 0"),
    ],
)
def test_nan_and_infinite_numbers(snippet, message):
    text = snippet + ('[path]\nkind = "line"\n' if "duration" in snippet else BASE)
    assert error_of(text) == message


def test_robot_nan():
    assert (
        error_of(BASE + "[robot]\nx = nan\n") == "bad.toml: robot.x = nan: must be a finite number"
    )


def test_x_end_before_x_start():
    text = 'steps = 3\n[path]\nkind = "sine"\nx_start = 2.0\nx_end = 1.0\n'
    assert error_of(text) == "bad.toml: path.x_end = 1.0: must be > path.x_start (2.0)"


def test_waypoints_must_start_at_the_centre():
    text = BASE + (
        "[[obstacles]]\ncenter = [3, 3]\nsemi_axes = [0.2, 0.2]\n"
        'motion = { kind = "waypoints", points = [[3, 4], [5, 4]], speed = 0.1 }\n'
    )
    assert error_of(text) == (
        "bad.toml: obstacles[0].center = [3.0, 3.0]: must equal motion.points[0] = [3.0, 4.0] "
        "(the motion starts there)"
    )


def test_unknown_nested_key():
    text = BASE + "[planner]\ngama = 0.3\n"
    assert error_of(text) == (
        "bad.toml: planner.gama: unknown key (allowed: gamma, c3, p, dphi_max, margin, "
        "heading_weight, lookahead, footprint, barrier_point, solver, fallback, barrier, "
        "step_length, mode, horizon, beam, speed_uncertainty, barrier_cap, track_weight, "
        "turn_weight, side_weight, length_change_weight, progress_epsilon, hold_steps, "
        "detour_weight)"
    )


# --- fuzzing ----------------------------------------------------------------------------------

finite = st.floats(-50, 50, allow_nan=False, allow_infinity=False)
positive = st.floats(0.05, 3.0, allow_nan=False)
text_ = st.text(max_size=20)


@st.composite
def scene_documents(draw):
    kind = draw(st.sampled_from(["line", "sine", "points"]))
    if kind == "points":
        path = {
            "kind": "points",
            "points": draw(st.lists(st.tuples(finite, finite), min_size=2, max_size=6)),
            "closed": draw(st.booleans()),
            "interpolation": draw(st.sampled_from(["linear", "spline"])),
        }
    else:
        x0 = draw(finite)
        path = {"kind": kind, "x_start": x0, "x_end": x0 + draw(positive), "slope": draw(finite)}
    obstacles = []
    for _ in range(draw(st.integers(0, 3))):
        c = [draw(finite), draw(finite)]
        motion = draw(
            st.sampled_from(
                [
                    {"kind": "static"},
                    {"kind": "constant_velocity", "velocity": [0.1, -0.2]},
                    {
                        "kind": "waypoints",
                        "points": [c, [c[0] + 1, c[1]]],
                        "speed": 0.3,
                        "loop": True,
                    },
                ]
            )
        )
        obstacles.append(
            {
                "name": draw(text_),
                "center": c,
                "semi_axes": [draw(positive), draw(positive)],
                "yaw": draw(finite),
                "motion": motion,
            }
        )
    doc = {
        "name": draw(text_),
        "description": draw(text_),
        "path": path,
        "obstacles": obstacles,
        "robot": {"x": 100.0, "y": 100.0},
    }
    if draw(st.booleans()):
        doc["steps"] = draw(st.integers(1, 1000))
    else:
        doc["duration"] = draw(positive)
    return doc


def _to_toml(doc) -> str:
    """A tiny independent TOML writer for the fuzz documents (inline tables everywhere)."""
    import json

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        if isinstance(v, list | tuple):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, str):  # JSON's escapes are TOML's, except DEL must be escaped
            return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
        return repr(v)

    return "\n".join(f"{k} = {value(v)}" for k, v in doc.items()) + "\n"


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene_documents())
def test_dump_round_trips_random_scenes(doc):
    try:
        scene = loads_scene(_to_toml(doc))
    except SceneError:
        return  # e.g. a degenerate drawn path; the message is checked elsewhere
    assert loads_scene(dump_scene(scene)) == scene


@st.composite
def broken(draw):
    """A valid document with one field replaced by junk, or junk text."""
    doc = draw(scene_documents())
    junk = draw(
        st.one_of(
            st.none(),
            st.booleans(),
            st.integers(),
            st.floats(),
            text_,
            st.lists(st.floats(), max_size=3),
            st.just({"x": 1}),
        )
    )
    keys = draw(
        st.sampled_from(
            [
                ("steps",),
                ("path", "kind"),
                ("path", "x_end"),
                ("robot",),
                ("robot", "x"),
                ("obstacles",),
                ("name",),
                ("planner",),
                ("nonsense",),
            ]
        )
    )
    where = doc
    for k in keys[:-1]:
        where = where[k]
    if junk is None:
        where.pop(keys[-1], None)
    else:
        where[keys[-1]] = junk
    return doc


@settings(max_examples=300, deadline=None)
@given(broken())
def test_broken_documents_raise_only_scene_errors(doc):
    try:
        text = _to_toml(doc)
        tomllib.loads(text)
    except (tomllib.TOMLDecodeError, ValueError):
        text = "junk = [\n"
    try:
        loads_scene(text, source="f.toml")
    except SceneError as exc:
        msg = str(exc)
        assert msg.startswith("f.toml: ") and "\n" not in msg.strip()


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=200))
def test_random_text_raises_only_scene_errors(text):
    try:
        loads_scene(text, source="f.toml")
    except SceneError as exc:
        assert str(exc).startswith("f.toml: ")


def test_name_with_every_escape_round_trips():
    scene = loads_scene(BASE).with_(name='a"b\\c\nd\te\x7f\x01 é')
    assert loads_scene(dump_scene(scene)).name == scene.name


def test_float_precision_survives_the_round_trip():
    scene = loads_scene(BASE + "[robot]\nx = 0.1\ny = 1e-17\nheading = 3.141592653589793\n")
    again = loads_scene(dump_scene(scene))
    assert again.start == scene.start and again.start.heading == math.pi


def test_the_other_foot_inside_an_obstacle():
    text = BASE + "[robot]\ny = 0.1\n[[obstacles]]\ncenter = [0.0, -0.15]\nsemi_axes = [0.1, 0.1]\n"
    assert error_of(text) == (
        "bad.toml: robot = [0.0, 0.1]: the right foot beside it must not start inside obstacles[0] "
        "(its sole reaches 0.100 m into it)"
    )
