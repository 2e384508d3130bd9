"""The foot geometry: one source (the MJCF), the planner's default tied to it, sole corners."""

import cmath
import math

import mujoco
import numpy as np
import pytest

from controllers.errors import ParameterError
from controllers.navigation.config import PlannerConfig
from controllers.navigation.foot import BIPED_FOOT, FootGeometry
from robot.mjcf import foot_geometry, model_path


def test_the_mjcf_reading_matches_the_compiled_model_and_the_planner_default():
    model = mujoco.MjModel.from_xml_path(model_path())
    for side in ("left", "right"):
        half = model.geom_size[model.geom(f"{side}_foot").id]
        assert (2 * half[0], 2 * half[1]) == (foot_geometry().length, foot_geometry().width)
    assert foot_geometry() == BIPED_FOOT
    assert PlannerConfig().footprint == BIPED_FOOT.radius


def test_corners_against_complex_rotation_and_as_a_polygon():
    foot = FootGeometry(length=0.3, width=0.1)
    x, y, yaw = 1.5, -0.4, 2.3
    got = foot.corners(x, y, yaw)
    for (cx, cy), (sx, sy) in zip(got, [(1, 1), (-1, 1), (-1, -1), (1, -1)], strict=True):
        want = complex(x, y) + cmath.exp(1j * yaw) * complex(sx * 0.15, sy * 0.05)
        assert (cx, cy) == pytest.approx((want.real, want.imag), abs=1e-15)
    # counter-clockwise: the shoelace area is +length * width
    area = 0.5 * sum(
        a[0] * b[1] - b[0] * a[1] for a, b in zip(got, np.roll(got, -1, axis=0), strict=True)
    )
    assert area == pytest.approx(0.3 * 0.1)
    # the footprint disc passes through every corner
    assert np.hypot(*(got - [x, y]).T) == pytest.approx([foot.radius] * 4)
    assert foot.radius == pytest.approx(math.hypot(0.15, 0.05))


@pytest.mark.parametrize("bad", [0.0, -0.1, math.nan, math.inf])
def test_a_bad_sole_is_refused(bad):
    with pytest.raises(ParameterError, match=rf"^FootGeometry.width = {bad!r}: must be finite"):
        FootGeometry(length=0.2, width=bad)
