"""The io mode, ``Biped(tracker="io")``: stance-constrained computed torque (robot/io_tracker.py).

The solve is checked against MuJoCo's own forward dynamics and finite differences; the walk
bounds are margins over values measured on this deterministic simulation, stated in each test.
"""

import mujoco
import numpy as np
import pytest

from controllers.errors import ParameterError
from robot.biped import Biped
from robot.io_tracker import IoConfig, IoTracker, io_model
from robot.mjcf import model_path

N_BASE = 6


@pytest.fixture(scope="module")
def io_biped() -> Biped:
    return Biped(tracker="io")


def test_io_model_is_the_servo_model_with_torque_motors_in_the_xml_force_limits():
    servo = mujoco.MjModel.from_xml_path(model_path())
    for kp, kv in ((0.0, 0.0), (1000.0, 40.0)):
        m = io_model(model_path(), kp=kp, kv=kv)
        assert (m.nq, m.nv, m.nu, m.nbody) == (servo.nq, servo.nv, servo.nu, servo.nbody)
        np.testing.assert_array_equal(m.actuator_trnid, servo.actuator_trnid)
        np.testing.assert_array_equal(m.actuator_forcerange, servo.actuator_forcerange)
        assert np.all(m.actuator_forcelimited == 1)
        np.testing.assert_array_equal(m.actuator_gainprm[:, 0], 1.0)  # force = ctrl + bias
        np.testing.assert_array_equal(m.actuator_biasprm[:, :3], [[0.0, -kp, -kv]] * m.nu)
        if kp == 0.0:  # a pure torque motor: its control is the torque, in the XML's limits
            assert np.all(m.actuator_biastype == mujoco.mjtBias.mjBIAS_NONE)
            np.testing.assert_array_equal(m.actuator_ctrlrange, servo.actuator_forcerange)
    # The servo model's limits are the XML's: 150 N m at the waist, 250 N m at the legs.
    np.testing.assert_array_equal(servo.actuator_forcerange[:, 1], [150.0] * 3 + [250.0] * 12)


def _walking_state(side_count: int) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(qpos, qvel, support sides) of the servo biped mid single support or in double support."""
    b = Biped()
    b.reset()
    for _ in range(2):
        b.walk_step(0.0)
    ticks = 2 if side_count == 2 else 20  # double support lasts 0.09 s after touchdown
    for _ in range(ticks):
        b.tick()
    stance = b.gait.steps[b.gait.k].side
    sides = [stance] if b.gait.swing_started() else ["left", "right"]
    assert len(sides) == side_count
    return b.data.qpos.copy(), b.data.qvel.copy(), sides


def _free_model() -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The io model without contacts (the solve's contact force is applied by hand)."""
    m = io_model(model_path())
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    return m, mujoco.MjData(m)


def _foot_acceleration(m, qpos, qvel, qacc, body, h=1e-6) -> np.ndarray:
    """Spatial acceleration (6,) of ``body``'s origin by a forward difference along qacc."""

    def velocity(qp, qv):
        d = mujoco.MjData(m)
        d.qpos[:], d.qvel[:] = qp, qv
        mujoco.mj_forward(m, d)
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacBody(m, d, jp, jr, body)
        return np.vstack((jp, jr)) @ qv

    ahead = qpos.copy()
    mujoco.mj_integratePos(m, ahead, qvel, h)
    return (velocity(ahead, qvel + h * qacc) - velocity(qpos, qvel)) / h


def _solve_and_apply(cfg, side_count, seed):
    qpos, qvel, sides = _walking_state(side_count)
    m, d = _free_model()
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco.mj_forward(m, d)
    tracker = IoTracker(m, d, cfg)
    bodies = [m.body(f"{s}_foot").id for s in sides]
    rng = np.random.default_rng(seed)
    q_d = qpos[7:] + 0.002 * rng.standard_normal(m.nu)
    qd_d = qvel[N_BASE:] + 0.02 * rng.standard_normal(m.nu)
    qdd_d = 0.2 * rng.standard_normal(m.nu)
    tau = tracker.torque(q_d, qd_d, qdd_d, bodies)
    assert np.all(np.abs(tau) < m.actuator_forcerange[:, 1])  # not clipped: the check is exact
    jac = []
    for body in tracker.last_support:
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacBody(m, d, jp, jr, body)
        jac.append(np.vstack((jp, jr)))
    d.ctrl[:] = tau
    d.qfrc_applied[:] = np.vstack(jac).T @ tracker.last_force
    mujoco.mj_forward(m, d)  # MuJoCo's own forward dynamics with that torque and wrench
    a_d = qdd_d + cfg.kd * (qd_d - qvel[N_BASE:]) + cfg.kp * (q_d - qpos[7:])
    return m, tracker, qpos, qvel, d.qacc.copy(), a_d, bodies


