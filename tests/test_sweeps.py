"""Sweep files and scene generation (deterministic, valid, within the drawn ranges), the
stuck detector and the Wilson interval of the report."""

import math

import numpy as np
import pytest

from app.scenes.scene import dump_scene, loads_scene
from app.scenes.schema import SceneError
from app.sweeps.family import generate, load_sweep, loads_sweep, scene_features, scene_hash
from app.sweeps.outcome import longest_stall
from app.sweeps.report import format_table
from app.sweeps.stats import Z95, summarize, wilson
from controllers.navigation.distance import signed_distance
from controllers.navigation.obstacles import ConstantVelocity, Waypoints

MIXED = """
name = "mixed"
[path]
kinds = { line = 1, sine = 1, points = 1 }
[obstacles]
count = [0, 8]
semi_axis = [0.1, 0.5]
along = [0.0, 0.6]
placement = { on_path = 1, near_path = 1, clutter = 1 }
motion = { static = 2, head_on = 1, crossing = 1, overtaking = 1, shuttle = 1 }
speed = [0.2, 1.0]
start_clearance = 0.25
"""


@pytest.mark.parametrize("name", ["static_clutter", "moving_crowd", "mixed"])
def test_generation_is_deterministic_valid_and_within_the_ranges(name):
    sweep = loads_sweep(MIXED, source="mixed.toml") if name == "mixed" else load_sweep(name)
    spec = sweep.doc["obstacles"]
    for seed in range(40):
        scene = generate(sweep, seed)
        text = dump_scene(scene)
        assert dump_scene(generate(sweep, seed)) == text  # deterministic per seed
        assert loads_scene(text) == scene  # what its TOML holds, and a valid scene
        lo, hi = spec["count"]
        assert lo <= len(scene.obstacles) <= hi
        # Both start feet are farther than start_clearance from every obstacle at t = 0.
        other = scene.footstep_map.next(scene.start, 0.0, stop=True)
        feet = np.array([scene.start.position, other.position])
        for o in scene.obstacles:
            e = o.ellipse
            d = signed_distance(feet, e.center, e.semi_axes, e.yaw)
            assert d.min() > spec["start_clearance"] - 1e-9
            lo_a, hi_a = spec["semi_axis"]
            assert all(lo_a - 5e-4 <= a <= hi_a + 5e-4 for a in e.semi_axes)
            if isinstance(o.motion, ConstantVelocity | Waypoints):
                v = (
                    math.hypot(*o.motion.velocity)
                    if isinstance(o.motion, ConstantVelocity)
                    else o.motion.speed
                )
                ratio = v / sweep.robot_speed
                assert spec["speed"][0] - 1e-3 <= ratio <= spec["speed"][1] + 1e-3
        # The walking centre starts on the path.
        centre = scene.footstep_map.centre(scene.start)
        assert abs(scene.path.tracker().locate(centre).error) < 2e-3
    hashes = {scene_hash(generate(sweep, s)) for s in range(40)}
    assert len(hashes) == 40


def test_shipped_generation_is_stable():
    # The README's tables were measured on these scenes: a change here changes the family.
    # (The hashes moved when scene files gained the planner's `barrier` key, whose absence
    # hashed to the earlier 26d9bd562c68b97a / e96f6c7d5ae2d3bd; moving_crowd's when its speeds
    # were widened to 0.2-1.6x for issue 14's 0.8x-top-speed split; both again with the
    # planner's new keys: step_length, mode, horizon, beam, ...; both when the step model's
    # map became the biped's identified one.)
    assert scene_hash(generate(load_sweep("static_clutter"), 0)) == "b72d2e2d3c75b93f"
    assert scene_hash(generate(load_sweep("moving_crowd"), 7)) == "00b371ffc231f788"


def test_an_overlapping_start_is_redrawn_or_refused():
    static = MIXED.replace(
        "static = 2, head_on = 1, crossing = 1, overtaking = 1, shuttle = 1", "static = 1"
    ).replace(
        "placement = { on_path = 1, near_path = 1, clutter = 1 }", "placement = { on_path = 1 }"
    )
    # Every draw lands on the start: refused with one line, never run.
    always = loads_sweep(static.replace("along = [0.0, 0.6]", "along = [0.0, 0.02]"), source="c")
    with pytest.raises(SceneError) as exc:
        generate(always, 0)
    assert str(exc.value).startswith("c: obstacles: seed 0: could not place obstacle 0 away")
    # A good part of the draws land on the start: they are re-drawn.
    often = loads_sweep(static.replace("along = [0.0, 0.6]", "along = [0.0, 0.15]"), source="h")
    counts = [len(generate(often, seed).obstacles) for seed in range(30)]
    assert sum(counts) > 60  # the obstacles are there, placed away from the start


