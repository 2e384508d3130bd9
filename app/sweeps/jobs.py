"""Jobs of a sweep (one scene, one planner setting, one model) and the worker that runs one.

A :class:`Job` is plain data: the scene as TOML text plus what the row needs, so it can go to a
local worker process or to a Dask worker on another machine (which needs only stepsafe
importable). :func:`run_job` is the worker's entry point; it never raises for a failing scene:
the exception becomes the row's ``error``.

Row fields (one JSON object per job; units in the names): ``key``, ``family``, ``scene``,
``seed``, ``scene_hash``, ``model``, ``planner``, ``planner_settings``, the scene features
(``path_length_m``, ``obstacles``, ``moving``, ``density_per_m``, ``max_speed_ratio``),
``max_steps``, ``steps``, ``reached_end``, ``collisions`` (touchdowns that collided),
``min_clearance_m``, ``falls``, ``stuck`` and ``longest_stall_steps``, ``infeasible_steps``,
``fallbacks`` (count per fallback), ``solve_p50_ms``, ``solve_p99_ms``, ``wall_s``,
``success`` (reached the end, no collision, no fall), ``error``; the runner adds ``saved``
(the replayable scene file) to runs that collided, fell or got stuck.
"""

from __future__ import annotations

import re
import time
import traceback
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from app.scenes.scene import Scene, dump_scene, load_scene, loads_scene
from app.sweeps.family import Sweep, generate, scene_features, scene_hash
from app.sweeps.format import ROBOT_SPEED
from controllers.errors import StepsafeError
from controllers.navigation.footstep_map import Footstep

WALL_FIELDS = ("wall_s", "solve_p50_ms", "solve_p99_ms")
"""Row fields measured on the wall clock: the only ones that differ between two runs."""


@dataclass(frozen=True)
class Job:
    """One run to do. ``scene_toml`` is the exact scene (planner and model applied)."""

    key: str
    family: str
    scene: str
    seed: int
    model: str
    planner: str
    planner_settings: dict[str, Any]
    scene_toml: str
    scene_hash: str
    features: dict[str, Any]
    stuck_steps: int = 30
    stuck_progress: float = 0.1
    keep_trace: bool = field(default=True, compare=False)


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", text) or "_"


def _job(
    scene: Scene, *, family: str, ident: str, planner: str, settings: dict, run: dict, speed: float
) -> Job:
    return Job(
        key=f"{family}.{_safe(ident)}.{planner}.{scene.model}",
        family=family,
        scene=scene.name,
        seed=scene.seed,
        model=scene.model,
        planner=planner,
        planner_settings=dict(settings),
        scene_toml=dump_scene(scene),
        scene_hash=scene_hash(scene),
        features=scene_features(scene, speed),
        stuck_steps=run["stuck_steps"],
        stuck_progress=run["stuck_progress"],
    )


def sweep_jobs(
    sweep: Sweep, n: int | None = None, models: tuple[str, ...] | None = None
) -> list[Job]:
    """Every (seed, planner setting, model) of the first ``n`` scenes of ``sweep`` (``models``
    replaces the file's list)."""
    jobs = []
    for seed in sweep.seeds(n):
        base = generate(sweep, seed)
        for setting in sweep.planners:
            for model in models or sweep.models:
                scene = base.with_(planner=setting.config, model=model)
                jobs.append(
                    _job(
                        scene,
                        family=sweep.name,
                        ident=str(seed),
                        planner=setting.name,
                        settings=setting.overrides,
                        run=sweep.run,
                        speed=sweep.robot_speed,
                    )
                )
    return jobs


