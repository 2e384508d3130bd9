"""``stepsafe paper fig2``: the CBF-CLF controller on the paper's systems (18) and (19) (Fig. 2).

Runs the exponential D-CBF / D-CLF program (17) in closed loop from several initial states in
the safe set ``x1 >= 1.5`` and, for comparison, the same CLF without the barrier, and writes

* ``fig2a.png`` (linear system (18)) and ``fig2b.png`` (nonlinear system (19)): the state
  trajectories in the (x1, x2) plane with the unsafe region shaded red, as in the paper, and
  ``h(x_k)`` against k,
* ``fig2a.csv`` and ``fig2b.csv``: every trajectory, one row per step,
* a summary (``--json`` prints it as JSON): minimum ``h``, steps, solver statuses, solve time
  percentiles.

The parameters are module constants (README "Paper Fig. 2" lists them); ``--gamma``,
``--steps`` and ``--solver`` override the defaults.
"""

from __future__ import annotations

import argparse
import csv
import json
from collections import Counter
from pathlib import Path

# Initial states, all inside S = {x1 >= 1.5}.
X0S = ((2.0, -1.0), (3.0, 0.0), (1.6, 2.0), (2.5, 1.0), (4.0, -2.0))
GAMMA = 0.5  # exponential D-CBF rate, 0 < gamma <= 1
C3 = 0.1  # D-CLF decrease rate in dV + c3 |x|^2 <= d
P_WEIGHT = 100.0  # weight p of the CLF relaxation d^2
U_BOUND = 20.0  # |u| <= U_BOUND (eq. 14)
STEPS = 60


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--steps", type=int, default=STEPS, help="steps per run")
    parser.add_argument("--gamma", type=float, default=GAMMA, help="D-CBF rate in (0, 1]")
    parser.add_argument(
        "--solver",
        choices=["dpp", "rebuilt", "clarabel", "nlp", "exact"],
        default="dpp",
        help="solver path of the CBF-CLF program (default: cvxpy DPP + Clarabel)",
    )
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def fig2_controllers(system, gamma: float, solver: str) -> tuple:
    """The CBF-CLF controller of Fig. 2 and the same CLF without the barrier, for ``system``."""
    import numpy as np

    from controllers.cbf import CbfClfConfig, CbfClfController, ExponentialCBF, QuadraticCLF
    from controllers.cbf.paper_examples import D_18, safe_set_18

    # P from the DARE of the Jacobian at the origin: A_18 for (18), A_18 + I for (19).
    clf = QuadraticCLF.from_dare(system.jacobian(np.zeros(2)), D_18, c3=C3)
    config = CbfClfConfig(p=P_WEIGHT, u_min=-U_BOUND, u_max=U_BOUND)
    barrier = ExponentialCBF(safe_set_18(), gamma)
    return (
        CbfClfController(system, clf, barrier, config, solver=solver),
        CbfClfController(system, clf, None, config, solver=solver),
    )


def _runs(system, gamma: float, solver: str, steps: int) -> list[dict]:
    import numpy as np

    from controllers.cbf import simulate

    with_cbf, clf_only = fig2_controllers(system, gamma, solver)
    runs = []
    for i, x0 in enumerate(X0S):
        for label, ctrl in (("cbf_clf", with_cbf), ("clf_only", clf_only)):
            traj = simulate(ctrl, np.array(x0), steps)
            runs.append({"run": i, "x0": x0, "controller": label, "traj": traj})
    return runs


def _write_csv(path: Path, runs: list[dict]) -> None:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            ["run", "controller", "k", "x1", "x2", "h", "u", "d", "status", "fallback", "solve_s"]
        )
        for r in runs:
            traj = r["traj"]
            for k, x in enumerate(traj.x):
                res = traj.results[k] if k < len(traj.results) else None
                w.writerow(
                    [
                        r["run"], r["controller"], k, f"{x[0]:.10g}", f"{x[1]:.10g}",
                        f"{x[0] - 1.5:.10g}",
                        "" if res is None else f"{res.u[0]:.10g}",
                        "" if res is None else f"{res.d:.10g}",
                        "" if res is None else res.status.value,
                        "" if res is None else res.fallback.value,
                        "" if res is None else f"{res.solve_time:.3e}",
                    ]
                )  # fmt: skip


