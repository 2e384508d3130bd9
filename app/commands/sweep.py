"""``stepsafe sweep generate|run|report``: generated scene families, run at scale, a safety table.

- ``generate SWEEP --n N --out DIR`` writes scenes ``seed .. seed + N - 1`` of a sweep file as
  scene TOML files (``FAMILY-SEED.toml``, the first planner setting and model).
- ``run SWEEP...|FOLDER [--n N] [--workers W | --scheduler ADDRESS] [--out DIR] [--resume]
  [--planners NAME,...] [--model M] [--traces failures|all|none]`` runs every scene x planner
  setting x model of the sweep files (or every scene of a folder, as it is) on W local
  processes (default: the cores) or an existing Dask cluster, streaming one row per run to
  ``DIR/rows.jsonl`` (see :mod:`app.sweeps.runner`; progress with the ETA on stderr, redrawn
  on a terminal, a line every 30 s otherwise), then prints the table. ``--planners`` runs
  only those settings of each sweep file; ``--traces`` saves the trace of the failed runs
  (default), of every run, or of none. Exit 0; 2 on bad input; 130 when interrupted (every
  finished row is on disk: ``--resume``).
- ``report DIR [--json] [--no-plot]`` prints the safety tables (the planner settings side by
  side, then every entry; :mod:`app.sweeps.report`) and writes ``report.md``, ``report.json``
  and the PNG plots into DIR.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="sweep_command", metavar="WHAT", required=True)
    gen = sub.add_parser("generate", help="write a sweep's scenes as TOML scene files")
    gen.add_argument("sweep", metavar="SWEEP", help="sweep file (TOML) or a shipped name")
    gen.add_argument("--n", type=int, help="number of scenes (default: the file's count)")
    gen.add_argument("--out", type=Path, required=True, help="folder for the scene files")

    run = sub.add_parser("run", help="run sweeps (or a folder of scenes) and stream the rows")
    run.add_argument(
        "sources",
        nargs="+",
        metavar="SWEEP|FOLDER",
        help="sweep files (or shipped names: static_clutter, moving_crowd) or one scene folder",
    )
    run.add_argument("--n", type=int, help="scenes per sweep file (default: its count)")
    run.add_argument("--workers", type=int, help="local worker processes (default: the cores)")
    run.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler, tcp://host:8786")
    run.add_argument("--out", type=Path, default=Path("sweep_out"), help="output folder")
    run.add_argument("--resume", action="store_true", help="skip the runs already in --out")
    run.add_argument("--model", choices=("step", "mujoco"), help="run this model only")
    run.add_argument(
        "--planners",
        metavar="NAME,...",
        help="run only these planner settings of each sweep file (e.g. horizon)",
    )
    run.add_argument(
        "--traces",
        choices=("failures", "all", "none"),
        default="failures",
        help="save the traces of the failed runs (default), of every run, or none",
    )
    run.add_argument("--no-report", action="store_true", help="skip the table and plots")

    rep = sub.add_parser("report", help="the safety table and plots of a sweep folder")
    rep.add_argument("dir", type=Path, metavar="DIR", help="folder written by sweep run")
    rep.add_argument("--json", action="store_true", help="print the report as JSON")
    rep.add_argument("--no-plot", action="store_true", help="skip the PNG plots")


def _check_n(n: int | None) -> None:
    from controllers.errors import ParameterError

    if n is not None and n < 1:
        raise ParameterError(f"--n = {n}: must be >= 1")


def _generate(args: argparse.Namespace) -> int:
    from app.scenes.scene import dump_scene
    from app.sweeps.family import generate, load_sweep

    _check_n(args.n)
    sweep = load_sweep(args.sweep)
    args.out.mkdir(parents=True, exist_ok=True)
    seeds = sweep.seeds(args.n)
    for seed in seeds:
        (args.out / f"{sweep.name}-{seed}.toml").write_text(dump_scene(generate(sweep, seed)))
    print(
        f"{len(seeds)} scenes of {sweep.name} (seeds {seeds.start}..{seeds.stop - 1}) in {args.out}"
    )
    return 0


def _planners(text: str | None) -> tuple[str, ...] | None:
    """The ``--planners`` names (comma-separated, each once), or None for all."""
    from controllers.errors import ParameterError

    if text is None:
        return None
    names = tuple(n.strip() for n in text.split(","))
    if not all(names) or len(set(names)) != len(names):
        raise ParameterError(f"--planners = {text!r}: give names separated by commas, each once")
    return names


def _jobs(args: argparse.Namespace) -> list:
    from dataclasses import replace

    from app.sweeps.family import load_sweep
    from app.sweeps.jobs import folder_jobs, sweep_jobs
    from controllers.errors import ParameterError

    planners = _planners(args.planners)
    folders = [s for s in args.sources if Path(s).is_dir()]
    if folders and len(args.sources) > 1:
        raise ParameterError(f"{folders[0]}: a folder runs alone (give one folder or sweep files)")
    if folders and planners is not None:
        raise ParameterError(
            f"--planners = {args.planners!r}: not with a scene folder (each scene runs with "
            "its own planner)"
        )
    if folders:
        jobs = folder_jobs(Path(folders[0]), args.n, args.model)
    else:
        models = None if args.model is None else (args.model,)
        jobs = [
            job
            for s in args.sources
            for job in sweep_jobs(load_sweep(s), args.n, models, planners=planners)
        ]
    keep = {"failures": (True, False), "all": (True, True), "none": (False, False)}
    failed, every = keep[args.traces]
    return [replace(j, keep_trace=failed, all_traces=every) for j in jobs]


def _run(args: argparse.Namespace) -> int:
    from app.sweeps.report import format_comparison, report
    from app.sweeps.runner import run_sweep
    from controllers.errors import ParameterError

    _check_n(args.n)
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers = {args.workers}: must be >= 1")
    if args.workers is not None and args.scheduler:
        raise ParameterError("--workers: not with --scheduler (the cluster has its workers)")
    jobs = _jobs(args)
    result = run_sweep(
        jobs, args.out, workers=args.workers, scheduler=args.scheduler, resume=args.resume
    )
    rate = result.done / result.elapsed_s if result.elapsed_s > 0 else 0.0
    print(
        f"stepsafe: {result.done} runs in {result.elapsed_s:.1f} s ({rate:.2f}/s), "
        f"{result.skipped} already done, {result.total} in the sweep; rows in {args.out}",
        file=sys.stderr,
    )
    if result.interrupted:
        print(f"stepsafe: interrupted; continue with --resume --out {args.out}", file=sys.stderr)
        return 130
    if not args.no_report:
        doc = report(args.out)
        print(format_comparison(doc["table"], doc["planners"]), end="")
    return 0


def _report(args: argparse.Namespace) -> int:
    from app.sweeps.report import markdown, report

    doc = report(args.dir, plot=not args.no_plot)
    if args.json:
        json.dump(doc, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(markdown(doc["table"], doc["planners"]), end="")
        if doc["errors"]:
            print(f"{len(doc['errors'])} runs raised; first: {doc['errors'][0]['error']}")
    return 0


def run(args: argparse.Namespace) -> int:
    return {"generate": _generate, "run": _run, "report": _report}[args.sweep_command](args)
