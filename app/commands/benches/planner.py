"""``stepsafe bench planner``: per-step solve time of the navigation program (eq. 30).

Builds realistic one-step programs with the planner itself (a stance foot among K random
elliptic obstacles, a sinusoidal path) for K = 1, 10, 100, 1000 and times, on the same
programs and in the same run, the exact 1-D solver (:mod:`controllers.navigation.exact`), the cvxpy
DPP reference with tangent rows compiled once per K (:mod:`controllers.navigation.solver_cvxpy`)
and clarabel
called directly with the same tangent rows (:mod:`controllers.navigation.solver_clarabel`). Reports
median
and p99 per solve [us] and each method's median as a ratio to cvxpy DPP, plus the exact
solver's growth from K = 10 to K = 1000 and how often the exact optimum beat the tangent one.
Building the rows is timed apart (it is the same for every method), and so is the whole
:meth:`NavigationPlanner.decide` on the same scenes (path tracking, rows, the exact solve, the
check on the footstep map, re-linearizations and fallbacks): the per-step cost a user pays.
The same scenes with eq. 29 on containment ellipses (the old default) are timed for comparison.
"""

from __future__ import annotations

import argparse
import json
import math
import time

KS = (1, 10, 100, 1000)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--problems", type=int, default=100, help="programs per K")
    parser.add_argument(
        "--repeat",
        type=int,
        default=5,
        help="timed solves per program (exact; planner vs MPC: best of min(repeat, 3))",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the random scenes")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument(
        "--situations", type=int, default=100, help="situations per case (planner vs MPC section)"
    )
    parser.add_argument(
        "--horizon", type=int, default=None, help="N of the horizon mode and the MPC baseline"
    )
    parser.add_argument(
        "--quick", action="store_true", help="a few programs and situations (a smoke run)"
    )


def _problems(k: int, n: int, rng) -> tuple[list, list, list]:
    """``n`` programs with ``k`` obstacles each, the row-building times [s] and the
    ``(planner, stance step)`` pairs they were built from."""
    from controllers.navigation.footstep_map import Footstep
    from controllers.navigation.obstacles import Ellipse, Obstacle
    from controllers.navigation.paths import FunctionPath
    from controllers.navigation.planner import NavigationPlanner, PlannerConfig
    from robot.identified import walker_map

    fmap = walker_map()
    path = FunctionPath("sine", amplitude=0.5, x_start=-50.0, x_end=50.0)
    half = 0.75 * math.sqrt(k) + 1.0  # keeps the obstacle density about constant
    out, build, scenes = [], [], []
    while len(out) < n:
        step = Footstep(0.0, float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-0.5, 0.5)), "left")
        centres = rng.uniform(-half, half, (k, 2))
        centres[:, 0] += 0.6 * half  # most of them ahead of the robot
        if rng.uniform() < 0.5:  # half the programs have an obstacle right at the next step
            centres[0] = fmap.centre(fmap.next(step, 0.0)) + rng.uniform(-0.5, 0.5, 2)
        obstacles = [
            Obstacle(Ellipse(tuple(c), tuple(rng.uniform(0.05, 0.3, 2)), float(rng.uniform(-3, 3))))
            for c in centres
        ]
        planner = NavigationPlanner(
            PlannerConfig(mode="paper", p=1e4), footstep_map=fmap, path=path, obstacles=obstacles
        )
        if planner.barrier_values(step, 0.0).min() <= 0.0:
            continue  # the robot must start outside every obstacle
        planner.tracker.update(fmap.centre(step))
        t0 = time.perf_counter()
        problem = planner.build_problem(step, 0.0)
        build.append(time.perf_counter() - t0)
        out.append(problem)
        scenes.append((planner, step))
    return out, build, scenes


def _time_decide(scenes, repeat: int) -> list:
    """Best of ``repeat`` wall times [s] of ``planner.decide(step, 0)`` per scene, each from a
    reset tracker (so every repeat makes the same decision)."""
    times = []
    for planner, step in scenes:
        best = math.inf
        for _ in range(repeat):
            planner.reset()
            t0 = time.perf_counter()
            planner.decide(step, 0.0)
            best = min(best, time.perf_counter() - t0)
        times.append(best)
    return times


