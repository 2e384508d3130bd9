"""The walker's step limits reach the planner from one place and are enforced everywhere."""

import math
from importlib import resources

import pytest

from app.runs.session import BipedWalker, StepWalker
from app.scenes.scene import SceneError, load_scene, loads_scene
from app.web import edits
from controllers.errors import ParameterError
from controllers.navigation.footstep_map import FootstepMap
from controllers.navigation.limits import StepLimits
from controllers.navigation.paths import FunctionPath
from controllers.navigation.planner import NavigationPlanner, PlannerConfig
from robot.gait_config import GaitConfig

LIMITS = StepLimits(max_turn=0.4)


def test_the_gait_publishes_its_max_turn_and_the_step_model_answers_to_it():
    assert GaitConfig().limits == LIMITS
    assert GaitConfig(max_turn=0.25).limits == StepLimits(max_turn=0.25)
    assert StepWalker(FootstepMap()).limits == GaitConfig().limits


@pytest.mark.parametrize("bad", [0.0, -0.1, math.nan, math.inf])
def test_bad_limits_are_refused(bad):
    with pytest.raises(
        ParameterError, match=rf"^StepLimits.max_turn = {bad!r}: must be finite and > 0$"
    ):
        StepLimits(max_turn=bad)


def test_the_planner_refuses_a_box_beyond_the_walker_and_accepts_the_edge():
    make = lambda config: NavigationPlanner(  # noqa: E731
        config, footstep_map=FootstepMap(), path=FunctionPath("line"), limits=LIMITS
    )
    planner = make(PlannerConfig(dphi_max=0.4))
    message = r"^PlannerConfig.dphi_max = 0.41: exceeds the walker's max_turn = 0.4$"
    with pytest.raises(ParameterError, match=message):
        make(PlannerConfig(dphi_max=0.41))
    with pytest.raises(ParameterError, match=message):
        planner.set_config(PlannerConfig(dphi_max=0.41))
    assert planner.config.dphi_max == 0.4


def test_a_scene_beyond_the_walker_is_refused_naming_file_field_and_both_numbers(tmp_path):
    text = resources.files("static_scenes").joinpath("fig5.toml").read_text()
    assert "dphi_max = 0.3" in text
    bad = tmp_path / "scene.toml"
    bad.write_text(text.replace("dphi_max = 0.3", "dphi_max = 0.5"))
    with pytest.raises(SceneError) as err:
        load_scene(bad)
    assert str(err.value) == f"{bad}: planner.dphi_max = 0.5: exceeds the walker's max_turn = 0.4"
    edge = loads_scene(text.replace("dphi_max = 0.3", "dphi_max = 0.4"))
    assert edge.planner.dphi_max == 0.4


def test_a_gui_edit_beyond_the_walker_is_refused():
    with pytest.raises(edits.EditError) as err:
        edits.SetParameters(dphi_max=0.5).config(PlannerConfig(), LIMITS)
    assert str(err.value) == "PlannerConfig.dphi_max = 0.5: exceeds the walker's max_turn = 0.4"
    new = edits.SetParameters(dphi_max=0.35).config(PlannerConfig(), LIMITS)
    assert new.dphi_max == 0.35


def test_the_biped_refuses_a_turn_beyond_its_limit_instead_of_clamping_it():
    walker = BipedWalker()
    biped = walker.biped
    assert walker.limits == biped.limits == GaitConfig().limits
    k = biped.gait.k
    committed = biped.gait.steps[k + 1]
    with pytest.raises(ParameterError) as err:
        biped.command(-0.45)
    assert str(err.value) == (
        "dphi = -0.45: must be within the turn limit 0.4 rad at length 0.1 m "
        "(max_turn = 0.4 up to 0.1 m, fast_turn = 0.1 at 0.13 m)"
    )
    assert biped.gait.steps[k + 1] is committed  # the refused command changed nothing
    biped.command(0.39)  # before the swing starts: sets the footstep about to swing
    turned, stance = biped.gait.steps[k + 1], biped.gait.steps[k]
    assert turned.yaw == stance.yaw + (0.39 + biped.stride.beta())
