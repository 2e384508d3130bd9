"""``stepsafe paper fig7``: path following with static obstacles (Fig. 7a straight, 7b sine).

Runs the shipped scenes ``fig7a`` and ``fig7b`` (eq. 30) on the MuJoCo biped (or ``--model
step``) and writes ``fig7a.png`` and ``fig7b.png`` (path, obstacles with their inflated outline
dashed, footsteps coloured by side), the traces in ``fig7a/`` and ``fig7b/``, and
``summary.json``.
"""

from __future__ import annotations

import argparse

from app.runs.figures.paper_scene import add_arguments as _add


def add_arguments(parser: argparse.ArgumentParser) -> None:
    _add(parser)


def run(args: argparse.Namespace) -> int:
    from app.runs.figures.paper_scene import report, run_scene
    from app.runs.plot import plot_topdown

    summaries = {}
    for name, what in (("fig7a", "straight path"), ("fig7b", "sinusoidal path")):
        scene, trace, session, summary = run_scene(name, args, args.out)
        title = f"Fig. {name[3:]}: {what}, static obstacles ({session.model} model)"
        inflation = summary["inflation_m"]
        plot_topdown(scene, trace, args.out / f"{name}.png", inflation=inflation, title=title)
        summaries[name] = summary
    return report(summaries, args, args.out)
