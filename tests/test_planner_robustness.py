"""Path following on random drawn paths, no deadlock in front of obstacles, in-place turns.

The footstep map itself is the plant. The random paths turn by up to 150 degrees, turn back
(U-turns) and close on themselves; with the paper's ``V = e^2`` (``heading_weight = 0``) or the
earlier CLF most of these walked off (docs/fidelity.md has the numbers).
"""

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest

from app.runs.session import Session, StepWalker, run_scenario
from app.scenes.scene import load_shipped, loads_scene
from controllers.navigation.config import PAPER_GAMMA
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.obstacles import Ellipse, Obstacle
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.planner import NavigationPlanner, PlannerConfig
from controllers.results import Status

FMAP = FootstepMap()
RMS_BOUND = 0.2  # [m]; measured worst of 30 seeds 0.17 m
MAX_STEPS = 1500


def random_path(seed: int) -> PolylinePath:
    """A seeded random drawn path: turns up to 150 deg, a U-turn, or a closed loop."""
    rng = np.random.default_rng(seed)
    kind = ("turns", "u_turn", "loop")[seed % 3]
    interpolation = ("linear", "spline")[int(rng.integers(2))]
    if kind == "loop":
        n = int(rng.integers(4, 7))
        angle = np.sort(rng.uniform(0.0, 2.0 * math.pi, n))
        r = rng.uniform(1.0, 2.5, n)
        pts = np.column_stack((r * np.cos(angle), r * np.sin(angle)))
        return PolylinePath(
            tuple(map(tuple, pts - pts[0])), closed=True, interpolation=interpolation
        )
    pts, heading = [np.zeros(2)], 0.0
    for i in range(int(rng.integers(3, 6))):
        if kind == "u_turn" and i == 1:  # across and back: a hairpin 0.6-1.5 m wide
            side = np.array([-math.sin(heading), math.cos(heading)])
            pts.append(pts[-1] + rng.uniform(0.6, 1.5) * side)
            heading += math.pi
        elif i:
            heading += rng.uniform(-1.0, 1.0) * math.radians(150 if kind == "turns" else 60)
        if not (kind == "u_turn" and i == 1):
            direction = np.array([math.cos(heading), math.sin(heading)])
            pts.append(pts[-1] + rng.uniform(1.0, 3.0) * direction)
    return PolylinePath(tuple(map(tuple, pts)), interpolation=interpolation)


def follow(path: PolylinePath, config: PlannerConfig) -> tuple[bool, int, float]:
    """Walk ``path`` from its start on the footstep map: (reached the end, steps, path RMS [m])."""
    planner = NavigationPlanner(config, footstep_map=FMAP, path=path)
    d = path.vertices[1] - path.vertices[0]
    h = math.atan2(d[1], d[0])
    step = Footstep(-0.1 * math.sin(h), 0.1 * math.cos(h), h, "left")  # centre on the start
    t, errors = 0.0, []
    for k in range(MAX_STEPS):
        dec = planner.decide(step, t)
        errors.append(dec.error)
        if dec.reached_end:
            return True, k, float(np.sqrt(np.mean(np.square(errors))))
        step, t = dec.next_step, t + FMAP.step_time
    return False, MAX_STEPS, float(np.sqrt(np.mean(np.square(errors))))


@pytest.mark.parametrize("seed", range(12))
def test_random_drawn_paths_are_followed_to_their_end(seed):
    path = random_path(seed)
    reached, steps, rms = follow(path, PlannerConfig(mode="paper"))
    assert reached, f"did not reach the end in {steps} steps (path RMS {rms:.2f} m)"
    assert rms < RMS_BOUND
    # no detour: at most twice the steps the path's length needs
    assert steps <= 2.0 * path.length / FMAP.step_length + 20


def test_the_random_paths_turn_back_and_close():
    kinds = [random_path(s) for s in range(12)]
    assert sum(p.closed for p in kinds) == 4
    for p in kinds:  # every open one turns by more than 90 degrees somewhere
        if not p.closed:
            d = np.diff(p.vertices, axis=0)
            h = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
            assert np.ptp(h) > math.pi / 2


def test_obstacle_on_the_path_is_passed_without_deadlock():
    # a disc on the line: with the "stop" fallback the robot steps in place in front of it
    # for ever; turning in place gets it round
    scene = loads_scene(
        'steps = 200\n[robot]\ny = 0.1\n[path]\nkind = "line"\nx_end = 4.0\n'
        '[planner]\nmode = "paper"\n'
        "[[obstacles]]\ncenter = [2.0, 0.0]\nsemi_axes = [0.4, 0.4]\n"
    )
    stuck = run_scenario(
        scene.with_(planner=PlannerConfig(mode="paper", fallback="stop")), model="step"
    )
    assert not stuck.reached_end and stuck.rows[-1].x < 2.0
    trace = run_scenario(scene, model="step")
    summary = trace.summary(timings=False)
    assert summary["reached_end"] and summary["steps"] <= 80
    assert summary["collisions"] == 0
    assert any(r.fallback == "turn_in_place" for r in trace.rows)


def test_the_drawn_path_that_deadlocked_reaches_its_end():
    # the lead's case: heading_weight 0.05 stepped in place for ever before the "return leg"
    scene = load_shipped("drawn_path")
    config = PlannerConfig(mode="paper", heading_weight=0.05)
    trace = run_scenario(scene.with_(planner=config), model="step")
    summary = trace.summary(timings=False)
    assert summary["reached_end"] and summary["collisions"] == 0
    assert summary["steps"] <= 120


