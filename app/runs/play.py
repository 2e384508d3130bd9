"""``stepsafe play SCENE``: run a scene headless and write its trace, plot and summary.

``SCENE`` is a scene file, a shipped scene's name (``fig7a``) or a folder (every ``*.toml`` in
it runs and one table is printed). With ``--out DIR`` it writes ``trace.csv``, ``trace.json``
(byte-identical for the same scene and seed), ``timings.csv`` (wall-clock solve times),
``summary.json`` and ``run.png``; a folder writes one sub-folder per scene. A progress bar is
drawn on a terminal only. Exit code 0, 1 if any run collided or fell, 2 on bad input, 130 when
interrupted by Ctrl-C or SIGTERM (the trace so far is written; while the files are written,
further signals wait, so a second Ctrl-C cannot leave them half done).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scene", metavar="SCENE", help="scene file, shipped scene name, or folder")
    parser.add_argument("--model", choices=("step", "mujoco"), help="override the scene's model")
    parser.add_argument("--steps", type=int, help="run this many footsteps instead")
    parser.add_argument("--out", type=Path, help="write trace, plot and summary here")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument(
        "--timings-inline",
        action="store_true",
        help="also put solve times in trace.csv/json (then they are not byte-reproducible)",
    )
    parser.add_argument("--no-plot", action="store_true", help="skip run.png")


def _scene_files(arg: str) -> list[str] | None:
    """The ``*.toml`` files of a folder, or None when ``arg`` is not a folder."""
    p = Path(arg)
    if not p.is_dir():
        return None
    from controllers.errors import StepsafeError

    files = sorted(str(f) for f in p.glob("*.toml"))
    if not files:
        raise StepsafeError(f"{arg}: folder holds no *.toml scene files")
    return files


def run_with_progress(session, label: str) -> None:
    """Step ``session`` to its end with a progress bar (drawn only on a terminal); Ctrl-C
    stops it with every row so far complete and ``trace.interrupted`` set."""
    from app.runs.progress import Progress

    bar = Progress(session.total_steps, label=label)
    try:
        while not session.done:
            session.step()
            bar.update(len(session.trace.rows))
    except KeyboardInterrupt:
        session.trace.interrupted = True
    finally:
        bar.close()


@contextmanager
def signals_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM while the block runs (writing a trace and its plot); one that
    arrived is raised as :class:`KeyboardInterrupt` when the block ends. Off the main thread,
    where no handler can be set, the block runs as is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []

    def hold(signum: int, _frame: object) -> None:
        if not held:
            print("stepsafe: finishing the output files first", file=sys.stderr, flush=True)
        held.append(signum)

    previous = {s: signal.signal(s, hold) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if held:
        raise KeyboardInterrupt


def play_one(scene, args: argparse.Namespace, out: Path | None, label: str) -> tuple[dict, bool]:
    """Run one scene; write its files into ``out``; return (summary, interrupted)."""
    from app.runs.session import Session

    if args.steps is not None and args.steps < 1:
        from controllers.errors import ParameterError

        raise ParameterError(f"--steps = {args.steps}: must be >= 1")
    session = Session(scene, model=args.model, steps=args.steps)
    run_with_progress(session, label)
    trace = session.trace
    if out is not None:
        try:
            with signals_deferred():
                trace.write(out, timings_inline=args.timings_inline)
                if not args.no_plot:
                    from app.runs.plot import plot_run

                    inflation = float(session.planner.inflation.total)
                    plot_run(scene, trace, out / "run.png", inflation=inflation)
        except KeyboardInterrupt:  # held while writing: the run stops here, its files complete
            trace.interrupted = True
    return trace.summary(), trace.interrupted


def _print_summary(summary: dict) -> None:
    for key, value in summary.items():
        if isinstance(value, dict):
            value = ", ".join(f"{k} {_fmt(v)}" for k, v in value.items())
        print(f"{key:18s} {_fmt(value)}")


def _fmt(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if value is None:
        return "-"
    return str(value)


TABLE = [
    ("scene", "scene", 14),
    ("model", "model", 6),
    ("steps", "steps", 5),
    ("end", "reached_end", 5),
    ("coll", "collisions", 4),
    ("falls", "falls", 5),
    ("clear_m", "min_clearance_m", 8),
    ("rms_m", "path_rms_m", 7),
    ("infeas", "infeasible_steps", 6),
]


def _print_table(summaries: list[dict]) -> None:
    print("  ".join(f"{h:>{w}s}" for h, _, w in TABLE) + "  solve_p50_ms")
    for s in summaries:
        cells = [f"{_fmt(s[k]):>{w}s}" for _, k, w in TABLE]
        print("  ".join(cells) + f"  {_fmt(s['solve_time']['p50_ms']):>12s}")


def run(args: argparse.Namespace) -> int:
    from app.runs.walkers import check_start
    from app.scenes.scene import load_scene

    files = _scene_files(args.scene)
    many = files is not None
    scenes = [(f, load_scene(f)) for f in (files or [args.scene])]  # fail fast on bad input
    for name, scene in scenes:  # MuJoCo: the whole standing body clear, as scene check says
        check_start(scene, model=args.model, source=name)
    summaries, interrupted = [], False
    for name, scene in scenes:
        stem = Path(name).stem
        out = None if args.out is None else (args.out / stem if many else args.out)
        summary, interrupted = play_one(scene, args, out, label=stem)
        summaries.append(summary)
        if interrupted:
            break
    if args.json:
        json.dump(summaries if many else summaries[0], sys.stdout, indent=1)
        sys.stdout.write("\n")
    elif many:
        _print_table(summaries)
    else:
        _print_summary(summaries[0])
    if interrupted:
        where = f"; the trace so far is in {args.out}" if args.out is not None else ""
        steps = summaries[-1]["steps"]
        print(f"stepsafe: interrupted after {steps} steps{where}", file=sys.stderr)
        return 130
    bad = any(s["collisions"] or s["falls"] for s in summaries)
    return 1 if bad else 0