def folder_jobs(folder: Path, n: int | None = None, model: str | None = None) -> list[Job]:
    """The ``*.toml`` scenes of ``folder`` (sorted; the first ``n``), each run as it is (its
    own planner, setting ``"scene"``; its own model unless ``model``). The family is the
    folder's name; the stuck detector uses the sweep defaults."""
    from app.sweeps.format import SWEEP

    files = sorted(folder.glob("*.toml"))
    if not files:
        raise StepsafeError(f"{folder}: folder holds no *.toml scene files")
    run_defaults = SWEEP.model_fields["run"].default_factory().model_dump()
    family = _safe(folder.resolve().name)
    jobs = []
    for f in files[:n]:
        scene = load_scene(f)
        if model is not None:
            scene = scene.with_(model=model)
        jobs.append(
            _job(
                scene,
                family=family,
                ident=f.stem,
                planner="scene",
                settings={},
                run=run_defaults,
                speed=ROBOT_SPEED,
            )
        )
    return jobs


def longest_stall(progress: list[float], eps: float) -> int:
    """Longest stretch ``j - i`` [footsteps] over which the best path progress so far [m]
    grew by less than ``eps`` [m]: a robot turning in place, or walking in circles, stalls."""
    best = np.maximum.accumulate(np.asarray(progress, dtype=float)) if progress else []
    i, longest = 0, 0
    for j in range(len(best)):
        while best[j] - best[i] >= eps:  # best is non-decreasing: i only moves forward
            i += 1
        longest = max(longest, j - i)
    return longest


def _progress(scene: Scene, rows: list) -> list[float]:
    """Path progress [m] of the walking centre at each touchdown (the scene's map gives the
    centre beside the stance foot; the biped's own map differs from it by millimetres)."""
    tracker = scene.path.tracker()
    out = []
    for r in rows:
        centre = scene.footstep_map.centre(Footstep(r.x, r.y, r.heading, r.side))
        out.append(float(tracker.update(centre).progress))
    return out


def base_row(job: Job) -> dict[str, Any]:
    return {
        "key": job.key,
        "family": job.family,
        "scene": job.scene,
        "seed": job.seed,
        "scene_hash": job.scene_hash,
        "model": job.model,
        "planner": job.planner,
        "planner_settings": job.planner_settings,
        **job.features,
    }


def run_job(job: Job) -> dict[str, Any]:
    """Run one job; return ``{"row": ..., "trace_csv": ...}`` (the trace only when the run
    collided, fell or got stuck, so the parent can save it next to the replayable scene)."""
    from app.runs.session import Session

    row = base_row(job)
    t0 = time.perf_counter()
    try:
        scene = loads_scene(job.scene_toml, source=job.key)
        session = Session(scene)
        while not session.done:
            session.step()
        trace = session.trace
    except Exception as exc:  # a failing scene is a row, never a lost sweep
        last = traceback.extract_tb(exc.__traceback__)[-1:]
        where = f" ({Path(last[0].filename).name}:{last[0].lineno})" if last else ""
        row.update(error=f"{type(exc).__name__}: {exc}{where}", success=False)
        row["wall_s"] = round(time.perf_counter() - t0, 4)
        return {"row": row, "trace_csv": None}
    s = trace.summary()
    stall = longest_stall(_progress(scene, trace.rows), job.stuck_progress)
    fallbacks = Counter(r.fallback for r in trace.rows if r.fallback not in ("", "none"))
    row.update(
        max_steps=scene.steps,
        steps=s["steps"],
        reached_end=s["reached_end"],
        collisions=s["collisions"],
        min_clearance_m=s["min_clearance_m"],
        falls=s["falls"],
        stuck=stall >= job.stuck_steps,
        longest_stall_steps=stall,
        infeasible_steps=s["infeasible_steps"],
        fallbacks=dict(sorted(fallbacks.items())),
        solve_p50_ms=s["solve_time"]["p50_ms"],
        solve_p99_ms=s["solve_time"]["p99_ms"],
        wall_s=round(time.perf_counter() - t0, 4),
        success=bool(s["reached_end"] and not s["collisions"] and not s["falls"]),
        error=None,
    )
    failed = bool(row["collisions"] or row["falls"] or row["stuck"])
    return {"row": row, "trace_csv": trace.to_csv() if failed and job.keep_trace else None}
