"""The whole-body clearance's broad phase against measuring every pair at every physics tick
(``mj_geomDistance`` on recorded walks), and its bounds against exact distances."""

import math

import mujoco
import numpy as np
import pytest

from app.commands.benches.robot_clearance import corridor
from controllers.navigation.distance import signed_distance
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle, Waypoints
from robot.biped import Biped
from robot.clearance import CUTOFF, WholeBodyClearance
from robot.clearance_bounds import ellipse_lower_bound
from robot.mjcf import model_path


def _walk(obstacles, steps, dphi=0.0):
    """Walk ``steps`` swings; ``(qpos, t, swing)`` of every physics tick (the live walk
    observes only the ticks a pair is due: ``mj_step`` is wrapped to see each one), and the
    live broad phase's ``(clearance, part, obstacle)`` of each swing."""
    biped = Biped(obstacles=obstacles)
    biped.reset()
    body = biped.clearance
    ticks, swings = [], []
    step = mujoco.mj_step

    def each_tick(m, d, nstep=1):
        for _ in range(nstep):
            step(m, d)
            if m is biped.model:
                ticks.append((d.qpos.copy(), d.time, len(swings)))

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(mujoco, "mj_step", each_tick)
        for _ in range(steps):
            body.start_swing()
            biped.command(dphi)
            while biped.tick() is None and not biped.fallen:
                pass
            swings.append((body.clearance, body.part, body.obstacle))
    assert body.speed_violations == 0
    return ticks, swings


def _brute(obstacles, ticks):
    """Per swing ``(distance, part, obstacle)`` of the closest pair over all its ticks."""
    ref = WholeBodyClearance(model_path(), obstacles)
    out = {}
    for qpos, t, k in ticks:
        d = ref.measure_all(qpos, t)
        if k not in out or d[0] < out[k][0]:
            out[k] = d
    return [out[k] for k in sorted(out)]


def _replay(obstacles, ticks, tolerance):
    body = WholeBodyClearance(model_path(), obstacles, tolerance=tolerance)
    out, current = [], 0
    for qpos, t, k in ticks:
        if k != current:
            out.append(body.clearance)
            body.start_swing()
            current = k
        body.observe(qpos, t)
    return [*out, body.clearance], body


SCENES = {
    "corridor": corridor(10),
    "moving": [
        *corridor(6),
        Obstacle(Ellipse((0.9, 0.9), (0.25, 0.1), 0.4), Waypoints(((0.9, 0.9), (0.9, 0.35)), 0.4)),
        Obstacle(Ellipse((2.0, -0.6), (0.1, 0.3)), ConstantVelocity((-0.3, 0.1))),
    ],
    "through": [Obstacle(Ellipse((0.45, 0.05), (0.08, 0.12), 0.5))],  # walked into: negative
}


@pytest.fixture(scope="module", params=sorted(SCENES))
def walk(request):
    obstacles = SCENES[request.param]
    ticks, swings = _walk(obstacles, 6)
    return request.param, obstacles, ticks, swings, _brute(obstacles, ticks)


def test_exact_below_the_cutoff_and_a_lower_bound_above(walk):
    name, _, _, swings, brute = walk
    assert len(swings) == len(brute) == 6
    for (got, part, o), (ref, ref_part, ref_o) in zip(swings, brute, strict=True):
        if ref < CUTOFF:
            assert got == pytest.approx(ref, abs=1e-9)
            assert (part, o) == (ref_part, ref_o)
        else:
            assert (got, part, o) == (CUTOFF, "", -1)  # "at least the cutoff", no part
    if name == "through":
        assert min(b[0] for b in brute) < -0.02  # the test does meet a collision


@pytest.mark.parametrize("tolerance", [0.02, math.inf])
def test_a_tolerance_overstates_by_at_most_it_and_never_hides_a_collision(walk, tolerance):
    _, obstacles, ticks, _, brute = walk
    got, _ = _replay(obstacles, ticks, tolerance)
    for g, (ref, _, _) in zip(got, brute, strict=True):
        if ref < 0.0:
            assert g == pytest.approx(ref, abs=1e-9)  # exact once inside
        elif ref < CUTOFF:
            assert ref - 1e-9 <= g <= ref + tolerance
            assert g >= 0.0
        else:
            assert g >= min(ref, CUTOFF) - 1e-12 and g <= ref + tolerance


def test_the_broad_phase_skips_most_pairs(walk):
    name, obstacles, ticks, _, _ = walk
    if name == "through":
        pytest.skip("inside an obstacle, every pair near it is measured at every tick")
    _, body = _replay(obstacles, ticks, 0.0)
    pairs = len(body.robot_geoms) * len(obstacles)
    assert len(body.measured_geoms) == len(body.robot_geoms) - 7  # joint spheres inside others
    assert body.calls < 0.1 * pairs * len(ticks)


def test_footprint_bounds_never_exceed_the_exact_distance(walk):
    _, obstacles, ticks, _, _ = walk
    body = WholeBodyClearance(model_path(), obstacles)
    pairs = np.arange(len(body.measured_geoms) * len(obstacles))
    fromto = np.zeros(6)
    worst = -math.inf
    for qpos, t, _ in ticks[::25]:
        body.measure_all(qpos, t)  # synced at t
        bound = body.footprint_bounds(pairs, t)
        for p in pairs:
            g, o = divmod(int(p), len(obstacles))
            exact = mujoco.mj_geomDistance(
                body.model,
                body.data,
                int(body.obstacle_geoms[o]),
                int(body.measured_geoms[g]),
                5.0,
                fromto,
            )
            worst = max(worst, bound[p] - exact)
    assert worst <= 1e-9


def test_ellipse_lower_bound_against_the_exact_distance():
    rng = np.random.default_rng(3)
    n = 4000
    axes = rng.uniform(0.01, 2.0, (n, 2))
    centers = rng.uniform(-1, 1, (n, 2))
    yaw = rng.uniform(-4, 4, n)
    points = centers + rng.normal(0, 1.5, (n, 2)) * rng.choice([0.05, 1.0], (n, 1))
    bound = ellipse_lower_bound(points, centers, axes, yaw)
    exact = signed_distance(points, centers, axes, yaw)
    assert np.all(bound <= exact + 1e-12)
    inside = exact < 0
    assert inside.sum() > 100 and np.all(bound[inside] < 0)
    near = (exact > 0) & (exact < 0.1)
    assert np.median((exact - bound)[near]) < 0.05  # tight enough to be a broad phase


def test_a_reset_drops_the_bounds():
    post = Obstacle(Ellipse((0.0, -1.0), (0.1, 0.1)))
    biped = Biped(obstacles=[post])
    biped.reset()
    body = biped.clearance
    for _ in range(40):
        biped.tick()
    biped.reset(y=-0.75)  # the right sole now next to the post, at time 0 again
    body.start_swing()
    biped.tick()
    now = body.measure_all(biped.data.qpos, biped.time)[0]
    assert now < CUTOFF and body.clearance <= now + 1e-12


def test_the_tolerance_is_validated():
    from controllers.errors import ParameterError

    with pytest.raises(ParameterError, match=r"WholeBodyClearance\.tolerance"):
        WholeBodyClearance(model_path(), [], tolerance=-0.01)
