"""Shared by ``stepsafe paper fig5|fig7|fig8``: run a shipped paper scene and write its outputs.

The figures load the shipped scenes (``static_scenes/fig*.toml``), so the scene files are the
one source of truth for what each figure runs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

SUMMARY_KEYS = (
    "steps",
    "reached_end",
    "collisions",
    "falls",
    "min_clearance_m",
    "path_rms_m",
    "infeasible_steps",
    "fallback_steps",
    "stop_steps",
    "max_motion_between_checks_m",
    "solve_time",
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument(
        "--model", choices=("step", "mujoco"), default="mujoco", help="what walks (mujoco)"
    )
    parser.add_argument("--steps", type=int, help="run this many footsteps instead (previews)")


def run_scene(name: str, args: argparse.Namespace, out: Path) -> tuple[Any, Any, Any, dict]:
    """Run shipped scene ``name``; write its trace files into ``out``/``name``.

    Returns ``(scene, trace, session, summary)``.
    """
    from app.runs.play import run_with_progress, signals_deferred
    from app.runs.session import Session
    from app.scenes.scene import load_shipped

    scene = load_shipped(name)
    session = Session(scene, model=args.model, steps=args.steps)
    run_with_progress(session, name)
    try:
        with signals_deferred():
            session.trace.write(out / name)
    except KeyboardInterrupt:
        session.trace.interrupted = True
    if session.trace.interrupted:
        n = len(session.trace.rows)
        print(
            f"stepsafe: interrupted after {n} steps; the trace so far is in {out / name}",
            file=sys.stderr,
        )
        raise SystemExit(130)
    summary = {k: session.trace.summary()[k] for k in SUMMARY_KEYS}
    summary["model"] = session.model
    summary["inflation_m"] = float(session.planner.inflation.total)
    return scene, session.trace, session, summary


def report(summaries: dict[str, dict], args: argparse.Namespace, out: Path) -> int:
    """Write ``summary.json``, print the summaries; 1 if any run collided or fell."""
    out.mkdir(parents=True, exist_ok=True)
    text = json.dumps(summaries, indent=1, allow_nan=False) + "\n"
    (out / "summary.json").write_text(text)
    if args.json:
        sys.stdout.write(text)
    else:
        for name, s in summaries.items():
            t = s["solve_time"]
            print(
                f"{name}: {s['steps']} steps on {s['model']}, reached end {s['reached_end']}, "
                f"collisions {s['collisions']}, falls {s['falls']}, "
                f"min clearance {_m(s['min_clearance_m'])}, path RMS {_m(s['path_rms_m'])}, "
                f"infeasible steps {s['infeasible_steps']}, "
                f"solve p50/p99 {_ms(t['p50_ms'])}/{_ms(t['p99_ms'])}"
            )
        print(f"wrote {out}")
    bad = any(s["collisions"] or s["falls"] for s in summaries.values())
    return 1 if bad else 0


def _m(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f} m"


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f} ms"
