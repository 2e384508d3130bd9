"""The body between the feet in the horizon planner's barrier: one source (the MJCF), a cover
that contains the band and bounds its clearance from below (against dense sampling), and an
obstacle tip between the feet refused where the soles and swings alone would pass it."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from controllers.navigation.body_cover import BIPED_BODY, BodyCover, band_clearance
from controllers.navigation.config import PlannerConfig
from controllers.navigation.cover import ObstacleTable
from controllers.navigation.distance import signed_distance
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.horizon import HorizonPlanner
from controllers.navigation.lattice import STOP, Lattice
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacles import Ellipse, Obstacle
from controllers.navigation.paths import PolylinePath
from controllers.navigation.search import advance, evaluate
from controllers.navigation.search_data import SAFE, UNSAFE, Moves
from robot.mjcf import body_geometry, model_path


def test_the_mjcf_reading_matches_the_compiled_model_and_the_planner_default():
    model = mujoco.MjModel.from_xml_path(model_path())
    trunk = max(float(model.geom_size[model.geom(n).id][0]) for n in ("pelvis", "torso"))
    legs = []
    for side in ("left", "right"):
        for link in ("thigh", "shank"):
            body = model.body(f"{side}_{link}").id
            geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body]
            assert [int(model.geom_type[g]) for g in geoms] == [mujoco.mjtGeom.mjGEOM_CAPSULE]
            legs.append(float(model.geom_size[geoms[0]][0]))
    assert body_geometry().trunk_half_length == trunk == 0.09
    assert body_geometry().leg_radius == max(legs) == 0.045
    assert body_geometry() == BIPED_BODY


def _band_points(p, q, half_width, n_along=61, n_across=21):
    """Points on a grid over the band (rectangle) about the segment ``p``-``q``."""
    d = q - p
    u = d / np.hypot(*d)
    v = np.array([-u[1], u[0]])
    s = np.linspace(0.0, 1.0, n_along)[:, None, None] * d
    w = np.linspace(-half_width, half_width, n_across)[None, :, None] * v
    return (p + s + w).reshape(-1, 2)


@pytest.mark.parametrize("seed", range(6))
def test_the_discs_contain_the_band(seed):
    rng = np.random.default_rng(seed)
    cover = BodyCover.of(BIPED_BODY)
    p = rng.uniform(-1, 1, (1, 2))
    q = p + rng.uniform(0.05, 0.35) * np.array(
        [[math.cos(a), math.sin(a)] for a in [rng.uniform(-3, 3)]]
    )
    for n in (cover.pair_discs, cover.path_discs):
        centres, radii = cover.discs(p, q, n)
        pts = _band_points(p[0], q[0], cover.half_width)
        gap = np.hypot(*(pts[:, None, :] - centres[0][None]).transpose(2, 0, 1)) - radii[0]
        assert gap.min(axis=1).max() <= 1e-12  # every band point in some disc


@pytest.mark.parametrize("seed", range(8))
def test_the_band_clearance_is_a_tight_lower_bound_of_dense_sampling(seed):
    rng = np.random.default_rng(10 + seed)
    k = 3
    obstacles = [
        Obstacle(
            Ellipse(
                tuple(rng.uniform(-0.6, 0.6, 2)),
                (rng.uniform(0.02, 0.5), rng.uniform(0.01, 0.3)),
                rng.uniform(-3, 3),
            )
        )
        for _ in range(k)
    ]
    table = ObstacleTable.of(obstacles, 0.0, 0.45, 0)
    cover = BodyCover.of(BIPED_BODY)
    m = 40
    p = rng.uniform(-0.8, 0.8, (m, 2))
    ang = rng.uniform(-3, 3, m)
    q = p + rng.uniform(0.05, 0.3, m)[:, None] * np.column_stack((np.cos(ang), np.sin(ang)))
    grow = rng.uniform(0.0, 0.03, k)
    centres, radii = cover.discs(p, q, cover.pair_discs)
    got = band_clearance(centres, radii, table, table.centres[0], grow, math.inf)
    capped = band_clearance(centres, radii, table, table.centres[0], grow, 0.0)
    assert np.array_equal(got >= 0.0, capped >= 0.0)  # the cap changes no sign...
    assert np.array_equal(got[got < 0.0], capped[got < 0.0])  # ...and no value below it
    for i in range(m):
        pts = _band_points(p[i], q[i], cover.half_width)
        sampled = min(
            float(
                (
                    signed_distance(pts, o.ellipse.center, o.ellipse.semi_axes, o.ellipse.yaw) - g
                ).min()
            )
            for o, g in zip(obstacles, grow, strict=True)
        )
        assert got[i] <= sampled + 1e-9  # never optimistic
        s = float(np.hypot(*(q[i] - p[i]))) / cover.pair_discs
        slack = radii[i] - min(cover.half_width, 0.5 * s)  # how far a disc reaches past the band
        spacing = max(float(np.hypot(*(q[i] - p[i]))) / 60, 2 * cover.half_width / 20)
        if got[i] >= 0.0:  # outside, each disc's clearance is exact: not much below the band's
            assert got[i] >= sampled - slack - spacing - 1e-9


FMAP = FootstepMap()
PATH = PolylinePath(((-5.0, 0.0), (20.0, 0.0)))


def _step_with_tip(body: bool) -> int:
    """The tier of one nominal straight step from the robot standing at the origin, with the
    tip of a thin ellipse 4 cm ahead of the midpoint between the new pair of feet."""
    start = Footstep(0.0, 0.1, 0.0, "left")
    nxt = FMAP.next(start, 0.0, length=0.1, side=0.0)
    mid = 0.5 * (start.position + nxt.position)
    tip = mid + np.array([0.04, 0.0])
    a = 0.6
    wall = Obstacle(Ellipse((float(tip[0]) + a, float(tip[1])), (a, 0.012), 0.0))
    planner = HorizonPlanner(
        PlannerConfig(),
        footstep_map=FMAP,
        limits=StepLimits(),
        obstacles=[wall],
        path=PATH,
        body=BIPED_BODY if body else None,
    )
    planner.prime(previous=FMAP.next(start, 0.0, stop=True), length=0.1, first=False)
    problem = planner.build_problem(start, 0.0, FMAP.centre(start)[0] + 5.0)
    root = planner.start(problem, start)
    cmd = Lattice.of([(0.0, 0.1, 0.0, False)])
    one = np.zeros(1, int)
    kid, _, _ = advance(
        problem, root, "left", one, Moves.of(cmd, FMAP, problem.weights).terms, 1, one
    )
    # the same step as an explicit sequence (the warm start's and refinements' evaluation)
    seq = evaluate(problem, root, "left", [cmd] + [STOP] * problem.depth)
    assert int(seq.layers[1][0].tier[0]) == int(kid.tier[0])
    return int(kid.tier[0])


def test_an_obstacle_tip_between_the_feet_is_refused():
    assert _step_with_tip(body=False) <= SAFE  # soles and swing clear of it
    assert _step_with_tip(body=True) == UNSAFE  # the trunk between the feet is not
