"""The ``stepsafe`` command line.

Each subcommand lives in its own module exposing ``add_arguments(parser)`` and
``run(args) -> int``. Those modules keep heavy imports (cvxpy, mujoco, viser) inside ``run`` so
``stepsafe --help`` stays fast. Any :class:`controllers.errors.StepsafeError`, and any
``OSError`` (an output folder that cannot be written), becomes one line on stderr and exit
code 2; argparse usage errors also exit 2. Ctrl-C and SIGTERM exit 130.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

# (group, name) -> module. A group of None is a top-level command.
COMMANDS: dict[tuple[str | None, str], tuple[str, str]] = {
    (None, "play"): ("app.runs.play", "run a scene headless: trace (CSV/JSON), plot and summary"),
    ("scene", "check"): ("app.commands.scene_check", "validate scene files against the schema"),
    ("scene", "schema"): ("app.commands.scene_schema", "print the JSON Schema of scene files"),
    ("paper", "fig5"): ("app.runs.figures.fig5", "Fig. 5: sinusoidal path, D-CLF only"),
    ("paper", "fig7"): (
        "app.runs.figures.fig7",
        "Fig. 7: straight and sinusoidal paths, obstacles",
    ),
    ("paper", "fig8"): ("app.runs.figures.fig8", "Fig. 8: a moving obstacle crossing the path"),
    ("paper", "fig4"): ("app.runs.figures.fig4", "Fig. 4: the biped walking turns and a circle"),
    (None, "robot"): (
        "app.commands.robot_identify",
        "identify the biped's stride model and footstep map",
    ),
    ("bench", "robot"): (
        "app.commands.benches.robot",
        "biped endurance, tracking, map error, speed, pushes",
    ),
    ("bench", "planner"): (
        "app.commands.benches.planner",
        "navigation solve time, exact vs cvxpy/clarabel",
    ),
    (None, "serve"): ("app.web.serve", "the web app: edit a scenario live, the biped walks it"),
    ("bench", "server"): (
        "app.commands.benches.server",
        "web app: real time, update rate, edit latency",
    ),
    ("paper", "fig2"): (
        "app.runs.figures.fig2",
        "Fig. 2: CBF-CLF on the linear (18), nonlinear (19)",
    ),
    ("bench", "soak"): (
        "app.commands.benches.soak",
        "web app: minutes of random edits from tabs (memory, time, tracebacks)",
    ),
    ("bench", "controllers"): (
        "app.commands.benches.controllers",
        "CBF-CLF (17) solve time per solver",
    ),
    (None, "sweep"): (
        "app.commands.sweep",
        "generated scene families at scale (local cores or Dask): rows and a safety table",
    ),
}

GROUPS = {
    "paper": "reproduce a figure of the paper",
    "bench": "measure speed (figures as ratios against a baseline measured in the same run)",
    "scene": "validate scene files and print their schema",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="stepsafe",
        description="Safety-critical footstep planning for bipedal robots with discrete-time CBFs.",
    )
    top = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    groups: dict[str, argparse._SubParsersAction] = {}
    for (group, name), (module_name, help_text) in COMMANDS.items():
        if group is None:
            sub = top.add_parser(name, help=help_text, description=help_text)
        else:
            if group not in groups:
                gp = top.add_parser(group, help=GROUPS[group], description=GROUPS[group])
                groups[group] = gp.add_subparsers(dest="subcommand", metavar="WHAT", required=True)
            sub = groups[group].add_parser(name, help=help_text, description=help_text)
        module = importlib.import_module(module_name)
        module.add_arguments(sub)
        sub.set_defaults(run_command=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    # SIGTERM (kill, a service manager) stops a command as Ctrl-C does: `play` keeps its trace.
    # Set first, and the parser built inside the try, so a signal during start-up (importing
    # the commands) ends in one line too, not a traceback.
    previous = _on_sigterm(signal.default_int_handler)
    try:
        return _main(argv)
    except KeyboardInterrupt:
        print("stepsafe: interrupted", file=sys.stderr)
        return 130
    finally:
        _on_sigterm(previous)


def _on_sigterm(handler: Any) -> Any:
    """Set the SIGTERM handler (main thread only); return the previous one."""
    if handler is None or threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, handler)


def _main(argv: Sequence[str] | None) -> int:
    from controllers.errors import StepsafeError

    args = build_parser().parse_args(argv)
    try:
        return int(args.run_command(args) or 0)
    except StepsafeError as exc:
        print(f"stepsafe: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. an output folder that cannot be created or written
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"stepsafe: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