@pytest.mark.parametrize("seed", [0, 1])
def test_single_support_computed_torque_is_an_exact_inversion(seed):
    # Without the sole bounds (sole_passes=0) and with a negligible force weight the
    # single-support solve is the IO linearization:
    # MuJoCo's forward dynamics under its torque and contact wrench give every joint exactly
    # the commanded acceleration qdd_d + Kd (qd_d - qd) + Kp (q_d - q), and the stance foot
    # does not accelerate (forward difference of its velocity).
    cfg = IoConfig(omega=30.0, contact_damping=0.0, sole_passes=0, force_weight=1e-12)
    m, _, qpos, qvel, qacc, a_d, bodies = _solve_and_apply(cfg, 1, seed)
    np.testing.assert_allclose(qacc[N_BASE:], a_d, atol=1e-6 * (1 + np.abs(a_d).max()))
    np.testing.assert_allclose(_foot_acceleration(m, qpos, qvel, qacc, bodies[0]), 0, atol=1e-3)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_double_support_holds_both_feet_and_keeps_the_centre_of_pressure_on_the_soles(seed):
    cfg = IoConfig(omega=30.0, contact_damping=0.0, cop_margin=0.5)
    m, tracker, qpos, qvel, qacc, _, _ = _solve_and_apply(cfg, 2, seed)
    assert len(tracker.last_support) == 2  # neither foot released
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco.mj_forward(m, d)
    for i, body in enumerate(tracker.last_support):
        np.testing.assert_allclose(_foot_acceleration(m, qpos, qvel, qacc, body), 0, atol=1e-3)
        force, moment = (
            tracker.last_force[6 * i : 6 * i + 3],
            tracker.last_force[6 * i + 3 : 6 * i + 6],
        )
        site = m.site(f"{m.body(body).name.split('_')[0]}_sole").id
        rot = d.xmat[body].reshape(3, 3)
        local_f = rot.T @ force
        local_m = rot.T @ (moment + np.cross(d.xpos[body] - d.site_xpos[site], force))
        assert local_f[2] > 0
        cop = np.array([-local_m[1], local_m[0]]) / local_f[2]
        assert np.all(np.abs(cop) <= 0.5 * np.array([0.12, 0.065]) + 1e-9), cop


def _walk(biped: Biped, dphi: float, steps: int) -> tuple[list, np.ndarray, np.ndarray]:
    """Touchdowns, and the largest |y| per tick against the tracked (filtered) reference and
    against the raw pattern [rad]."""
    tds, tracked, pattern = [biped.reset()], [], []
    for _ in range(steps):
        biped.command(dphi)
        td = None
        while td is None and not biped.fallen:
            td = biped.tick()
            tracked.append(np.abs(biped.io.output_error()).max())
            pattern.append(np.abs(biped.output_error()).max())
        if biped.fallen:
            break
        tds.append(td)
    return tds, np.array(tracked), np.array(pattern)


def test_io_walks_20_steps_straight_with_bounded_outputs(io_biped):
    tds, tracked, pattern = _walk(io_biped, 0.0, 20)
    assert not io_biped.fallen and len(tds) == 21
    # 20 nominal 0.10 m steps: measured x 2.27 m (2.24 m without the yaw moment bound; the
    # servo mode 2.20 m, the 0.110 m a step of its map), y 0.10 m.
    assert abs(tds[-1].x - 2.2) < 0.15 and abs(tds[-1].y) < 0.2
    # Outputs against the tracked (filtered) reference: measured max 0.051 rad, a start-up
    # transient at the 7th tick (0.024 with the soles' torsional friction at 0.03 m, before
    # session 9); against the raw pattern, which the filter lags by ~2/30 s, max 0.158 rad
    # (servo mode: 0.070 rad).
    assert tracked.max() < 0.06
    assert pattern.max() < 0.25


