"""The body between the feet in the horizon planner's barrier: one source (the MJCF), a cover
that contains the band and bounds its clearance from below (against dense sampling), and an
obstacle tip between the feet refused where the soles and swings alone would pass it."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from controllers.navigation.body_cover import (
    BIPED_BODY,
    BIPED_MOTION,
    TRUNK_ROWS,
    BodyCover,
    band_clearance,
)
from controllers.navigation.config import PlannerConfig
from controllers.navigation.cover import SoleCover
from controllers.navigation.distance import signed_distance
from controllers.navigation.foot import BIPED_FOOT
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.horizon import HorizonPlanner
from controllers.navigation.lattice import STOP, Lattice
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacle_table import ObstacleTable
from controllers.navigation.obstacles import Ellipse, Obstacle
from controllers.navigation.paths import PolylinePath
from controllers.navigation.search import advance, evaluate
from controllers.navigation.search_data import SAFE, UNSAFE, Moves
from robot.identified import load_identified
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
    widths = max(float(model.geom_size[model.geom(n).id][1]) for n in ("pelvis", "torso"))
    assert body_geometry().trunk_half_length == trunk == 0.09
    assert body_geometry().trunk_half_width == widths == 0.13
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
    bands = (
        (cover.pair_discs, cover.half_width, 1),
        (cover.trunk_discs, BIPED_BODY.trunk_half_width, TRUNK_ROWS),
        (cover.knee_discs, BIPED_BODY.leg_radius, 1),
    )
    for n, half_width, rows in bands:
        centres, radii = cover.discs(p, q, n, half_width, rows)
        pts = _band_points(p[0], q[0], half_width)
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
    centres, radii = cover.discs(p, q, cover.pair_discs, cover.half_width)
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
    kid, *_ = advance(
        problem, root, "left", one, Moves.of(cmd, FMAP, problem.weights).terms, 1, one
    )
    # the same step as an explicit sequence (the warm start's and refinements' evaluation)
    seq = evaluate(problem, root, "left", [cmd] + [STOP] * problem.depth)
    assert int(seq.layers[1][0].tier[0]) == int(kid.tier[0])
    return int(kid.tier[0])


def _in_place_before_a_wall(motion) -> int:
    """The tier of a step in place (the right foot beside the left) with a wall across the
    heading 2 cm beyond the sole cover's toe: within the swing knee's reach."""
    start = Footstep(0.0, 0.1, 0.0, "left")
    other = FMAP.next(start, 0.0, stop=True)
    face = SoleCover.of(BIPED_FOOT).reach + 0.02
    a = 0.15
    wall = Obstacle(Ellipse((face + a, 0.0), (a, 3.0), 0.0))
    planner = HorizonPlanner(
        PlannerConfig(),
        footstep_map=FMAP,
        limits=StepLimits(),
        obstacles=[wall],
        path=PATH,
        body=BIPED_BODY,
        motion=motion,
    )
    planner.prime(previous=other, length=0.0, first=False)
    problem = planner.build_problem(start, 0.0, FMAP.centre(start)[0] + 5.0)
    root = planner.start(problem, start)
    seq = evaluate(problem, root, "left", [STOP] * (problem.depth + 1))
    return int(seq.layers[1][0].tier[0])


def test_a_wall_within_the_swing_knee_s_reach_is_refused():
    # the knee leads the swing foot (BodyMotion.knee_lead): a wall the soles clear by 2 cm is
    # within its reach; with no lead (the soles and the body between the feet) it is not
    assert _in_place_before_a_wall(dataclasses.replace(BIPED_MOTION, knee_lead=0.0)) <= SAFE
    assert _in_place_before_a_wall(BIPED_MOTION) == UNSAFE


def test_an_obstacle_tip_between_the_feet_is_refused():
    assert _step_with_tip(body=False) <= SAFE  # soles and swing clear of it
    assert _step_with_tip(body=True) == UNSAFE  # the trunk between the feet is not


# --- the cover against the biped on MuJoCo ------------------------------------------------------

# (dphi, length, side) per step: long, turning, in place (None), backward and side steps, each
# within StepLimits from the step before (side steps towards the swing foot's side).
WALK = (
    [(0.0, 0.10, 0.0)] * 3
    + [(0.0, 0.145, 0.0)] * 5
    + [(0.1, 0.145, 0.0)] * 2
    + [(0.0, 0.10, 0.0), (0.3, 0.10, 0.0), (0.3, 0.10, 0.0), (-0.3, 0.10, 0.0)]
    + [(0.0, 0.05, 0.0), (None, None, 0.0), (None, None, 0.0), (0.0, -0.05, 0.0)]
    + [(0.0, -0.07, 0.0), (0.0, 0.0, 0.0)]
    + [(0.0, 0.0, "side")] * 4
    + [(0.2, 0.0, 0.0), (0.0, 0.05, 0.0), (0.0, 0.1, 0.0)]
)
_BODY_GEOMS = ("pelvis", "torso", "left_thigh", "left_shank", "right_thigh", "right_shank")


def _ground_points(model, data, geom: int) -> np.ndarray:
    """Points (216, 2) [m] spanning the ground projection of a box or a capsule."""
    pos, rot, size = data.geom_xpos[geom], data.geom_xmat[geom].reshape(3, 3), model.geom_size[geom]
    if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_BOX:
        u = np.linspace(-1.0, 1.0, 6)  # a 6 x 6 x 6 grid through the box (216, as a capsule's)
        grid = np.stack(np.meshgrid(u, u, u, indexing="ij"), axis=-1).reshape(-1, 3)
        return (pos + (grid * size) @ rot.T)[:, :2]
    ends = (pos + np.array([[0, 0, -size[1]], [0, 0, size[1]]]) @ rot.T)[:, :2]
    axis = ends[0] + np.linspace(0.0, 1.0, 9)[:, None] * (ends[1] - ends[0])
    a = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
    ring = size[0] * np.column_stack((np.cos(a), np.sin(a)))
    return (axis[:, None, :] + ring[None]).reshape(-1, 2)


def _walk_ticks():
    """The touchdowns (x, y, heading) and, per step, the body geoms' ground points per tick."""
    from robot.biped import Biped

    biped = Biped()
    start = biped.reset()
    m, d = biped.model, biped.data
    geoms = [  # the named boxes, and the one capsule of each leg link's body
        next(g for g in range(m.ngeom) if m.geom_bodyid[g] == m.body(n).id) for n in _BODY_GEOMS
    ]
    steps = [(start.x, start.y - 0.2, start.heading), (start.x, start.y, start.heading)]
    ticks: list[list[np.ndarray]] = [[], []]
    swing = "right"
    for dphi, length, side in WALK:
        s = (0.08 if swing == "left" else -0.08) if side == "side" else side
        biped.command(dphi, length=length, side=s)
        frames: list[np.ndarray] = []
        for _ in range(400):
            td = biped.tick()
            assert not biped.fallen
            frames.append(np.stack([_ground_points(m, d, g) for g in geoms]))
            if td is not None:
                break
        assert td is not None
        ticks.append(frames)
        steps.append((td.x, td.y, td.heading))
        swing = "left" if td.side == "right" else "right"
    return steps, ticks


