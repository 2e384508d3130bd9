"""Whole-body clearance on MuJoCo: obstacles as non-colliding prisms, distances of every robot
geom, and the broad phase against measuring every pair at every physics tick."""

import math

import mujoco
import numpy as np
import pytest

from app.commands.benches.robot_clearance import corridor
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle
from robot.biped import Biped
from robot.clearance import BODY_SPEED, CUTOFF, ROBOT_SPEED
from robot.clearance_model import PRISM_SIDES, prism_vertices


def test_prism_contains_the_ellipse_and_overstates_it_by_at_most_the_polygon_error():
    v = prism_vertices((0.5, 0.2))
    ring = v[: len(v) // 2, :2]
    # each polygon edge's line stays outside the ellipse: x^T M x >= 1 on every edge midpoint
    mid = 0.5 * (ring + np.roll(ring, -1, axis=0))
    assert np.all((mid[:, 0] / 0.5) ** 2 + (mid[:, 1] / 0.2) ** 2 >= 1.0 - 1e-12)
    grow = 1.0 / math.cos(math.pi / PRISM_SIDES)
    assert np.hypot(*ring.T).max() <= 0.5 * grow + 1e-12


def test_the_physics_is_unchanged_and_distances_are_exact_when_apart():
    o = Obstacle(Ellipse((0.6, 0.0), (0.3, 0.3)))
    with_ = Biped(obstacles=[o])
    plain = Biped()
    for b in (with_, plain):
        b.reset()
        for _ in range(100):
            b.tick()
    np.testing.assert_array_equal(with_.data.qpos, plain.data.qpos)  # bit for bit
    body = with_.clearance
    body.measure_all(with_.data.qpos, with_.time)
    m, d = body.model, body.data
    assert (
        m.geom_contype[m.geom("obstacle_0").id] == m.geom_conaffinity[m.geom("obstacle_0").id] == 0
    )
    pelvis = m.geom("pelvis").id
    got = mujoco.mj_geomDistance(m, d, m.geom("obstacle_0").id, pelvis, 2.0, np.zeros(6))
    # the pelvis box (0.09 x 0.13 half sizes) to a circle, in the plane
    centre = d.geom_xpos[pelvis, :2]
    mujoco.mj_kinematics(with_.model, with_.data)  # mj_step left the poses one step old
    np.testing.assert_allclose(centre, with_.data.xpos[with_.model.body("pelvis").id, :2])
    rot = d.geom_xmat[pelvis].reshape(3, 3)[:2, :2]
    local = rot.T @ (np.array([0.6, 0.0]) - centre)
    nearest = centre + rot @ np.clip(local, [-0.09, -0.13], [0.09, 0.13])
    exact = np.hypot(*(nearest - [0.6, 0.0])) - 0.3
    # the prism contains the circle (closer by at most the polygon's excess); the pelvis tilts
    # a little out of the plane (1 mm)
    excess = 0.3 * (1.0 / math.cos(math.pi / PRISM_SIDES) - 1.0)
    assert exact - excess - 1e-3 <= got <= exact + 1e-3


def test_broad_phase_swing_minimum_equals_every_pair_every_tick():
    obstacles = corridor(6)
    biped = Biped(obstacles=obstacles)
    biped.reset()
    body = biped.clearance
    for _ in range(4):
        body.start_swing()
        biped.command(0.05)
        brute = math.inf
        while True:
            # Biped observes only where a pair is due; the brute force sees each control tick
            td = biped.tick()
            brute = min(brute, body.measure_all(biped.data.qpos, biped.time)[0])
            if td is not None:
                break
        # the brute force sees only the last physics tick of each control tick: never below
        assert body.clearance <= brute + 1e-12
        assert body.clearance > 0.0


def test_robot_points_stay_below_the_speed_bounds():
    """Every geom's points move at most half as fast as the broad phase assumes (its body's
    BODY_SPEED, else ROBOT_SPEED), walking random commands within the published limits: turns,
    both ends of the length range, reversals, side and in-place steps."""
    from robot.step_map import random_step_commands

    biped = Biped()
    biped.reset()
    m, d = biped.model, biped.data
    geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] > 0]
    bodies = [m.body(int(m.geom_bodyid[g])).name for g in geoms]
    allowed = np.array([BODY_SPEED.get(b, ROBOT_SPEED) for b in bodies])
    rb = m.geom_rbound[geoms]
    last, fastest = None, np.zeros(len(geoms))
    for dphi, length, side in random_step_commands(40, 5, biped.limits):
        biped.command(float(dphi), length=float(length), side=float(side))
        while True:
            td = biped.tick()
            p, r = d.geom_xpos[geoms].copy(), d.geom_xmat[geoms].reshape(-1, 3, 3).copy()
            if last is not None:
                lp, lr, lt = last
                turn = np.arccos(np.clip((np.einsum("nij,nij->n", r, lr) - 1.0) / 2.0, -1, 1))
                speed = (np.linalg.norm(p - lp, axis=1) + rb * turn) / (biped.time - lt)
                fastest = np.maximum(fastest, speed)
            last = (p, r, biped.time)
            if td is not None:
                break
    assert not biped.fallen
    assert fastest.max() > 0.3 and np.all(fastest < allowed / 1.5), list(
        zip(bodies, fastest, strict=True)
    )
    assert max(BODY_SPEED.values()) <= ROBOT_SPEED  # motion_bound stays the largest


