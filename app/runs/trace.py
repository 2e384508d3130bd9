"""The footstep trace of a run: one row per touchdown, its CSV/JSON forms and the summary.

Row ``k`` is touchdown ``k`` (what the robot did: where the foot landed, whether anything
touched an obstacle during the swing that ended there) and the planner's decision taken at it
(what it commands for step ``k + 1``). The last row's decision is recorded but not walked.

Solve times are wall-clock, so they are kept out of the byte-comparable ``trace.csv`` and
``trace.json`` unless asked for (``timings=True``); they go to ``timings.csv`` instead.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = "stepsafe-trace/1"


@dataclass(frozen=True)
class TraceRow:
    """One touchdown and the decision taken at it (units: [m], [rad], [s])."""

    step: int
    """touchdown index k (0 is the start)"""
    time: float
    """simulated time of the touchdown [s]"""
    side: str
    """stance foot: left or right"""
    x: float
    y: float
    yaw: float
    """stance foot pose [m, m, rad]"""
    heading: float
    """walking heading phi_k [rad]"""
    cross_track: float
    """signed distance of the walking centre from the path (e_k, eq. 27) [m]"""
    dphi: float | None
    """heading change commanded for the next step (eq. 30) [rad]; None when not decided"""
    d: float | None
    """CLF slack d of eq. 30 [-]"""
    V: float | None
    """CLF value V_k (e_k^2, plus heading_weight times the squared heading error) [m^2]"""
    min_barrier: float | None
    """smallest B_i(p_k) of the barriers the planner enforces (eq. 29 on its inflated
    obstacles, at its barrier point) [-]"""
    min_barrier_obstacle: int | None
    """index of the obstacle with the smallest barrier value"""
    barriers: tuple[float, ...]
    """B_i(p_k) per obstacle, at its pose at time t_k, inflated [-] (JSON only)"""
    status: str
    """decision status: optimal, infeasible, solver_failure, or the horizon planner's blocked,
    unavoidable (empty when not decided)"""
    fallback: str
    """fallback applied (none when the program's solution was used)"""
    stop: bool
    """the decision is to step in place"""
    clearance: float | None
    """smallest signed distance [m] of the robot to any uninflated obstacle (the step model: the
    footstep's sole rectangle; MuJoCo: every robot geom at every physics tick of the swing into
    this touchdown, robot.clearance); negative means inside"""
    collision: bool
    """a footstep (MuJoCo: any collision point at any tick) was inside an uninflated obstacle"""
    fallen: bool
    """the biped fell during the swing into this touchdown"""
    clearance_part: str = ""
    """the robot part that set ``clearance`` (MuJoCo: the body of the closest geom; the step
    model: ``"foot"``); empty when nothing was measured"""
    step_length: float | None = None
    """step length commanded for the next step [m]; None: the walker's nominal step (or not
    decided)"""
    side_step: float | None = None
    """side offset of the next footstep commanded [m] (left positive); None when not decided"""
    planner_state: str = ""
    """what the planner is doing: tracking, evading, blocked, unavoidable (empty when not
    decided)"""
    solve_time: float | None = field(default=None, compare=False)
    """wall-clock planner time [s]; only in timings.csv unless timings are inlined"""


def _text(value: object) -> str:
    """An enum's value (or a plain string) as trace text; None as empty."""
    return str(getattr(value, "value", value)) if value is not None else ""


def touchdown_row(
    *,
    step: int,
    time: float,
    footstep: Any,
    yaw: float,
    cross_track: float,
    decision: Any,
    barriers: np.ndarray,
    clearance: float,
    collision: bool,
    fallen: bool,
    clearance_part: str = "",
) -> TraceRow:
    """The row of touchdown ``footstep`` (a :class:`controllers.navigation.footstep_map.Footstep`)
    and the
    planner ``decision`` taken at it (a :class:`controllers.navigation.planner.Decision`, or None
    when
    none was taken). ``barriers`` (K,) are the values the planner enforces at this touchdown
    (``NavigationPlanner.barrier_values``); ``clearance`` [m] and ``collision`` come from the
    collision monitor. One builder for ``stepsafe play`` and the web app, so their traces mean
    the same."""
    barriers = np.asarray(barriers, dtype=float)
    i_min = int(np.argmin(barriers)) if len(barriers) else None
    decided = decision is not None
    return TraceRow(
        step=step,
        time=float(time),
        side=footstep.side,
        x=float(footstep.x),
        y=float(footstep.y),
        yaw=float(yaw),
        heading=float(footstep.heading),
        cross_track=float(cross_track),
        dphi=float(decision.dphi) if decided else None,
        d=float(decision.d) if decided else None,
        V=float(decision.V) if decided else None,
        min_barrier=None if i_min is None else float(barriers[i_min]),
        min_barrier_obstacle=i_min,
        barriers=tuple(float(b) for b in barriers),
        status=_text(decision.status) if decided else "",
        fallback=_text(decision.fallback) if decided else "",
        stop=bool(decided and decision.stop),
        clearance=clearance if math.isfinite(clearance) else None,
        collision=bool(collision),
        fallen=bool(fallen),
        clearance_part=clearance_part if math.isfinite(clearance) else "",
        step_length=None if not decided or decision.length is None else float(decision.length),
        side_step=float(decision.side) if decided else None,
        planner_state=_text(decision.state) if decided else "",
        solve_time=float(decision.solve_time) if decided else None,
    )


COLUMNS = [f for f in TraceRow.__dataclass_fields__ if f != "barriers"]
CSV_COLUMNS = [c for c in COLUMNS if c != "solve_time"]


def _num(value: float | None) -> float | None:
    """JSON cannot hold NaN or infinity: they become null."""
    if value is None or not math.isfinite(value):
        return None
    return float(value)


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    return str(value)


def _percentiles(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {"p50_ms": None, "p90_ms": None, "p99_ms": None, "max_ms": None}
    v = np.asarray(values) * 1e3
    return {
        "p50_ms": float(np.percentile(v, 50)),
        "p90_ms": float(np.percentile(v, 90)),
        "p99_ms": float(np.percentile(v, 99)),
        "max_ms": float(v.max()),
    }


@dataclass
class Trace:
    """The rows of a run plus what it ran (``scene``: the scene document) and how it ended."""

    scene: dict[str, Any]
    model: str
    rows: list[TraceRow] = field(default_factory=list)
    reached_end: bool = False
    interrupted: bool = False
    obstacle_names: tuple[str, ...] = ()
    max_motion_between_checks: float | None = None
    """largest displacement [m] of a robot point between two consecutive collision checks"""
    inflation: dict[str, float] = field(default_factory=dict)
    """the parts of the planner's obstacle inflation [m] (``NavigationPlanner.inflation``)"""

    def append(self, row: TraceRow) -> None:
        self.rows.append(row)

    def summary(self, *, timings: bool = True) -> dict[str, Any]:
        """Steps, end reached, collisions, falls, clearance, path RMS, infeasible steps and (with
        ``timings``) solve-time percentiles."""
        rows = self.rows
        clear = [r.clearance for r in rows if r.clearance is not None]
        e = np.array([r.cross_track for r in rows]) if rows else np.zeros(0)
        out: dict[str, Any] = {
            "scene": self.scene.get("name", ""),
            "model": self.model,
            "steps": len(rows),
            "time_s": rows[-1].time if rows else 0.0,
            "reached_end": self.reached_end,
            "collisions": sum(r.collision for r in rows),
            "falls": sum(r.fallen for r in rows),
            "min_clearance_m": _num(min(clear)) if clear else None,
            "min_clearance_part": min(
                ((r.clearance, r.clearance_part) for r in rows if r.clearance is not None),
                default=(None, None),
            )[1],
            "min_barrier": _num(
                min((r.min_barrier for r in rows if r.min_barrier is not None), default=math.inf)
            ),
            "path_rms_m": _num(float(np.sqrt(np.mean(e**2)))) if len(e) else None,
            # blocked and unavoidable are the horizon planner's answers, not failed programs
            "infeasible_steps": sum(r.status in ("infeasible", "solver_failure") for r in rows),
            "blocked_steps": sum(r.status == "blocked" for r in rows),
            "unavoidable_steps": sum(r.status == "unavoidable" for r in rows),
            "fallback_steps": sum(r.fallback not in ("", "none") for r in rows),
            "stop_steps": sum(r.stop for r in rows),
            "max_motion_between_checks_m": (
                None
                if self.max_motion_between_checks is None
                else _num(self.max_motion_between_checks)
            ),
            "interrupted": self.interrupted,
            "inflation_m": {k: _num(v) for k, v in self.inflation.items()},
        }
        if timings:
            out["solve_time"] = _percentiles([r.solve_time for r in rows if r.solve_time])
        return out

    def _row_dict(self, row: TraceRow, *, timings: bool) -> dict[str, Any]:
        d = asdict(row)
        for k, v in d.items():
            if isinstance(v, float):
                d[k] = _num(v)
        d["barriers"] = [_num(b) for b in row.barriers]
        if not timings:
            del d["solve_time"]
        return d

    def to_csv(self, *, timings: bool = False) -> str:
        """The trace as CSV text (one row per touchdown; columns documented in README)."""
        cols = COLUMNS if timings else CSV_COLUMNS
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for r in self.rows:
            w.writerow([_cell(getattr(r, c)) for c in cols])
        return buf.getvalue()

    def to_json(self, *, timings: bool = False) -> str:
        """The trace as JSON text: format, scene, rows (with per-obstacle barriers), summary."""
        doc = {
            "format": FORMAT,
            "model": self.model,
            "scene": self.scene,
            "obstacle_names": list(self.obstacle_names),
            "columns": COLUMNS if timings else CSV_COLUMNS,
            "rows": [self._row_dict(r, timings=timings) for r in self.rows],
            "summary": self.summary(timings=timings),
        }
        return json.dumps(doc, indent=1, allow_nan=False) + "\n"

    def timings_csv(self) -> str:
        """Wall-clock solve times, one row per step (kept apart: they differ run to run)."""
        lines = ["step,solve_time"]
        lines += [f"{r.step},{_cell(r.solve_time)}" for r in self.rows]
        return "\n".join(lines) + "\n"

    def write(self, directory: str | Path, *, timings_inline: bool = False) -> dict[str, Path]:
        """Write trace.csv, trace.json, timings.csv and summary.json into ``directory``."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        files = {
            "trace.csv": self.to_csv(timings=timings_inline),
            "trace.json": self.to_json(timings=timings_inline),
            "timings.csv": self.timings_csv(),
            "summary.json": json.dumps(self.summary(), indent=1, allow_nan=False) + "\n",
        }
        paths = {}
        for name, text in files.items():
            path = out / name
            tmp = path.with_name(name + ".tmp")
            # Write then rename, so an interrupt never leaves a half-written file behind.
            tmp.write_text(text, encoding="utf-8")
            tmp.replace(path)
            paths[name] = path
        return paths
