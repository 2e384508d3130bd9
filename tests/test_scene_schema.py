"""The schema validator: exact messages, defaults, and agreement with the JSON Schema it emits."""

import copy
import json
import math

import pytest

from app.scenes.format import SCENE
from app.scenes.schema import SceneError, json_schema, validate
from controllers.navigation.config import HORIZON_GAMMA, PAPER_GAMMA
from controllers.navigation.planner import PlannerConfig
from robot.identified import walker_map

MINIMAL = {"steps": 5, "path": {"kind": "line"}}


def full_doc() -> dict:
    return {
        "name": "t",
        "steps": 5,
        "path": {"kind": "sine", "amplitude": 0.5},
        "obstacles": [
            {"center": [1.0, 0.0], "semi_axes": [0.2, 0.3]},
            {
                "center": [2.0, 1.0],
                "semi_axes": [0.2, 0.3],
                "motion": {"kind": "waypoints", "points": [[2.0, 1.0], [2.0, -1.0]], "speed": 0.1},
            },
            {
                "center": [3.0, 1.0],
                "semi_axes": [0.2, 0.2],
                "motion": {"kind": "constant_velocity", "velocity": [0.0, -0.1]},
            },
            {"center": [4.0, 1.0], "semi_axes": [0.2, 0.2]},
        ],
    }


def error_of(doc, source="crowd.toml") -> str:
    with pytest.raises(SceneError) as info:
        validate(doc, SCENE, source=source)
    return str(info.value)