def _trunk(cover: BodyCover, a, o, b):
    p, q, half_width = cover.trunk_path(a[:, :2], o[:, :2], b[:, :2], (a[:, 2], o[:, 2], b[:, 2]))
    return p, q, cover.trunk_discs, half_width, TRUNK_ROWS


def _knee(cover: BodyCover, a, o, b):
    p, q = cover.knee_path(a[:, :2], tuple(o.T), tuple(b.T))
    return p, q, cover.knee_discs, cover.body.leg_radius, 1


def _excess(steps, ticks, cover: BodyCover | None) -> np.ndarray:
    """(geoms,) how far [m] each geom's ground points got outside the soles' and swings' discs
    and the body ``cover`` of the step they were in, over all ticks from the 3rd step on."""
    sole = SoleCover.of(BIPED_FOOT)
    worst = np.full(len(_BODY_GEOMS), -np.inf)
    for k in range(3, len(steps) - 1):  # ticks[k + 1]: from touchdown k to k + 1
        o, a, b = (np.array(steps[j]) for j in (k - 1, k, k + 1))
        feet = [a, b] + [o + t * (b - o) for t in np.linspace(0.0, 1.0, 9)]  # soles, swing
        centres = [f[:2] + np.outer(sole.offsets, (math.cos(f[2]), math.sin(f[2]))) for f in feet]
        radii = [np.full(len(sole.offsets), sole.radius) for _ in feet]
        if cover is not None:
            one = [v[None] for v in (a, o, b)]
            for p, q, n, hw, rows in (
                (one[0][:, :2], one[2][:, :2], cover.pair_discs, cover.half_width, 1),
                _trunk(cover, *one),
                _knee(cover, *one),
            ):
                c, r = cover.discs(p, q, n, hw, rows)
                centres.append(c[0])
                radii.append(np.full(n * rows, r[0]))
        c, r = np.concatenate(centres), np.concatenate(radii)
        for frame in ticks[k + 1]:  # (geoms, P, 2)
            gap = np.hypot(*(frame[:, :, None, :] - c[None, None]).transpose(3, 0, 1, 2)) - r
            worst = np.maximum(worst, gap.min(axis=2).max(axis=1))
    return worst


def test_the_cover_holds_the_biped_s_trunk_and_legs_on_mujoco():
    steps, ticks = _walk_ticks()
    width = load_identified().footstep_map.step_width
    with_body = _excess(steps, ticks, BodyCover.of(BIPED_BODY, BIPED_MOTION, width))
    # every trunk and leg geom stays within 2.6 cm of the cover at every tick (what is left:
    # the part of the trunk's sway not taken, body_cover's docstring; the barrier keeps the
    # cover the map's error bound clear besides)
    assert with_body.max() <= 0.026, dict(zip(_BODY_GEOMS, with_body.round(4), strict=True))
    # the soles and swings alone leave the trunk (sway, lag) and the swing knee 4-9 cm out
    alone = _excess(steps, ticks, None)
    assert alone.max() >= 0.04
    # and each of the measured motions is needed: without the sway, lag or knee lead the
    # cover leaves some geom farther out (the constants are not larger than the walk needs)
    for field in ("sway", "lag", "knee_lead"):
        motion = dataclasses.replace(BIPED_MOTION, **{field: 0.0})
        less = _excess(steps, ticks, BodyCover.of(BIPED_BODY, motion, width))
        assert less.max() > with_body.max() + 0.003, field