def _time(solver, problems, repeat: int) -> tuple[list, list]:
    times, sols = [], []
    for problem in problems:
        best = math.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            sol = solver(problem)
            best = min(best, time.perf_counter() - t0)
        times.append(best)
        sols.append(sol)
    return times, sols


def _constrained(sol) -> bool:
    """A barrier mattered: active at the optimum, or no heading passed."""
    return bool(sol.active.any()) or sol.status != "optimal"


def _tol(sol) -> float:
    return 1e-6 * (1.0 + abs(sol.objective))  # the interior-point solvers' accuracy


def _stats(times) -> dict:
    import numpy as np

    t = np.asarray(times) * 1e6
    return {"median_us": float(np.median(t)), "p99_us": float(np.percentile(t, 99))}


def _containment(scenes, repeat: int) -> dict:
    """The same scenes with eq. 29 on containment ellipses (``barrier="containment"``, the
    planner before the distance barrier): exact-solve and decide times, infeasible share."""
    from dataclasses import replace

    import numpy as np

    from controllers.navigation.exact import solve
    from controllers.navigation.planner import NavigationPlanner
    from controllers.results import Status

    old, problems = [], []
    for planner, step in scenes:
        p = NavigationPlanner(
            replace(planner.config, barrier="containment"),
            footstep_map=planner.footstep_map,
            path=planner.path,
            obstacles=planner.obstacles,
        )
        p.tracker.update(p.footstep_map.centre(step))
        problems.append(p.build_problem(step, 0.0))
        old.append((p, step))
    t_exact, sols = _time(solve, problems, repeat)
    return {
        "exact": _stats(t_exact),
        "decide": _stats(_time_decide(old, repeat)),
        "infeasible_fraction": float(np.mean([s.status == Status.INFEASIBLE for s in sols])),
    }


def measure(problems_per_k: int, repeat: int, seed: int) -> dict:
    import numpy as np

    from controllers.navigation.exact import solve
    from controllers.navigation.solver_clarabel import ClarabelSolver
    from controllers.navigation.solver_cvxpy import CvxpySolver
    from controllers.results import Status

    rng = np.random.default_rng(seed)
    cvx, cla = CvxpySolver(), ClarabelSolver()
    result: dict = {"problems_per_k": problems_per_k, "seed": seed, "by_k": {}}
    for k in KS:
        problems, build, scenes = _problems(k, problems_per_k, rng)
        cvx.program(k)
        cvx(problems[0])  # compile and first solve outside the timing
        cla(problems[0])
        solve(problems[0])
        t_exact, s_exact = _time(solve, problems, repeat)
        t_cvx, s_cvx = _time(cvx, problems, 1)
        t_cla, _ = _time(cla, problems, 1)
        _time_decide(scenes[:1], 1)  # warm-up outside the timing
        t_decide = _time_decide(scenes, repeat)
        both = [
            (a, b)
            for a, b in zip(s_exact, s_cvx, strict=True)
            if a.status == Status.OPTIMAL and b.status == Status.OPTIMAL
        ]
        hard = [t for t, sol in zip(t_exact, s_exact, strict=True) if _constrained(sol)]
        row = {
            "build_rows": _stats(build),
            "decide": _stats(t_decide),
            "exact": _stats(t_exact),
            "exact_constrained": _stats(hard) if hard else None,
            "cvxpy_dpp": _stats(t_cvx),
            "clarabel": _stats(t_cla),
            "active_fraction": float(np.mean([s.active.any() for s in s_exact])),
            "infeasible_fraction": float(np.mean([s.status == Status.INFEASIBLE for s in s_exact])),
            "exact_better_fraction": float(
                np.mean([a.objective < b.objective - _tol(b) for a, b in both]) if both else 0.0
            ),
            "exact_worse_count": int(sum(a.objective > b.objective + _tol(b) for a, b in both)),
        }
        row["containment"] = _containment(scenes, repeat)
        base = row["cvxpy_dpp"]["median_us"]
        for name in ("exact", "cvxpy_dpp", "clarabel"):
            row[name]["ratio_to_cvxpy_dpp"] = row[name]["median_us"] / base
        row["decide"]["ratio_to_exact"] = row["decide"]["median_us"] / row["exact"]["median_us"]
        result["by_k"][str(k)] = row
    by = result["by_k"]
    result["exact_growth_10_to_1000"] = (
        by["1000"]["exact"]["median_us"] / by["10"]["exact"]["median_us"]
    )
    result["targets"] = {
        "exact_k10_within_25us": by["10"]["exact"]["median_us"] <= 25.0,
        "exact_k10_40x_faster_than_cvxpy_dpp": by["10"]["exact"]["ratio_to_cvxpy_dpp"] <= 1 / 40,
        "exact_at_most_linear_in_k": result["exact_growth_10_to_1000"] <= 100.0,
    }
    return result


