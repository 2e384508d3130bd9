"""The start check with the whole standing body on MuJoCo (the soles on the step model):
``stepsafe play``, ``stepsafe scene check`` and the web's edits refuse it with one line."""

import math

import numpy as np
import pytest

from app.commands.cli import main
from app.scenes.scene import loads_scene
from app.web import edits
from app.web.inputs import default_scene
from app.web.live import LiveSession
from controllers.navigation.footstep_map import Footstep
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle
from robot.biped import Biped
from robot.clearance import WholeBodyClearance
from robot.mjcf import model_path
from robot.standing import standing_clearance

# a thin post between the feet: both soles clear it, the pelvis above them does not
POST = (
    'model = "{model}"\nsteps = 3\n[robot]\ny = 0.1\n[path]\nkind = "line"\n'
    '[[obstacles]]\nname = "post"\ncenter = [0.0, 0.0]\nsemi_axes = [0.02, 0.02]\n'
)
REFUSED = (
    'robot = [0.0, 0.1]: the pelvis must not start inside obstacles[0] ("post") '
    "(MuJoCo: 0.079 m into it)"
)


@pytest.mark.parametrize("command", [["scene", "check"], ["play", "--no-plot"]])
def test_play_and_scene_check_refuse_a_body_overlap_in_one_line(tmp_path, capsys, command):
    scene = tmp_path / "post.toml"
    scene.write_text(POST.format(model="mujoco"))
    assert main([*command, str(scene)]) == 2
    assert capsys.readouterr().err == f"stepsafe: error: {scene}: {REFUSED}\n"


def test_on_the_step_model_the_soles_are_the_robot(tmp_path, capsys):
    scene = tmp_path / "post.toml"
    scene.write_text(POST.format(model="step"))
    assert main(["scene", "check", str(scene)]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0] == f"{scene}: ok (1 obstacles, 3 steps, model step)"
    # the MuJoCo model asked for on the command line: the whole body again
    assert main(["play", "--no-plot", "--model", "mujoco", str(scene)]) == 2
    assert capsys.readouterr().err == f"stepsafe: error: {scene}: {REFUSED}\n"
    # a sole inside is the loader's refusal, for either model
    toe = tmp_path / "toe.toml"
    toe.write_text(POST.format(model="step").replace("[0.0, 0.0]", "[0.12, 0.1]"))
    assert main(["scene", "check", str(toe)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"stepsafe: error: {toe}: robot = [0.0, 0.1]: must not start inside")


def test_standing_clearance_is_every_pair_of_the_biped_a_run_starts_with():
    start = Footstep(0.3, -0.2, 0.7, "left")
    rng = np.random.default_rng(5)
    biped = Biped()
    x, y = biped.footstep_map.centre(start)
    biped.reset(x=float(x), y=float(y), heading=start.heading)
    for _ in range(8):
        centres = rng.uniform(-0.6, 0.6, (4, 2)) + np.array([0.3, -0.2])
        axes = rng.uniform(0.02, 0.3, (4, 2))
        obstacles = [
            Obstacle(Ellipse(tuple(c), tuple(a))) for c, a in zip(centres, axes, strict=True)
        ]
        moved = obstacles[0].ellipse.moved_to((obstacles[0].ellipse.center[0] - 0.2, 0.0))
        obstacles[0] = Obstacle(moved, ConstantVelocity((0.1, 0.0)))  # at t = 0: where it starts
        got = standing_clearance(start, obstacles)
        every = WholeBodyClearance(model_path(), obstacles).measure_all(biped.data.qpos, 0.0)
        if math.isinf(got[0]):  # none could reach: every pair is clear
            assert every[0] > 0.0
        else:
            assert got == pytest.approx(every)


def test_the_web_refuses_an_obstacle_over_the_start_and_keeps_the_scene():
    live = LiveSession(default_scene(), preview=2)
    before = live.planner.obstacles
    # between the feet, off the pelvis centre: clear of the points the run checks, not of
    # the pelvis box above them
    live.submit(edits.AddObstacle(0.06, 0.0, 0.02, 0.02))
    live.apply_pending()
    assert live.frame().messages[-1][2] == (
        'obstacle "obstacle 3": would be dropped onto the robot\'s pelvis (MuJoCo: 0.019 m into it)'
    )
    for _ in range(5):  # walked away: the start is what the obstacle would block
        live.submit(edits.SingleStep())
        live.apply_pending()
        live.advance(5.0)
    assert live.biped.data.qpos[0] > 0.4
    live.submit(edits.AddObstacle(0.06, 0.0, 0.02, 0.02))
    live.apply_pending()
    assert live.frame().messages[-1][2] == (
        'robot = [0.0, 0.1]: the pelvis must not start inside obstacles[2] ("obstacle 3") '
        "(MuJoCo: 0.019 m into it)"
    )
    assert live.planner.obstacles == before
    live.submit(edits.ShapeObstacle(0, 0.02, 0.02))
    live.submit(edits.MoveObstacle(0, 0.06, 0.0))  # a move onto the start: the same refusal
    live.apply_pending()
    assert live.frame().messages[-1][2] == (
        'robot = [0.0, 0.1]: the pelvis must not start inside obstacles[0] ("pillar") '
        "(MuJoCo: 0.019 m into it)"
    )
    assert live.planner.obstacles[0].ellipse.center == before[0].ellipse.center
    live.submit(edits.AddObstacle(0.06, 0.6, 0.02, 0.02))  # clear: accepted
    live.apply_pending()
    assert len(live.planner.obstacles) == 3


def test_the_web_refuses_to_open_a_scene_whose_start_overlaps():
    live = LiveSession(default_scene(), preview=2)
    scene = live.planner.obstacles
    bad = loads_scene(POST.format(model="mujoco"))
    live.submit(edits.LoadScene(bad))
    live.apply_pending()
    assert live.frame().messages[-1][2] == REFUSED
    assert live.planner.obstacles == scene


def test_the_web_refuses_an_obstacle_on_any_geom_of_the_walking_robot():
    live = LiveSession(default_scene(), preview=2)
    for _ in range(3):
        live.submit(edits.SingleStep())
        live.apply_pending()
        live.advance(5.0)
    b = live.biped
    m = b.model
    shank = m.geom_bodyid.tolist().index(m.body("left_shank").id)
    # the shank's upper end, clear of the sole corners and the pelvis centre the run checks
    x, y = (float(v) for v in b.data.geom_xpos[shank, :2])
    post = Obstacle(Ellipse((x, y), (0.02, 0.02)), name="obstacle 3")
    assert not post.ellipse.contains(b.collision_points()).any()
    distance, part, _ = WholeBodyClearance(model_path(), [post]).measure_all(b.data.qpos, b.time)
    assert distance < 0.0
    before = live.planner.obstacles
    live.submit(edits.AddObstacle(x, y, 0.02, 0.02))
    live.apply_pending()
    assert live.frame().messages[-1][2] == (
        f'obstacle "obstacle 3": would be dropped onto the robot\'s {part} '
        f"(MuJoCo: {-distance:.3f} m into it)"
    )
    assert live.planner.obstacles == before
