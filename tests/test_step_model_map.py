"""The step model walks the biped's own footstep map (issue 11): a scene that omits
``[footstep_map]`` plans and walks on ``robot/identified_map.json`` on both models, so a scene
behaves the same on both within the map's error bound."""

import itertools
import math

import pytest

from app.runs.session import Session
from app.runs.walkers import make_walker
from app.scenes.scene import load_shipped, loads_scene
from controllers.navigation.footstep_map import Footstep
from robot.biped import Biped
from robot.identified import load_identified, walker_map

MINIMAL = 'steps = 5\n[path]\nkind = "line"\n'


def test_a_scene_without_a_map_walks_the_bipeds_identified_map():
    scene = loads_scene(MINIMAL)
    shipped = load_identified().footstep_map
    assert scene.footstep_map == shipped == walker_map() == Biped().footstep_map
    assert shipped.source.startswith("identified")
    assert make_walker(scene, "step").footstep_map == shipped


def test_a_scene_map_key_overrides_only_that_key():
    scene = loads_scene(MINIMAL + "[footstep_map]\nstep_length = 0.12\nerror_bound = 0.01\n")
    m, shipped = scene.footstep_map, walker_map()
    assert (m.step_length, m.error_bound, m.source) == (0.12, 0.01, "scene")
    # the rest, the identified step-length and side-step terms too, stay the biped's
    for key in ("step_width", "heading_gain", "heading_bias", "step_time", "length_gain"):
        assert getattr(m, key) == getattr(shipped, key)
    assert m.side_gain == shipped.side_gain != 1.0


@pytest.mark.parametrize("name", ["drawn_path", "crowd"])
def test_mujoco_touchdowns_are_within_the_bound_of_the_step_models_prediction(name):
    # The step model's next footstep from each MuJoCo touchdown, under the command the planner
    # gave there, lands within the map's error bound of where the biped landed.
    scene = load_shipped(name)
    session = Session(scene, model="mujoco", steps=40)
    while not session.done:
        session.step()
    rows = session.trace.rows
    fmap = make_walker(scene, "step").footstep_map
    errors = []
    for a, b in itertools.pairwise(rows):
        here = Footstep(a.x, a.y, a.heading, a.side)
        if a.stop:
            nxt = fmap.turn_in_place(here, a.dphi)
        else:
            nxt = fmap.next(here, a.dphi, length=a.step_length, side=a.side_step)
        errors.append(math.hypot(b.x - nxt.x, b.y - nxt.y))
    assert len(errors) == 39 and not any(r.fallen for r in rows)
    assert 0.0 < max(errors) <= fmap.error_bound, max(errors)


def test_an_identification_is_saved_whole_and_reads_back(tmp_path):
    from robot.identified import save_identified

    path = tmp_path / "identified_map.json"
    path.write_text("an earlier file\n")
    shipped = load_identified()
    assert save_identified(shipped, path) == path
    assert load_identified(path) == shipped
    assert [p.name for p in tmp_path.iterdir()] == ["identified_map.json"]  # no temp file left