def test_moving_obstacles_follow_their_motion():
    o = Obstacle(Ellipse((1.0, 1.0), (0.2, 0.1)), ConstantVelocity((0.3, -0.1)))
    biped = Biped(obstacles=[o])
    biped.reset()
    for _ in range(30):
        biped.tick()
    body = biped.clearance
    body.measure_all(biped.data.qpos, biped.time)
    mocap = body.model.body_mocapid[body.model.body("obstacle_0").id]
    np.testing.assert_allclose(body.data.mocap_pos[mocap, :2], o.center_at(biped.time), atol=1e-12)


@pytest.mark.parametrize("name", ["fig7a"])
def test_shipped_scene_whole_body_never_inside(name):
    """The trace's per-swing clearances against every pair (17 geoms) at every physics tick
    of the same run (``mj_step`` wrapped to see each tick)."""
    from app.runs.session import Session
    from app.scenes.scene import load_scene
    from robot.clearance import WholeBodyClearance
    from robot.mjcf import model_path

    scene = load_scene(name)
    session = Session(scene, model="mujoco", steps=20)
    biped, ticks, step = session.walker.biped, [], mujoco.mj_step

    def each_tick(m, d, nstep=1):
        for _ in range(nstep):
            step(m, d)
            if m is biped.model:
                ticks.append((d.qpos.copy(), d.time, len(session.trace.rows)))

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(mujoco, "mj_step", each_tick)
        while not session.done:
            session.step()
    rows = session.trace.rows
    ref = WholeBodyClearance(model_path(), scene.obstacles)
    brute = {}
    for qpos, t, k in ticks:  # the ticks of the swing into row k
        brute[k] = min(brute.get(k, math.inf), ref.measure_all(qpos, t)[0])
    assert len(brute) == len(rows) - 1 and min(brute.values()) > 0.0
    for k, ref_min in brute.items():
        assert rows[k].clearance == pytest.approx(min(ref_min, CUTOFF), abs=1e-12)
        assert not rows[k].collision
    assert any(r.clearance < CUTOFF for r in rows[1:])


def test_a_start_with_the_body_inside_an_obstacle_is_refused():
    from app.runs.session import Session
    from app.scenes.scene import loads_scene
    from controllers.errors import ParameterError

    # a thin post between the feet: both soles clear it, the pelvis above them does not
    scene = loads_scene(
        'steps = 3\n[robot]\ny = 0.1\n[path]\nkind = "line"\n'
        '[[obstacles]]\nname = "post"\ncenter = [0.0, 0.0]\nsemi_axes = [0.02, 0.02]\n'
    )
    with pytest.raises(ParameterError) as err:
        Session(scene, model="mujoco")
    text = str(err.value)
    assert 'must not start inside obstacles[0] ("post")' in text and "MuJoCo" in text


def test_obstacle_edits_reach_the_whole_body_clearance():
    """Session.set_obstacles (the web app's edits) rebuilds the biped's measuring model, and
    what it measures then is the new obstacles' distance (vs every pair measured)."""
    from app.runs.session import Session
    from app.runs.walkers import BipedWalker
    from app.scenes.scene import loads_scene

    scene = loads_scene('steps = 20\n[path]\nkind = "line"\n')
    walker = BipedWalker(Biped())
    session = Session(scene, walker=walker)
    assert walker.biped.clearance is None  # nothing to measure
    session.step()
    post = Obstacle(Ellipse((0.3, 0.35), (0.08, 0.08)))  # within CUTOFF of the body: a part
    session.set_obstacles([post])
    body = walker.biped.clearance
    assert body is not None and body.obstacles == (post,)
    row = session.step()
    assert row.clearance_part not in ("", "points") and not row.collision
    b = walker.biped
    now = body.measure_all(b.data.qpos, b.time)[0]
    assert row.clearance <= now + 1e-9  # the swing's minimum is at most its last tick's
    session.set_obstacles([])
    assert walker.biped.clearance is None


def test_the_io_tracker_measures_the_whole_body_once_a_control_tick():
    post = Obstacle(Ellipse((0.45, 0.3), (0.15, 0.15)))  # within the cutoff: exact
    biped = Biped(tracker="io", obstacles=[post])
    biped.reset()
    body = biped.clearance
    body.start_swing()
    biped.tick()
    now = body.measure_all(biped.data.qpos, biped.time)[0]
    assert now < CUTOFF and body.clearance == now  # all pairs, now
    for _ in range(20):
        biped.tick()
    assert 0.0 < body.clearance <= body.measure_all(biped.data.qpos, biped.time)[0]
