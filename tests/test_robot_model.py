"""The MJCF model: 21 DOF, 15 servos, exact leg IK, and it stands on its own."""

import math
from importlib.resources import files

import mujoco
import numpy as np
import pytest

from robot.gait import Gait
from robot.leg_ik import leg_ik


def _model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(files("robot") / "biped.xml"))


def test_model_has_21_dof_and_15_actuators():
    m = _model()
    assert m.nv == 21
    assert m.nq == 22  # the free joint's quaternion
    assert m.nu == 15
    assert 30.0 <= float(m.body_mass.sum()) <= 40.0
    assert all(m.jnt_limited[1:])


def test_leg_ik_inverts_mujoco_forward_kinematics():
    m = _model()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    for _ in range(50):
        d.qpos[:] = 0.0
        d.qpos[:3] = (0.1, -0.2, 0.8)
        quat = rng.normal(size=4)
        d.qpos[3:7] = quat / np.linalg.norm(quat)
        legs = rng.uniform([-0.5, -0.3, -1.0, 0.2, -0.7, -0.3], [0.5, 0.3, 0.5, 1.8, 0.7, 0.3])
        d.qpos[16:22] = legs
        mujoco.mj_kinematics(m, d)
        got = leg_ik(
            d.xpos[m.body("right_hip_yaw_link").id],
            d.xmat[m.body("pelvis").id].reshape(3, 3),
            d.xpos[m.body("right_foot").id],
            d.xmat[m.body("right_foot").id].reshape(3, 3),
            0.38,
            0.38,
        )
        np.testing.assert_allclose(got, legs, atol=1e-9)


def test_it_stands_for_two_seconds():
    m = _model()
    d = mujoco.MjData(m)
    gait = Gait(m)
    gait.reset(0.0, 0.0, 0.0)
    q = gait.pose(gait.preview.state[0], warm=True)
    d.qpos[:3] = gait.pelvis_target[0]
    d.qpos[3] = 1.0
    d.qpos[7:] = q
    d.ctrl[:] = q
    mujoco.mj_kinematics(m, d)
    d.qpos[2] -= min(
        d.site_xpos[m.site("left_sole").id][2], d.site_xpos[m.site("right_sole").id][2]
    )
    start = d.qpos[:3].copy()
    mujoco.mj_step(m, d, nstep=2000)
    assert np.linalg.norm(d.qpos[:3] - start) < 0.02
    x, y = d.qpos[4:6]
    tilt = math.acos(min(1.0, 1 - 2 * (x * x + y * y)))
    assert tilt < 0.05


def test_configs_are_validated_with_exact_messages():
    from controllers.errors import ParameterError
    from robot.biped import Biped
    from robot.gait import GaitConfig
    from robot.stride import StrideConfig

    with pytest.raises(
        ParameterError, match=r"^GaitConfig.step_length = 0.3: must be in \[0, 0.2\]"
    ):
        GaitConfig(step_length=0.3)
    with pytest.raises(ParameterError, match=r"^StrideConfig.foothold_gain = 2: must be in"):
        StrideConfig(foothold_gain=2)
    with pytest.raises(ParameterError, match=r"^GaitConfig.control_dt = 0.003: must be a multiple"):
        Biped(gait=GaitConfig(control_dt=0.003))
    b = Biped()
    with pytest.raises(ParameterError, match=r"^dphi = nan: must be finite or None$"):
        b.command(float("nan"))


def test_level_foot_ik_fast_path_inverts_forward_kinematics():
    from robot.leg_ik import leg_ik_level

    m = _model()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(1)
    for _ in range(50):
        yaw = rng.uniform(-3, 3)
        d.qpos[:] = 0.0
        d.qpos[:3] = (0.3, 0.1, 0.8)
        d.qpos[3:7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        # a flat foot: ankle roll = -hip roll, ankle pitch = -(hip pitch + knee)
        hy, hr, hp, kn = rng.uniform([-0.5, -0.3, -1.0, 0.2], [0.5, 0.3, 0.3, 1.8])
        legs = np.array([hy, hr, hp, kn, -(hp + kn), -hr])
        d.qpos[10:16] = legs
        mujoco.mj_kinematics(m, d)
        foot = d.xmat[m.body("left_foot").id].reshape(3, 3)
        assert foot[2, 2] == pytest.approx(1.0, abs=1e-12)
        got = leg_ik_level(
            tuple(d.xpos[m.body("left_hip_yaw_link").id]),
            yaw,
            tuple(d.xpos[m.body("left_foot").id]),
            math.atan2(foot[1, 0], foot[0, 0]),
            0.38,
            0.38,
        )
        np.testing.assert_allclose(got, legs, atol=1e-9)