def test_defaults_are_filled_in():
    out = validate(MINIMAL, SCENE, source="x.toml")
    # gamma is left out (None: the mode's default, set by PlannerConfig), like step_length
    assert list(out["planner"]) == [
        "c3",
        "p",
        "dphi_max",
        "margin",
        "heading_weight",
        "lookahead",
        "footprint",
        "barrier_point",
        "solver",
        "fallback",
        "barrier",
        "mode",
        "horizon",
        "beam",
        "speed_uncertainty",
        "barrier_cap",
        "track_weight",
        "turn_weight",
        "side_weight",
        "length_change_weight",
        "progress_epsilon",
        "hold_steps",
        "detour_weight",
    ]
    defaults = PlannerConfig()  # the schema's defaults are the planner's own
    assert out["planner"] == {k: getattr(defaults, k) for k in out["planner"]}
    assert PlannerConfig(**out["planner"]).gamma == HORIZON_GAMMA == 0.6
    paper = validate({**MINIMAL, "planner": {"mode": "paper"}}, SCENE, source="x.toml")
    assert PlannerConfig(**paper["planner"]).gamma == PAPER_GAMMA == 0.3  # the paper's
    fmap = walker_map()  # the biped's identified map: the step model walks what MuJoCo walks
    assert out["footstep_map"] == {k: getattr(fmap, k) for k in out["footstep_map"]}
    assert out["robot"] == {"x": 0.0, "y": 0.0, "heading": 0.0, "side": "left"}
    assert out["obstacles"] == []
    assert out["model"] == "step"
    assert "duration" not in out


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda d: d["obstacles"][3]["semi_axes"].__setitem__(1, -0.2),
            "crowd.toml: obstacles[3].semi_axes[1] = -0.2: must be >= 0.01",
        ),
        (
            lambda d: d["obstacles"][0].__setitem__("colour", "red"),
            "crowd.toml: obstacles[0].colour: unknown key "
            "(allowed: name, center, semi_axes, yaw, motion)",
        ),
        (
            lambda d: d["obstacles"][1]["motion"].__setitem__("kind", "teleport"),
            'crowd.toml: obstacles[1].motion.kind = "teleport": '
            'must be one of "static", "constant_velocity", "waypoints"',
        ),
        (
            lambda d: d["obstacles"][1]["motion"].__setitem__("speed", 0),
            "crowd.toml: obstacles[1].motion.speed = 0: must be > 0",
        ),
        (
            lambda d: d["obstacles"][2]["motion"].__setitem__("velocity", [1.0]),
            "crowd.toml: obstacles[2].motion.velocity = [1.0]: must have exactly 2 items",
        ),
        (
            lambda d: d["obstacles"][0].__setitem__("center", [math.nan, 0.0]),
            "crowd.toml: obstacles[0].center[0] = nan: must be a finite number",
        ),
        (
            lambda d: d["obstacles"][0].__setitem__("yaw", math.inf),
            "crowd.toml: obstacles[0].yaw = inf: must be a finite number",
        ),
        (
            lambda d: d["obstacles"][0].pop("center"),
            "crowd.toml: obstacles[0].center: missing required key (centre [x, y] at t = 0 [m])",
        ),
        (
            lambda d: d.__setitem__("path", {"kind": "points", "points": [[0.0, 0.0]]}),
            "crowd.toml: path.points = [[0.0, 0.0]]: must have at least 2 items",
        ),
        (
            lambda d: d["path"].pop("kind"),
            'crowd.toml: path.kind: missing required key (must be one of "line", "sine", "points")',
        ),
        (
            lambda d: d.__setitem__("steps", 2.5),
            "crowd.toml: steps = 2.5: must be an integer, not a number",
        ),
        (
            lambda d: d.__setitem__("steps", True),
            "crowd.toml: steps = true: must be an integer, not a boolean",
        ),
        (
            lambda d: d.__setitem__("duration", 3.0),
            "crowd.toml: <root>: exactly one of steps or duration is required "
            "(found steps, duration)",
        ),
        (
            lambda d: d.pop("steps"),
            "crowd.toml: <root>: exactly one of steps or duration is required (found neither)",
        ),
        (
            lambda d: d.__setitem__("model", "hexapod"),
            'crowd.toml: model = "hexapod": must be one of "step", "mujoco"',
        ),
        (
            lambda d: d.__setitem__("planner", {"gamma": 1.5}),
            "crowd.toml: planner.gamma = 1.5: must be <= 1",
        ),
        (
            lambda d: d.__setitem__("robot", [0, 0]),
            "crowd.toml: robot = [0, 0]: must be a table, not an array",
        ),
        (
            lambda d: d["obstacles"][0].__setitem__("center", [1e5, 0.0]),
            "crowd.toml: obstacles[0].center[0] = 100000.0: must be <= 10000",
        ),
        (
            lambda d: d["path"].__setitem__("amplitude", "0.5"),
            'crowd.toml: path.amplitude = "0.5": must be a number, not a string',
        ),
        (
            lambda d: d["obstacles"][1]["motion"].__setitem__("loop", 1),
            "crowd.toml: obstacles[1].motion.loop = 1: must be true or false, not a number",
        ),
        (
            lambda d: d.__setitem__("model", 3),
            "crowd.toml: model = 3: must be a string, not a number",
        ),
        (
            lambda d: d.__setitem__("name", "x" * 201),
            "crowd.toml: name = " + '"' + "x" * 56 + "...: must be at most 200 characters",
        ),
        (
            lambda d: d["obstacles"][1]["motion"].__setitem__("points", [[0.0, 0.0]] * 10_001),
            "crowd.toml: obstacles[1].motion.points = [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], "
            "[0.0, 0.0], [0.0, 0....: must have at most 10000 items",
        ),
        (  # a whole array is checked before its items, unknown keys before known ones
            lambda d: d.update(colour=1, steps=[True]),
            "crowd.toml: colour: unknown key (allowed: name, description, model, steps, "
            "duration, seed, footstep_noise, robot, path, planner, footstep_map, obstacles)",
        ),
        (
            lambda d: d["obstacles"][2]["motion"].__setitem__("velocity", [0.0, 1e3]),
            "crowd.toml: obstacles[2].motion.velocity[1] = 1000.0: must be <= 100",
        ),
        (
            lambda d: d.__setitem__("footstep_map", {"heading_gain": 1e-300}),
            "crowd.toml: footstep_map.heading_gain = 1e-300: must be >= 0.001",
        ),
    ],
)
def test_error_messages_word_for_word(edit, message):
    doc = full_doc()
    edit(doc)
    assert error_of(doc) == message


def test_full_document_is_valid_and_normalization_is_idempotent():
    once = validate(full_doc(), SCENE, source="x.toml")
    assert validate(copy.deepcopy(once), SCENE, source="x.toml") == once