@pytest.mark.parametrize("dphi", [0.15, 0.2, 0.3, -0.3])
def test_io_turns_by_the_commanded_amount(io_biped, dphi):
    tds, tracked, _ = _walk(io_biped, dphi, 20)
    assert not io_biped.fallen and len(tds) == 21
    # The stride controller (identified on the servo mode) still closes the heading loop.
    # Measured worst 0.024 / 0.023 / 0.055 / 0.123 rad, from the sixth touchdown on 0.021 /
    # 0.023 / 0.030 / 0.123 rad (-0.3: a wobble, +-0.12 rad at single steps). Without the yaw
    # moment bound (IoConfig.yaw_moment = 0) the stance foot spun at up to 5 rad/s and the
    # robot fell at +0.2 (step 16) and +0.3 rad/step (step 7).
    wide = abs(dphi) > 0.2
    errors = np.array([td.heading - tds[0].heading - k * dphi for k, td in enumerate(tds)])
    assert np.abs(errors).max() < (0.16 if wide else 0.08)
    assert np.abs(errors[5:]).max() < (0.16 if wide else 0.07)
    assert tracked.max() < 0.06  # measured 0.028 / 0.027 / 0.035 / 0.052 rad


def test_io_falls_under_fast_turns_without_the_yaw_moment_bound():
    # So the bound is what makes the turns above hold (the test can fail): unbounded, the
    # computed torque asks the stance sole for yaw moments of 0.08-0.18 N m per N of normal
    # force against its 0.06 m torsional friction (robot/biped.xml), and the robot falls at
    # +0.2 rad/step (step 3; +-0.3 held 30 steps; at 0.03 m friction it fell at +0.3 too).
    biped = Biped(tracker="io", io_config=IoConfig(yaw_moment=0.0))
    _walk(biped, 0.2, 12)
    assert biped.fallen


def _kicked_deviation(tracker: str) -> np.ndarray:
    """Largest joint deviation [rad] of the swing hip pitch and knee from the unperturbed run,
    per 10 ms tick for 0.25 s after a +1 rad/s kick to both in mid swing (restored states)."""
    b = Biped(tracker=tracker)
    b.reset()
    for _ in range(4):
        b.walk_step(0.0)
    cfg = b.gait.config
    for _ in range(round((cfg.double_support + 0.02) / cfg.control_dt)):  # 0.02 s into the swing
        b.tick()
    offset = 3 if b.gait.steps[b.gait.k + 1].side == "left" else 9
    joints = [offset + 2, offset + 3]
    state = b.get_state()
    runs = []
    for kick in (0.0, 1.0):
        b.set_state(state)
        b.data.qvel[N_BASE + np.array(joints)] += kick
        run = []
        for _ in range(25):
            b.tick()
            run.append(b.data.qpos[7:][joints].copy())
        runs.append(np.array(run))
    return np.abs(runs[1] - runs[0]).max(axis=1)


def test_io_outputs_converge_after_a_kick_at_the_stated_rate():
    # io mode, measured (0.39 s a step, the stride model identified with the settle rule): the
    # deviation peaks at 15.6 mrad 60 ms after the kick, then decays monotonically (1.6 mrad,
    # 10 % of the peak, at 0.25 s; 24 % of it 0.14 s after it). (With the stride model before
    # it: 8.8 mrad, held within 0.1 mrad for 30 ms, 11 % at 0.25 s.) The servo mode: peak
    # 7.1 mrad, below 1.6 mrad from 0.14 s on. So the io mode's outputs converge slower than
    # the servo mode's, at the rate stated here.
    dev = _kicked_deviation("io")
    peak = int(np.argmax(dev))
    assert 0.003 < dev[peak] < 0.02 and peak <= 8
    assert np.all(np.diff(dev[peak:]) < 0)
    assert dev[-1] < 0.15 * dev[peak]
    assert dev[peak + 14] < 0.5 * dev[peak]  # halves within 0.14 s of the peak


def test_io_state_restore_gives_a_bit_identical_rollout(io_biped):
    io_biped.reset()
    for _ in range(3):
        io_biped.walk_step(0.1)
    state = io_biped.get_state()
    ends = []
    for _ in range(2):
        io_biped.set_state(state)
        for _ in range(3):
            io_biped.walk_step(-0.1)
        ends.append(io_biped.data.qpos.copy())
    np.testing.assert_array_equal(ends[0], ends[1])


def test_io_options_are_validated_with_exact_messages():
    with pytest.raises(
        ParameterError, match=r"^Biped.tracker = 'torque': must be 'servo' or 'io'$"
    ):
        Biped(tracker="torque")  # type: ignore[arg-type]
    with pytest.raises(
        ParameterError, match=r"^IoConfig.omega = -1.0: must be in \[0, 150\] rad/s$"
    ):
        IoConfig(omega=-1.0)
    with pytest.raises(ParameterError, match=r"^IoConfig.cop_margin = 0.0: must be in \(0, 1\]$"):
        IoConfig(cop_margin=0.0)
