"""``stepsafe paper fig5``: footsteps following a sinusoidal path with the D-CLF alone (Fig. 5).

Runs the shipped scene ``fig5`` (eq. 28; no obstacles) on the MuJoCo biped (or ``--model
step``) and writes ``fig5.png`` (path and footsteps coloured by side), the trace files in
``fig5/`` and ``summary.json``.
"""

from __future__ import annotations

import argparse

from app.runs.figures.paper_scene import add_arguments as _add


def add_arguments(parser: argparse.ArgumentParser) -> None:
    _add(parser)


def run(args: argparse.Namespace) -> int:
    from app.runs.figures.paper_scene import report, run_scene
    from app.runs.plot import plot_topdown

    scene, trace, session, summary = run_scene("fig5", args, args.out)
    title = f"Fig. 5: sinusoidal path, D-CLF ({session.model} model)"
    plot_topdown(scene, trace, args.out / "fig5.png", title=title)
    return report({"fig5": summary}, args, args.out)