def test_a_forced_infeasible_step_turns_in_place_and_the_trace_says_so():
    # straight into a wide wall right ahead: every heading in the box enters it
    wall = Obstacle(Ellipse((0.3, 0.0), (0.05, 2.0)))
    planner = NavigationPlanner(
        PlannerConfig(mode="paper"), footstep_map=FMAP, path=FunctionPath("line"), obstacles=[wall]
    )
    start = Footstep(0.0, 0.1, 0.0, "left")
    grid = np.linspace(-0.3, 0.3, 121)
    assert max(planner.true_margins(start, 0.0, float(x)).min() for x in grid) < 0.0
    dec = planner.decide(start, 0.0)
    assert dec.status == Status.INFEASIBLE and dec.fallback == "turn_in_place"
    assert dec.stop and dec.dphi != 0.0 and abs(dec.dphi) <= 0.3
    assert dec.next_step == FMAP.turn_in_place(start, dec.dphi)
    # the in-place footstep satisfies every D-CBF row
    now = planner.barrier_values(start, 0.0)
    assert np.all(planner.barrier_values(dec.next_step, FMAP.step_time) - 0.7 * now >= 0.0)
    # brute force over the same grid: no turn reopens more of a way forward than the chosen one
    grid = np.linspace(-0.3, 0.3, 121)
    t1 = FMAP.step_time

    def reopened(turn):
        turned = FMAP.turn_in_place(start, turn)
        b = planner.barrier_values(turned, t1)
        return max(
            float((planner.barrier_values(FMAP.next(turned, x), 2 * t1) - 0.7 * b).min())
            for x in grid
        )

    cands = [(float(x), reopened(float(x))) for x in grid if x != grid[60]]  # 0 excluded
    ok = [c for c in cands if c[1] >= 0.0]
    if ok:  # the smallest turn that reopens a way forward
        expected = min(ok, key=lambda c: (abs(c[0]), -c[1]))
    else:  # the turn that reopens most
        expected = max(cands, key=lambda c: (c[1], -abs(c[0])))
    assert dec.dphi == expected[0]
    # and the runner walks it and records it
    scene = loads_scene(
        'steps = 3\n[robot]\ny = 0.1\n[path]\nkind = "line"\n[planner]\nmode = "paper"\n'
        "[[obstacles]]\ncenter = [0.3, 0.0]\nsemi_axes = [0.05, 2.0]\n"
    )
    row = Session(scene, model="step").step()
    assert (row.status, row.fallback, row.stop) == ("infeasible", "turn_in_place", True)
    assert row.dphi == pytest.approx(dec.dphi)


def test_a_safe_grid_heading_is_taken_where_the_linearized_rows_found_none():
    # the linearized rows (containment; the distance rows are solved on the map itself, where
    # no grid heading can pass when the exact program found none)
    scene = load_shipped("drawn_path")
    fmap = scene.footstep_map
    planner = NavigationPlanner(
        replace(scene.planner, mode="paper", gamma=PAPER_GAMMA, barrier="containment"),
        footstep_map=fmap,
        path=scene.path,
        obstacles=scene.obstacles,
    )
    step, t, seen = scene.start, 0.0, 0
    grid = np.linspace(-0.3, 0.3, 121)
    for _ in range(150):
        dec = planner.decide(step, t)
        if dec.fallback == "grid_heading":
            seen += 1
            assert dec.status == Status.INFEASIBLE and not dec.stop
            assert np.all(planner.true_margins(step, t, dec.dphi) >= 0.0)
            # brute force: the least eq. 30 objective among the grid headings safe on the map
            problem = planner.build_problem(step, t)
            safe = [x for x in grid if planner.true_margins(step, t, float(x)).min() >= 0.0]
            assert dec.dphi == pytest.approx(min(safe, key=lambda x: problem.objective(x)))
        if dec.reached_end:
            break
        step, t = dec.next_step, t + fmap.step_time
    assert dec.reached_end and seen >= 1


POCKET = (
    'steps = 300\n[robot]\ny = 0.1\n[path]\nkind = "line"\n[footstep_map]\nerror_bound = 0.01\n'
    '[planner]\nmode = "paper"\n'
    "[[obstacles]]\ncenter = [0.9, 0.0]\nsemi_axes = [0.05, 1.2]\n"
    "[[obstacles]]\ncenter = [0.2, 0.9]\nsemi_axes = [0.8, 0.05]\n"
    "[[obstacles]]\ncenter = [0.2, -0.9]\nsemi_axes = [0.8, 0.05]\n"
)
"""A dead end: the path runs into a wall with walls either side of the robot."""


def test_in_place_steps_with_creep_do_not_creep_into_an_obstacle():
    # The MuJoCo biped creeps ~3 mm per in-place step, which the map does not predict. In a
    # dead end the robot keeps needing in-place turns; with a 3 mm creep (under the map's
    # 10 mm error bound) it must stay outside the inflated obstacles the planner enforces.
    scene = loads_scene(POCKET)
    assert scene.planner.fallback == "turn_in_place"  # the default
    trace = run_scenario(scene, walker=StepWalker(scene.footstep_map, creep=0.003))
    rows = trace.rows
    # (the paper mode on the biped's map walks back out of the pocket and round it in 220
    # steps, 32 of them turns in place)
    assert len(rows) <= 300 and sum(r.fallback == "turn_in_place" for r in rows) >= 30
    assert trace.summary()["collisions"] == 0
    assert min(r.min_barrier for r in rows) > 0.0  # never inside an inflated obstacle
    # the creep happened: in-place steps did not land where the map predicts
    fmap = scene.footstep_map
    r0, r1 = next((a, b) for a, b in itertools.pairwise(rows) if a.stop)
    planned = fmap.turn_in_place(Footstep(r0.x, r0.y, r0.heading, r0.side), r0.dphi)
    assert math.hypot(r1.x - planned.x, r1.y - planned.y) == pytest.approx(0.003)
