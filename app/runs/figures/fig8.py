"""``stepsafe paper fig8``: a moving obstacle crossing the path; snapshots at several steps.

Runs the shipped scene ``fig8`` (eq. 30 with a time-varying barrier) on the MuJoCo biped (or
``--model step``) and writes ``fig8.png`` (one panel per snapshot: the footsteps so far and the
obstacle where it is at that step), ``fig8_track.png`` (the whole run with the obstacle's swept
track), the trace in ``fig8/`` and ``summary.json``.
"""

from __future__ import annotations

import argparse

from app.runs.figures.paper_scene import add_arguments as _add


def add_arguments(parser: argparse.ArgumentParser) -> None:
    _add(parser)
    parser.add_argument("--snapshots", type=int, default=6, help="number of panels (6)")


def snapshot_steps(trace, n: int, *, near: float = 1.0) -> list[int]:
    """``n`` steps to show: the first and the last, the rest spread over the steps where the
    robot is within ``near`` [m] of the obstacle (the encounter), closest approach included."""
    import numpy as np

    last = len(trace.rows) - 1
    clear = np.array([np.inf if r.clearance is None else r.clearance for r in trace.rows])
    close = np.flatnonzero(clear < near)
    lo, hi = (int(close[0]), int(close[-1])) if len(close) else (0, last)
    middle = np.linspace(lo, hi, max(n - 2, 1)).round().astype(int)
    closest = int(np.argmin(clear))
    middle[int(np.argmin(np.abs(middle - closest)))] = closest
    return sorted({0, last, *(int(k) for k in middle)})


def run(args: argparse.Namespace) -> int:
    from app.runs.figures.paper_scene import report, run_scene
    from app.runs.plot import plot_snapshots, plot_topdown

    scene, trace, session, summary = run_scene("fig8", args, args.out)
    inflation = summary["inflation_m"]
    steps = snapshot_steps(trace, args.snapshots)
    title = f"Fig. 8: moving obstacle ({session.model} model)"
    plot_snapshots(
        scene, trace, args.out / "fig8.png", steps=steps, inflation=inflation, title=title
    )
    plot_topdown(scene, trace, args.out / "fig8_track.png", inflation=inflation, title=title)
    summary["snapshot_steps"] = steps
    return report({"fig8": summary}, args, args.out)
