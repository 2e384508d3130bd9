"""The horizon planner (the default) through issue 12's gap, the feet's width + 2 map errors +
2 cm (``static_scenes/tight_gap.toml``), wherever it lies on the route field's 5 cm grid: the
field once saw the gap only when a row of its cells fell in the walking centre's 2 cm band, and
the robot walked round the wall (``controllers/navigation/route_cells.py``)."""

from __future__ import annotations

import pytest

from app.runs.session import run_scenario
from app.scenes.scene import load_shipped
from controllers.navigation.footstep_map import Footstep
from controllers.navigation.obstacles import Ellipse, Obstacle


@pytest.mark.parametrize(
    ("model", "dy"), [("step", 0.0), ("step", 0.015), ("step", 0.03), ("mujoco", 0.025)]
)
def test_the_tight_gap_is_walked_through_at_any_offset_from_the_grid(model, dy):
    # (on MuJoCo the biped drifts by millimetres from the map's prediction: with the field's
    # cells at its centre only, 1 of 5 starts 1 mm apart went through)
    scene = load_shipped("tight_gap")
    obstacles = tuple(
        Obstacle(
            Ellipse((o.ellipse.center[0], o.ellipse.center[1] + dy), o.ellipse.semi_axes, 0.0),
            name=o.name,
        )
        for o in scene.obstacles
    )
    start = Footstep(scene.start.x, scene.start.y + dy, 0.0, scene.start.side)
    run = run_scenario(scene.with_(obstacles=obstacles, start=start), model=model)
    s = run.summary()
    assert s["reached_end"] and s["collisions"] == 0 and s["falls"] == 0
    # through the gap, along the line: going round a 1 m wall puts the path error near 1.6 m
    assert s["path_rms_m"] < 0.06, s["path_rms_m"]
    assert s["blocked_steps"] == 0