def _walk_numbers(schema, path=()):
    """Yield (field path, JSON Schema node) for every number or integer property."""
    if schema.get("type") in ("number", "integer"):
        yield path, schema
    for key, sub in schema.get("properties", {}).items():
        yield from _walk_numbers(sub, (*path, key))


def _set(doc, path, value):
    for key in path[:-1]:
        doc = doc.setdefault(key, {})
    doc[path[-1]] = value


def test_json_schema_bounds_are_the_validators_bounds():
    """Every numeric bound the JSON Schema states, the validator enforces, at the boundary."""
    schema = json_schema(SCENE, title="t")
    json.dumps(schema)  # serializable
    checked = 0
    for path, node in _walk_numbers(schema):
        if path[0] in ("steps", "duration"):
            base = {"path": {"kind": "line"}}
            if path[0] == "steps":
                base["steps"] = 1
            else:
                base["duration"] = 1.0
        else:
            base = copy.deepcopy(MINIMAL)
        for key, inside, outside in (
            ("minimum", lambda b: b, lambda b: b - 1e-9 * max(1, abs(b)) - 1e-12),
            ("maximum", lambda b: b, lambda b: b + 1e-9 * max(1, abs(b)) + 1e-12),
            ("exclusiveMinimum", lambda b: b + 1e-6, lambda b: b),
            ("exclusiveMaximum", lambda b: b - 1e-6, lambda b: b),
        ):
            if key not in node:
                continue
            b = node[key]
            if node["type"] == "integer":
                good, bad = int(b), int(b) - 1 if key == "minimum" else int(b) + 1
            else:
                good, bad = inside(b), outside(b)
            doc = copy.deepcopy(base)
            _set(doc, path, good)
            validate(doc, SCENE, source="x.toml")
            doc = copy.deepcopy(base)
            _set(doc, path, bad)
            with pytest.raises(SceneError, match=r"must be [<>]"):
                validate(doc, SCENE, source="x.toml")
            checked += 1
    assert checked >= 20


def test_json_schema_required_and_closed_tables_match_the_validator():
    schema = json_schema(SCENE, title="t")
    assert schema["additionalProperties"] is False
    assert schema["required"] == ["path"]
    assert schema["allOf"] == [{"oneOf": [{"required": ["steps"]}, {"required": ["duration"]}]}]
    obstacle = schema["properties"]["obstacles"]["items"]
    assert obstacle["required"] == ["center", "semi_axes"]
    for key in obstacle["required"]:
        doc = full_doc()
        doc["obstacles"][0].pop(key)
        assert "missing required key" in error_of(doc)
    for key in obstacle["properties"]:
        doc = full_doc()
        doc["obstacles"][0].pop(key, None)
        if key not in obstacle["required"]:
            validate(doc, SCENE, source="x.toml")
    kinds = [v["properties"]["kind"]["const"] for v in schema["properties"]["path"]["oneOf"]]
    assert kinds == ["line", "sine", "points"]


def test_ranges_are_declared_once_next_to_the_dataclasses():
    """The file format's bounds are the library's: each range's bounds appear as-is in the JSON
    Schema, and the dataclass refuses just past them as the scene does."""
    from controllers.navigation.config import PLANNER_RANGES
    from controllers.navigation.footstep_map import MAP_RANGES
    from controllers.navigation.paths import FUNCTION_PATH_RANGES

    words = {"gt": "exclusiveMinimum", "ge": "minimum", "lt": "exclusiveMaximum", "le": "maximum"}
    props = json_schema(SCENE, title="t")["properties"]
    sine = next(v for v in props["path"]["oneOf"] if v["properties"]["kind"]["const"] == "sine")
    for table, ranges in (
        (props["planner"]["properties"], PLANNER_RANGES),
        (props["footstep_map"]["properties"], MAP_RANGES),
        (sine["properties"], FUNCTION_PATH_RANGES),
    ):
        for name, rng in ranges.items():
            stated = {k: v for k, v in table[name].items() if k in words.values()}
            assert stated == {words[k]: v for k, v in rng.bounds().items()}, name