def test_scene_features():
    scene = generate(loads_sweep(MIXED, source="m"), 3)
    f = scene_features(scene, 0.24)
    assert f["obstacles"] == len(scene.obstacles)
    assert f["density_per_m"] == pytest.approx(len(scene.obstacles) / scene.path.length, abs=1e-4)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ('name = "mixed"', 'x.toml: name = "a b": use letters, digits, - _ . only'),
        ("[path]", "x.toml: path.colour: unknown key"),
        ("count = [0, 8]", "x.toml: obstacles.count = [8, 0]: low must be <= high"),
        ("speed = [0.2, 1.0]", "x.toml: obstacles.speed = [0.2]: must have exactly 2 items"),
        ("kinds = {", "x.toml: path.kinds = {line = 0.0, sine = 0.0, points = 0.0}: a weight"),
        ("[obstacles]", 'x.toml: planners[1].name = "p": used twice'),
        ("[[planners]]", "x.toml: planners[0].gamma = 2.0: must be <= 1"),
    ],
)
def test_sweep_file_errors_name_file_field_and_value(change, message):
    bad = {
        'name = "mixed"': 'name = "a b"',
        "[path]": '[path]\ncolour = "red"',
        "count = [0, 8]": "count = [8, 0]",
        "speed = [0.2, 1.0]": "speed = [0.2]",
        "kinds = {": "kinds = { line = 0, sine = 0, points = 0 }\n#",
        "[obstacles]": '[[planners]]\nname = "p"\n[[planners]]\nname = "p"\n[obstacles]',
        "[[planners]]": "",
    }[change]
    text = MIXED.replace(change, bad, 1)
    if change == "[[planners]]":
        text = MIXED + '[[planners]]\nname = "g"\ngamma = 2.0\n'
    with pytest.raises(SceneError) as exc:
        loads_sweep(text, source="x.toml")
    assert str(exc.value).startswith(message)


def test_longest_stall_against_brute_force():
    rng = np.random.default_rng(1)
    for _ in range(300):
        steps = rng.choice([0.0, 0.02, 0.1, -0.05], size=int(rng.integers(1, 40)))
        progress = list(np.cumsum(steps))
        eps = 0.09
        # Every pair i <= j whose best progress so far grew by less than eps.
        best = [max(progress[: k + 1]) for k in range(len(progress))]
        pairs = [
            j - i for i in range(len(best)) for j in range(i, len(best)) if best[j] - best[i] < eps
        ]
        assert longest_stall(progress, eps) == max(pairs)
    assert longest_stall([], 0.1) == 0


def test_wilson_interval():
    # Its ends solve (p_hat - p)^2 = z^2 p (1 - p) / n, the score test's boundary.
    for k, n in [(0, 10), (3, 10), (10, 10), (71, 300), (1, 2000)]:
        lo, hi = wilson(k, n)
        p_hat = k / n
        for p in (lo, hi):
            if 0.0 < p < 1.0:
                assert (p_hat - p) ** 2 == pytest.approx(Z95**2 * p * (1 - p) / n, rel=1e-9)
        assert lo <= p_hat <= hi
    assert wilson(0, 10)[1] == pytest.approx(Z95**2 / (10 + Z95**2))
    assert wilson(0, 0) == (0.0, 1.0)


def test_summary_counts_and_table():
    def row(seed, collisions, reached, error=None):
        base = {"key": f"f.{seed}", "family": "f", "planner": "p", "model": "step", "error": error}
        if error:
            return base
        outcome = {"collisions": collisions, "reached_end": reached, "stuck": not reached}
        outcome["success"] = reached and not collisions
        extra = {"falls": 0, "min_clearance_m": 0.1 - collisions, "infeasible_steps": 2}
        return {**base, **outcome, **extra, "solve_p99_ms": 1.0}

    rows = [row(0, 1, True), row(1, 0, True), row(2, 0, False), row(3, 0, True, "Boom")]
    (t,) = summarize(rows)  # rows from before blocked and route_exists: those rates are None
    assert (t["runs"], t["errors"], t["collided"], t["subset"]) == (3, 1, 1, "all")
    assert t["success_rate"] == pytest.approx(2 / 3 - 1 / 3)
    assert t["stuck_rate"] == pytest.approx(1 / 3)
    assert t["collision_ci"] == pytest.approx(list(wilson(1, 3)))
    assert (t["blocked_rate"], t["success_route_rate"]) == (None, None)
    assert t["min_clearance_m"] == pytest.approx(-0.9)
    lo, hi = wilson(1, 3)
    assert f"| f | step | all | p | 3 | 33.3% [{100 * lo:.1f}, {100 * hi:.1f}] | - |" in (
        format_table([t])
    )


def test_progress_line_counts_collisions_and_errors():
    import io

    from app.sweeps.runner import SweepProgress

    stream = io.StringIO()
    bar = SweepProgress(10, stream=stream, log_every=0.0)
    for row in [{"collisions": 2, "error": None}, {"collisions": 0, "error": "Boom"}]:
        bar.add(row)
    line = bar.line(bar.start + 4.0)
    assert "2/10 scenes" in line and "0.5 scenes/s" in line and "ETA 16s" in line
    assert line.endswith("collisions 1  errors 1")
    assert stream.getvalue().count("\n") == 2  # not a terminal: one plain line per log period