def run(args: argparse.Namespace) -> int:
    from app.commands.benches import planner_horizon
    from controllers.errors import check

    if args.quick:
        args.problems, args.repeat, args.situations = 10, 1, 5
    check(args.problems >= 10, "--problems", args.problems, "must be >= 10")
    check(args.repeat >= 1, "--repeat", args.repeat, "must be >= 1")
    check(args.situations >= 1, "--situations", args.situations, "must be >= 1")
    horizon = planner_horizon.default_horizon() if args.horizon is None else args.horizon
    check(1 <= horizon <= 50, "--horizon", horizon, "must be in [1, 50]")
    result = measure(args.problems, args.repeat, args.seed)
    result["horizon_comparison"] = planner_horizon.measure(
        args.situations, horizon, args.seed, min(args.repeat, 3)
    )
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"navigation program (eq. 30), {args.problems} programs per K, seed {args.seed}")
    print(f"{'K':>5} {'method':<10} {'median us':>10} {'p99 us':>10} {'x cvxpy DPP':>12}")
    for k, row in result["by_k"].items():
        for name in ("exact", "clarabel", "cvxpy_dpp"):
            r = row[name]
            print(
                f"{k:>5} {name:<10} {r['median_us']:>10.1f} {r['p99_us']:>10.1f} "
                f"{r['ratio_to_cvxpy_dpp']:>12.4f}"
            )
        hard = row["exact_constrained"]
        if hard is not None:
            print(
                f"{'':>5} {'exact, barrier active or infeasible':<10}: median "
                f"{hard['median_us']:.1f} us, p99 {hard['p99_us']:.1f} us"
            )
        print(
            f"{'':>5} rows built in {row['build_rows']['median_us']:.1f} us (median); "
            f"active {row['active_fraction']:.0%}, infeasible {row['infeasible_fraction']:.0%}, "
            f"exact better than tangent {row['exact_better_fraction']:.0%}, "
            f"worse {row['exact_worse_count']}"
        )
        dec = row["decide"]
        print(
            f"{'':>5} {'decide':<10} {dec['median_us']:>10.1f} {dec['p99_us']:>10.1f} "
            f"{'':>12} ({dec['ratio_to_exact']:.1f}x the exact solve; the whole planner step)"
        )
    for k, row in result["by_k"].items():
        c = row["containment"]
        print(
            f"{k:>5} containment (eq. 29, old default): exact {c['exact']['median_us']:.1f} us, "
            f"decide {c['decide']['median_us']:.1f} us (median), infeasible "
            f"{c['infeasible_fraction']:.0%} (distance barrier: {row['infeasible_fraction']:.0%})"
        )
    print(f"exact solver growth K=10 -> 1000: {result['exact_growth_10_to_1000']:.1f}x")
    for name, ok in result["targets"].items():
        print(f"target {name}: {'met' if ok else 'NOT met'}")
    planner_horizon.report(result["horizon_comparison"])
    return 0
