"""``stepsafe bench controllers``: per-step solve time of the CBF-CLF program (17), per solver path.

Collects the states of closed-loop runs of the paper's systems (18) and (19) (the Fig. 2 setting:
exponential D-CBF, gamma = 0.5, c3 = 0.1, p = 100, |u| <= 20), builds program (17) at each, and
times on the same programs, in the same run and interleaved (so machine noise hits all paths
alike):

* ``rebuilt``: cvxpy + Clarabel with the problem rebuilt every step (the baseline),
* ``dpp``: cvxpy + Clarabel compiled once with Parameters,
* ``clarabel``: Clarabel's API directly (second-order cone form),
* ``nlp``: scipy SLSQP,
* ``exact``: the closed-form 1-D method.

Reports median and p99 per solve [ms], each path's speed-up over ``rebuilt`` (median ratio),
the largest input difference to ``exact``, and the time to build the rows (the same for all).
"""

from __future__ import annotations

import argparse
import json
import time

PATHS = ("rebuilt", "dpp", "clarabel", "nlp", "exact")
DPP_TARGET_MS = 1.5


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--steps", type=int, default=40, help="closed-loop steps per run")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def _programs(steps: int) -> list:
    """Programs (17) along Fig. 2's closed-loop runs of (18) and (19), and build times [s]."""
    import numpy as np

    from app.runs.figures.fig2 import GAMMA, X0S, fig2_controllers
    from controllers.cbf import simulate
    from controllers.cbf.paper_examples import system_18, system_19

    programs, build = [], []
    for system in (system_18(), system_19()):
        ctrl, _ = fig2_controllers(system, GAMMA, "exact")
        for x0 in X0S:
            for x in simulate(ctrl, np.array(x0), steps).x[:-1]:
                t = time.perf_counter()
                programs.append(ctrl.build_problem(x))
                build.append(time.perf_counter() - t)
    return programs, build


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from controllers.cbf.solvers import SOLVERS
    from controllers.errors import check

    check(args.steps >= 1, "--steps", args.steps, "expected at least 1 step")
    programs, build = _programs(args.steps)
    solvers = {name: SOLVERS[name](n=2, m=1) for name in PATHS}
    t = time.perf_counter()
    solvers["dpp"].solve(programs[0])  # compile + first solve, reported apart
    first_dpp = time.perf_counter() - t
    for name in PATHS:  # warm-up: imports, caches
        for prog in programs[:3]:
            solvers[name].solve(prog)
    times = {name: [] for name in PATHS}
    us = {name: [] for name in PATHS}
    statuses = {name: {} for name in PATHS}
    for prog in programs:
        for name in PATHS:
            t = time.perf_counter()
            sol = solvers[name].solve(prog)
            times[name].append(time.perf_counter() - t)
            statuses[name][sol.status.value] = statuses[name].get(sol.status.value, 0) + 1
            us[name].append(np.nan if sol.u is None else float(sol.u[0]))
    base = float(np.median(times["rebuilt"]))
    exact_u = np.array(us["exact"])
    result = {
        "programs": len(programs),
        "build_rows_us": {
            "p50": float(np.median(build) * 1e6),
            "p99": float(np.percentile(build, 99) * 1e6),
        },
        "dpp_compile_and_first_solve_ms": first_dpp * 1e3,
        "paths": {},
    }
    for name in PATHS:
        ts = np.array(times[name])
        diff = np.abs(np.array(us[name]) - exact_u)
        result["paths"][name] = {
            "median_ms": float(np.median(ts) * 1e3),
            "p99_ms": float(np.percentile(ts, 99) * 1e3),
            "speedup_vs_rebuilt": base / float(np.median(ts)),
            "max_abs_du_vs_exact": float(np.nanmax(diff)) if np.any(np.isfinite(diff)) else None,
            "statuses": statuses[name],
        }
    dpp_ms = result["paths"]["dpp"]["median_ms"]
    result["dpp_target_ms"] = DPP_TARGET_MS
    result["dpp_target_met"] = dpp_ms <= DPP_TARGET_MS
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    b = result["build_rows_us"]
    print(
        f"CBF-CLF program (17), {len(programs)} programs from Fig. 2 runs of (18) and (19); "
        f"building rows p50 {b['p50']:.1f} us, p99 {b['p99']:.1f} us; "
        f"DPP compile + first solve {first_dpp * 1e3:.1f} ms"
    )
    print(f"{'path':<9} {'median ms':>10} {'p99 ms':>9} {'x rebuilt':>10} {'max|du|':>9}  statuses")
    for name in PATHS:
        r = result["paths"][name]
        du = r["max_abs_du_vs_exact"]
        print(
            f"{name:<9} {r['median_ms']:>10.4f} {r['p99_ms']:>9.4f} "
            f"{r['speedup_vs_rebuilt']:>10.1f} {du if du is not None else float('nan'):>9.1e}"
            f"  {r['statuses']}"
        )
    met = "met" if result["dpp_target_met"] else "NOT met"
    print(f"DPP target {DPP_TARGET_MS} ms per step: {met} ({dpp_ms:.3f} ms median)")
    return 0
