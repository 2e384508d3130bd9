"""Jobs of a sweep (one scene, one planner setting, one model) and the worker that runs one.

A :class:`Job` is plain data: the scene as TOML text plus what the row needs, so it can go to a
local worker process or to a Dask worker on another machine (which needs only stepsafe
importable). :func:`run_job` is the worker's entry point; it never raises for a failing scene:
the exception becomes the row's ``error``.

Row fields (one JSON object per job; units in the names): ``key``, ``family``, ``scene``,
``seed``, ``scene_hash``, ``model``, ``planner``, ``planner_settings``, the scene features
(``path_length_m``, ``obstacles``, ``moving``, ``density_per_m``, ``max_speed_ratio``),
``max_steps``, ``steps``, ``reached_end``, ``collisions`` (touchdowns that collided),
``min_clearance_m`` (whole body on MuJoCo, the soles and their swings on the step model),
``falls``, ``stuck``, ``blocked`` and ``longest_stall_steps`` (:mod:`app.sweeps.outcome`),
``tracking_steps``, ``evading_steps``, ``blocked_steps``, ``unavoidable_steps`` (touchdowns
per ``planner_state``), ``route_exists`` and ``route_check`` (:mod:`app.sweeps.route`: True,
False or None for unknown; ``"static"`` or, with movers, ``"t0_snapshot"``),
``robot_top_speed_mps`` (the walker's ``StepLimits.max_length / step_time``) and
``max_speed_ratio_top`` (fastest obstacle / that top speed), ``infeasible_steps``,
``fallbacks`` (count per fallback), ``solve_p50_ms``, ``solve_p99_ms``, ``wall_s``, ``success``
(reached the end, no collision, no fall), ``error``; the runner adds ``saved`` (the replayable
scene file) to runs that collided, fell, got stuck or were blocked (with ``--traces all``, to
every run).
"""

from __future__ import annotations

import re
import time
import traceback
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from app.scenes.scene import Scene, dump_scene, load_scene, loads_scene
from app.sweeps.family import Sweep, generate, max_obstacle_speed, scene_features, scene_hash
from app.sweeps.format import ROBOT_SPEED
from app.sweeps.outcome import stall_outcome
from app.sweeps.route import scene_route
from controllers.errors import ParameterError, StepsafeError
from controllers.navigation.footstep_map import Footstep

if TYPE_CHECKING:
    from app.runs.session import Session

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
    route_corridor: float = 2.0
    keep_trace: bool = field(default=True, compare=False)
    """save the trace of a run that failed (collided, fell, stuck, blocked)"""
    all_traces: bool = field(default=False, compare=False)
    """return every run's trace (``--traces all``), not only a failed run's"""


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
        route_corridor=run["route_corridor"],
    )


def sweep_jobs(
    sweep: Sweep,
    n: int | None = None,
    models: tuple[str, ...] | None = None,
    *,
    planners: tuple[str, ...] | None = None,
) -> list[Job]:
    """Every (seed, planner setting, model) of the first ``n`` scenes of ``sweep`` (``models``
    replaces the file's list; ``planners`` keeps only the settings of those names, in the
    file's order; each must be one of the file's: a one-line :class:`ParameterError`)."""
    names = [p.name for p in sweep.planners]
    unknown = [p for p in planners or () if p not in names]
    if unknown:
        raise ParameterError(
            f"--planners = {','.join(planners or ())!r}: {unknown[0]!r} is not a planner "
            f"setting of {sweep.source} (it has: {', '.join(names)})"
        )
    settings = [p for p in sweep.planners if planners is None or p.name in planners]
    jobs = []
    for seed in sweep.seeds(n):
        base = generate(sweep, seed)
        for setting in settings:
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


def _progress(scene: Scene, rows: list) -> list[float]:
    """Path progress [m] of the walking centre at each touchdown (the scene's map gives the
    centre beside the stance foot; the biped's own map differs from it by millimetres)."""
    tracker = scene.path.tracker()
    out = []
    for r in rows:
        centre = scene.footstep_map.centre(Footstep(r.x, r.y, r.heading, r.side))
        out.append(float(tracker.update(centre).progress))
    return out


def _route(scene: Scene, session: Session, corridor: float) -> dict[str, Any]:
    """The route check and the top-speed ratio, with the walker's own map and limits (MuJoCo:
    the identified map and its error bound)."""
    fmap = session.walker.footstep_map
    top = session.walker.limits.max_length / fmap.step_time
    found, check = scene_route(
        scene.path, scene.obstacles, fmap.centre(scene.start), fmap, corridor=corridor
    )
    fastest = max_obstacle_speed(scene)
    return {
        "route_exists": found,
        "route_check": check,
        "robot_top_speed_mps": round(top, 4),
        "max_speed_ratio_top": round(fastest / top, 4),
    }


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
    """Run one job; return ``{"row": ..., "trace_csv": ..., "failed": ...}``: the trace when
    the run collided, fell, got stuck or was blocked (``failed``; unless ``job.keep_trace``
    is off), so the parent can save it next to the replayable scene, or for every run with
    ``job.all_traces``; else None (a sweep keeps no trace in memory)."""
    from app.runs.session import Session

    row = base_row(job)
    t0 = time.perf_counter()
    try:
        scene = loads_scene(job.scene_toml, source=job.key)
        session = Session(scene)
        while not session.done:
            session.step()
        trace = session.trace
        route = _route(scene, session, job.route_corridor)
    except Exception as exc:  # a failing scene is a row, never a lost sweep
        last = traceback.extract_tb(exc.__traceback__)[-1:]
        where = f" ({Path(last[0].filename).name}:{last[0].lineno})" if last else ""
        row.update(error=f"{type(exc).__name__}: {exc}{where}", success=False)
        row["wall_s"] = round(time.perf_counter() - t0, 4)
        return {"row": row, "trace_csv": None, "failed": False}
    s = trace.summary()
    outcome = stall_outcome(
        _progress(scene, trace.rows),
        [r.planner_state for r in trace.rows],
        bool(s["reached_end"]),
        eps=job.stuck_progress,
        steps=job.stuck_steps,
    )
    fallbacks = Counter(r.fallback for r in trace.rows if r.fallback not in ("", "none"))
    row.update(
        max_steps=scene.steps,
        steps=s["steps"],
        reached_end=s["reached_end"],
        collisions=s["collisions"],
        min_clearance_m=s["min_clearance_m"],
        falls=s["falls"],
        **outcome,
        **route,
        infeasible_steps=s["infeasible_steps"],
        fallbacks=dict(sorted(fallbacks.items())),
        solve_p50_ms=s["solve_time"]["p50_ms"],
        solve_p99_ms=s["solve_time"]["p99_ms"],
        wall_s=round(time.perf_counter() - t0, 4),
        success=bool(s["reached_end"] and not s["collisions"] and not s["falls"]),
        error=None,
    )
    failed = bool(row["collisions"] or row["falls"] or row["stuck"] or row["blocked"])
    keep = job.all_traces or (failed and job.keep_trace)
    return {"row": row, "trace_csv": trace.to_csv() if keep else None, "failed": failed}