def _plot(path: Path, runs: list[dict], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, (ax, axh) = plt.subplots(1, 2, figsize=(11, 4.6))
    cbf_runs = [r for r in runs if r["controller"] == "cbf_clf"]
    all_x = np.vstack([r["traj"].x for r in runs])
    x_lo = min(-0.5, float(all_x[:, 0].min()) - 0.5)
    x_hi = float(all_x[:, 0].max()) + 0.5
    y_lo, y_hi = float(all_x[:, 1].min()) - 0.5, float(all_x[:, 1].max()) + 0.5
    ax.axvspan(x_lo, 1.5, color="red", alpha=0.18, label="unsafe: $x_1 < 1.5$")
    ax.axvline(1.5, color="red", lw=1)
    for r in runs:
        x = r["traj"].x
        if r["controller"] == "cbf_clf":
            ax.plot(x[:, 0], x[:, 1], "-o", color="tab:blue", ms=2.5, lw=1.2)
        else:
            ax.plot(x[:, 0], x[:, 1], "--", color="0.55", lw=0.9)
        ax.plot(*x[0], "ks", ms=4)
    ax.plot([], [], "-o", color="tab:blue", ms=2.5, label="CBF-CLF (17)")
    ax.plot([], [], "--", color="0.55", label="CLF only (no barrier)")
    ax.set(xlim=(x_lo, x_hi), ylim=(y_lo, y_hi), xlabel="$x_1$", ylabel="$x_2$", title=title)
    ax.legend(loc="best", fontsize=8)
    for r in runs:
        h = r["traj"].x[:, 0] - 1.5
        style = {"color": "tab:blue", "lw": 1.2} if r in cbf_runs else {"color": "0.55", "ls": "--"}
        axh.plot(h, **style)
    axh.axhspan(min(-0.5, float((all_x[:, 0] - 1.5).min())), 0, color="red", alpha=0.18)
    axh.axhline(0, color="red", lw=1)
    axh.set(xlabel="step k", ylabel="$h(x_k) = x_1 - 1.5$", title="barrier value")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _summary(runs: list[dict], gamma: float) -> dict:
    import numpy as np

    cbf = [r["traj"] for r in runs if r["controller"] == "cbf_clf"]
    clf = [r["traj"] for r in runs if r["controller"] == "clf_only"]
    # The first solve of a DPP controller compiles the problem: reported apart.
    times = np.concatenate([t.solve_times for t in cbf])[1:] * 1e3
    first_ms = float(cbf[0].solve_times[0] * 1e3)
    statuses = Counter(s for t in cbf for s in t.statuses)
    fallbacks = sum(res.fallback.value != "none" for t in cbf for res in t.results)
    # Proposition 4: h_k - (1 - gamma)^k h_0 >= 0 along every run.
    prop4 = min(
        float(np.min((t.x[:, 0] - 1.5) - (1 - gamma) ** np.arange(len(t.x)) * (t.x[0, 0] - 1.5)))
        for t in cbf
    )
    return {
        "runs": len(cbf),
        "steps": len(cbf[0].results),
        "min_h": float(min(np.min(t.x[:, 0] - 1.5) for t in cbf)),
        "min_h_clf_only": float(min(np.min(t.x[:, 0] - 1.5) for t in clf)),
        "min_prop4_margin": prop4,
        "statuses": dict(statuses),
        "fallbacks": int(fallbacks),
        "max_abs_state": float(max(np.abs(t.x).max() for t in cbf)),
        "first_solve_ms": first_ms,
        "solve_ms": {
            "p50": float(np.percentile(times, 50)),
            "p90": float(np.percentile(times, 90)),
            "p99": float(np.percentile(times, 99)),
        },
    }


def run(args: argparse.Namespace) -> int:
    from controllers.cbf.paper_examples import system_18, system_19
    from controllers.errors import check

    check(args.steps >= 1, "--steps", args.steps, "expected at least 1 step")
    args.out.mkdir(parents=True, exist_ok=True)
    summary = {
        "parameters": {
            "gamma": args.gamma, "c3": C3, "p": P_WEIGHT, "u_bound": U_BOUND,
            "x0": [list(x) for x in X0S], "solver": args.solver,
        },
    }  # fmt: skip
    panels = (
        ("fig2a", system_18(), "linear system (18)"),
        ("fig2b", system_19(), "nonlinear system (19)"),
    )
    for name, system, title in panels:
        runs = _runs(system, args.gamma, args.solver, args.steps)
        _write_csv(args.out / f"{name}.csv", runs)
        _plot(args.out / f"{name}.png", runs, f"Fig. 2: {title}, $\\gamma$ = {args.gamma:g}")
        summary[name] = _summary(runs, args.gamma)
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    p = summary["parameters"]
    print(
        f"Fig. 2 -> {args.out}  (gamma={p['gamma']:g}, c3={C3:g}, p={P_WEIGHT:g}, "
        f"|u| <= {U_BOUND:g})"
    )
    for name, _, title in panels:
        s = summary[name]
        t = s["solve_ms"]
        print(
            f"  {name} {title}: {s['runs']} runs x {s['steps']} steps, min h = {s['min_h']:.3g} "
            f"(CLF only: {s['min_h_clf_only']:.3g}), Prop. 4 margin {s['min_prop4_margin']:.3g}, "
            f"statuses {s['statuses']}, fallbacks {s['fallbacks']}, solve [ms] p50 {t['p50']:.3f} "
            f"p90 {t['p90']:.3f} p99 {t['p99']:.3f} (first solve {s['first_solve_ms']:.1f})"
        )
    return 0
