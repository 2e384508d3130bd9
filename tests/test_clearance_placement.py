"""The whole-body clearance's poses without ``mj_kinematics`` (robot.clearance_placement), bit
for bit against it, and the stepping that uses them against observing through the public
schedule (``ticks_unobserved`` + ``observe``)."""

import math

import mujoco
import numpy as np
import pytest

from app.commands.benches.robot_clearance import corridor
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle, Waypoints
from robot.biped import Biped
from robot.clearance import WholeBodyClearance
from robot.clearance_model import obstacle_name
from robot.clearance_placement import ObstaclePlacement, robot_geoms_match
from robot.mjcf import model_path

MOVING = [
    Obstacle(Ellipse((0.9, 0.9), (0.25, 0.1), 0.4), Waypoints(((0.9, 0.9), (0.9, 0.35)), 0.4)),
    Obstacle(Ellipse((2.0, -0.6), (0.1, 0.3), -1.1), ConstantVelocity((-0.3, 0.1))),
    Obstacle(Ellipse((-0.7, 0.2), (0.2, 0.2))),
]


def test_the_physics_data_holds_the_last_ticks_poses_as_mj_kinematics_computes_them():
    from robot.step_map import random_step_commands

    biped = Biped(obstacles=MOVING)
    biped.reset()
    body = biped.clearance
    m, d = biped.model, biped.data
    lo, hi = int(body.robot_geoms.min()), int(body.robot_geoms.max()) + 1
    assert robot_geoms_match(m, body.model, (lo, hi))
    checked = 0
    for dphi, length, side in random_step_commands(6, 3, biped.limits):
        biped.command(float(dphi), length=float(length), side=float(side))
        while True:
            before = d.qpos.copy()
            mujoco.mj_step(m, d)
            body.data.qpos[:] = before
            mujoco.mj_kinematics(body.model, body.data)
            np.testing.assert_array_equal(d.geom_xpos[lo:hi], body.data.geom_xpos[lo:hi])
            np.testing.assert_array_equal(d.geom_xmat[lo:hi], body.data.geom_xmat[lo:hi])
            checked += 1
            if biped.tick() is not None or biped.fallen:
                break
    assert checked > 100 and not biped.fallen


def test_a_different_robot_is_not_copied_from():
    body = WholeBodyClearance(model_path(), MOVING)
    other = mujoco.MjModel.from_xml_path(model_path())
    span = (int(body.robot_geoms.min()), int(body.robot_geoms.max()) + 1)
    assert robot_geoms_match(other, body.model, span)
    other.geom_size[span[1] - 1, 0] += 1e-3
    assert not robot_geoms_match(other, body.model, span)


def _placement():
    body = WholeBodyClearance(model_path(), MOVING)
    m = body.model
    mocap = [int(m.body_mocapid[m.body(obstacle_name(i)).id]) for i in range(len(MOVING))]
    return body, ObstaclePlacement(m, body.data, MOVING, mocap, body.obstacle_geoms)


def test_moving_geoms_placed_by_additions_equal_mj_kinematics():
    body, placement = _placement()
    assert placement.offsets is not None and len(placement.offsets) == 2
    geoms = body.obstacle_geoms
    for t in np.random.default_rng(1).uniform(0.0, 40.0, 50):
        placement.place(float(t))
        mujoco.mj_kinematics(body.model, body.data)
        reference = body.data.geom_xpos[geoms].copy()
        body.data.geom_xpos[geoms[:2], :2] = 0.0  # the moving ones (their height is fixed)
        placement.move_geoms(float(t))
        np.testing.assert_array_equal(body.data.geom_xpos[geoms], reference)
        np.testing.assert_allclose(
            reference[:2, :2], [o.center_at(float(t)) for o in MOVING[:2]], atol=1e-12
        )


def test_obstacle_centres_follow_the_motions():
    _, placement = _placement()
    for t in (0.0, 0.7, 3.0, 11.0):
        np.testing.assert_allclose(
            placement.centers(t), [o.center_at(t) for o in MOVING], atol=1e-12
        )


def _observed_through_the_schedule(model, data, clearance, n):
    """The reference stepping: ``mj_step`` up to each due tick, ``observe`` there
    (``mj_kinematics`` of its ``qpos``), and at the last."""
    dt = model.opt.timestep
    while n:
        k = clearance.ticks_unobserved(data.time, dt, n)
        mujoco.mj_step(model, data, nstep=k)
        clearance.observe(data.qpos, data.time)
        n -= k
    return 0.0, 0.0


@pytest.mark.parametrize(
    ("tolerance", "additions"), [(0.0, True), (0.02, True), (math.inf, True), (0.0, False)]
)
def test_stepping_measures_what_observing_each_due_tick_does(tolerance, additions):
    """Bit for bit, with the moving obstacles' geoms placed by additions or (``additions`` off:
    what happens when they would not match) by ``mj_kinematics``."""
    obstacles = [*corridor(8), *MOVING[:2]]
    walks = []
    for reference in (False, True):
        with pytest.MonkeyPatch.context() as mp:
            if not additions:
                mp.setattr(ObstaclePlacement, "_geom_offsets", lambda self, geoms: None)
            biped = Biped(obstacles=obstacles)
        biped.reset()
        body = biped.clearance
        body.tolerance = tolerance
        swings = []
        with pytest.MonkeyPatch.context() as mp:
            if reference:
                mp.setattr("robot.biped.step_observed", _observed_through_the_schedule)
            for k in range(8):
                body.start_swing()
                biped.command(0.1 if k % 3 else -0.1)
                while biped.tick() is None and not biped.fallen:
                    pass
                swings.append((body.clearance, body.part, body.obstacle))
        walks.append((swings, body.calls, body.refreshes, body.speed_violations, biped.data.qpos))
    (got, calls, refreshes, violations, qpos), (ref, ref_calls, ref_refreshes, _, ref_qpos) = walks
    assert got == ref  # bit for bit
    assert (calls, refreshes, violations) == (ref_calls, ref_refreshes, 0)
    np.testing.assert_array_equal(qpos, ref_qpos)  # the same physics
    assert any(c < 0.3 for c, _, _ in got)
