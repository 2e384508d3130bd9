"""The horizon planner's ``decide`` time at K = 1, 10, 100 obstacles, in closed loop.

Run: ``PYTHONPATH=$PWD python -m app.commands.benches.horizon [--scenes 5] [--steps 40]``.

Each scene: the robot walks a sine path on the footstep map (the map is the plant) among K
random ellipses (30 % of them moving at up to 0.2 m/s), spread so the density stays about
constant; every ``decide`` is timed (CPU time of this process, and wall time). Prints p50/p99
per K and the collision count by the exact sole and swing checks.
"""

from __future__ import annotations

import argparse
import json
import math
import time


def _scene(k: int, seed: int):
    import numpy as np

    from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle

    rng = np.random.default_rng(seed)
    half = 0.75 * math.sqrt(k) + 1.0
    out = []
    while len(out) < k:
        c = (float(rng.uniform(0.5, 0.5 + 2 * half)), float(rng.uniform(-half, half)))
        if math.hypot(c[0], c[1]) < 0.9:
            continue
        e = Ellipse(c, tuple(rng.uniform(0.05, 0.3, 2)), float(rng.uniform(-3, 3)))
        if rng.random() < 0.3:
            out.append(Obstacle(e, ConstantVelocity(tuple(rng.uniform(-0.2, 0.2, 2)))))
        else:
            out.append(Obstacle(e))
    return out


def measure(k: int, scenes: int, steps: int, mode: str = "horizon") -> dict:
    import numpy as np

    from controllers.navigation.footprint import sole_distance, swing_distance
    from controllers.navigation.footstep_map import Footstep
    from controllers.navigation.limits import StepLimits
    from controllers.navigation.paths import FunctionPath
    from controllers.navigation.planner import NavigationPlanner, PlannerConfig
    from robot.identified import walker_map

    fmap = walker_map()
    path = FunctionPath("sine", amplitude=0.5, x_start=-1.0, x_end=60.0)
    cpu, wall, collisions = [], [], 0
    for seed in range(scenes):
        obstacles = _scene(k, seed)
        planner = NavigationPlanner(
            PlannerConfig(mode=mode),
            footstep_map=fmap,
            path=path,
            obstacles=obstacles,
            limits=StepLimits(),
        )
        step, t = Footstep(0.0, 0.1, 0.0, "left"), 0.0
        other = fmap.next(step, 0.0, stop=True)
        hit = False
        for _ in range(steps):
            c0, w0 = time.process_time(), time.perf_counter()
            d = planner.decide(step, t)
            cpu.append(time.process_time() - c0)
            wall.append(time.perf_counter() - w0)
            nxt, t1 = d.next_step, t + fmap.step_time
            for o in obstacles:
                near = math.hypot(*(o.center_at(t1) - nxt.position)) < 2.0 + max(
                    o.ellipse.semi_axes
                )
                if near and (
                    sole_distance(o, nxt, t1) < 0 or swing_distance(o, other, nxt, t, t1) < 0
                ):
                    hit = True
            other, step, t = step, nxt, t1
        collisions += hit

    def stats(v):
        a = np.asarray(v) * 1e3
        return {"p50_ms": float(np.median(a)), "p99_ms": float(np.percentile(a, 99))}

    return {
        "k": k,
        "decides": len(cpu),
        "cpu": stats(cpu),
        "wall": stats(wall),
        "runs_with_collision": int(collisions),
        "runs": scenes,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=5)
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--k", type=int, nargs="*", default=[1, 10, 100])
    parser.add_argument("--mode", choices=("horizon", "paper"), default="horizon")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = [measure(k, args.scenes, args.steps, args.mode) for k in args.k]
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for r in rows:
            print(
                f"K={r['k']:4d} decide cpu p50 {r['cpu']['p50_ms']:.2f} ms p99 "
                f"{r['cpu']['p99_ms']:.2f} ms | wall p50 {r['wall']['p50_ms']:.2f} ms p99 "
                f"{r['wall']['p99_ms']:.2f} ms | runs with a collision "
                f"{r['runs_with_collision']}/{r['runs']} ({r['decides']} decides)"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
