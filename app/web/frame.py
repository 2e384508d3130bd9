"""What the live session shows: frames derived from snapshots of copied state.

The simulation thread takes a :class:`Snapshot` under its lock (copies: numpy arrays, frozen
dataclasses, tuples) and derives the :class:`Frame` from it alone, so the renderer can draw it
while the loop goes on.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from app.runs.trace import TraceRow
from app.web.planner_fields import config_values
from controllers.navigation.footstep_map import Footstep
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacles import Obstacle
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.planner import Decision, PlannerConfig
from controllers.results import Status as SolveStatus

_ANSWERED = (SolveStatus.OPTIMAL, SolveStatus.BLOCKED, SolveStatus.UNAVOIDABLE)
"""Statuses that are the planner's answer, not a failed program (blocked and unavoidable are
reported by the planner state)."""

HISTORY = 120
"""Steps kept for the live plot of the barriers and V."""
MAX_PATH_SAMPLES = 8192
"""Most points a frame samples the path at, whatever its length (a long path is drawn coarser
than every 5 cm rather than sent to every tab as megabytes)."""


def path_samples(length: float | None) -> int:
    """How many points a frame samples a path of ``length`` [m] at: every ~5 cm, at least 64,
    at most :data:`MAX_PATH_SAMPLES` (``None`` or a non-finite length: 200)."""
    if length is None or not math.isfinite(length):
        return 200
    return int(min(MAX_PATH_SAMPLES, max(64.0, length / 0.05)))


@dataclass(frozen=True)
class Snapshot:
    """Copied state of the live run at one instant, taken by the loop thread under its lock
    (:meth:`app.web.live_run.LiveRun.snapshot`); a :class:`Frame` is derived from it alone.

    Attributes:
        restarts: increases at every restart (a new trace).
        time: simulation time [s].
        xpos, xquat: (nbody, 3) [m] and (nbody, 4) wxyz body poses (copies).
        obstacles: the obstacles (pose at t = 0 plus motion).
        path: the desired path (frozen).
        inflation: how much the planner grows the obstacles [m].
        inflation_parts: the inflation's parts by name [m]
            (:meth:`~controllers.navigation.inflation.Inflation.parts`, ``total`` last).
        config: the planner's parameters (eq. 30).
        limits: the walker's step limits.
        rows: the trace rows so far (frozen; only appended between restarts).
        decision: the decision taken at the last touchdown (None: fallen).
        preview: the planned next footsteps: the committed horizon (``Decision.plan``) when
            the planner plans one, else the one-step planner rolled out.
        backup: the footsteps of the committed decision's backup sequence (may be empty).
        playing, speed, fallen, reached_end, lagging: the run's state.
        preview_n: footsteps the preview plans ahead.
        edits_done: edits the live loop has taken from its queue so far.
        scene: the scene as opened (a new object at each scene load; edits are not in it).
    """

    restarts: int
    time: float
    xpos: np.ndarray
    xquat: np.ndarray
    obstacles: tuple[Obstacle, ...]
    path: FunctionPath | PolylinePath
    inflation: float
    inflation_parts: tuple[tuple[str, float], ...]
    config: PlannerConfig
    limits: StepLimits
    rows: tuple[TraceRow, ...]
    decision: Decision | None
    preview: tuple[Footstep, ...]
    backup: tuple[Footstep, ...]
    playing: bool
    speed: float
    fallen: bool
    reached_end: bool
    lagging: bool
    preview_n: int
    edits_done: int
    scene: object


@dataclass(frozen=True)
class Status:
    """The status panel's numbers (units: [s], [rad], [m])."""

    step: int
    time: float
    playing: bool
    speed: float
    dphi: float | None
    solver_status: str
    solve_time: float | None
    fallback: str
    min_barrier: float | None
    clearance: float | None
    min_clearance: float | None
    collisions: int
    fallen: bool
    reached_end: bool
    infeasible: bool
    lagging: bool
    preview_n: int
    """footsteps the preview plans ahead (the session's setting)"""
    not_optimal: int
    """steps of this run whose program was not solved to optimality (infeasible or failed;
    a blocked or unavoidable step is the planner's answer, counted in ``states``)"""
    fallbacks: tuple[tuple[str, int], ...]
    """(fallback kind, steps of this run that applied it), in order of first use"""
    states: tuple[tuple[str, int], ...] = ()
    """(planner state, steps of this run in it) for the states but tracking, in order of first
    occurrence"""
    planner_state: str = ""
    """the last decision's :class:`~controllers.results.PlannerState` (empty: none)"""
    inflation: tuple[tuple[str, float], ...] = ()
    """the inflation's parts by name [m], ``total`` last"""
    fault: str = ""
    """what stopped the session on an error (:mod:`app.web.supervisor`); empty while healthy"""


@dataclass(frozen=True)
class Frame:
    """Copies of everything drawn at one instant.

    Attributes:
        version: increases with every frame.
        edit_stamp: ``perf_counter`` time at which the oldest edit of the last batch the
            session applied was submitted (None before any edit). It stays the same in later
            frames, so the renderer measures edit-to-preview latency at the first frame it
            draws with a new stamp, even if the frame that applied the batch was superseded
            before it could be drawn.
        xpos, xquat: (nbody, 3) [m] and (nbody, 4) wxyz body poses.
        obstacles: the obstacles (pose at t = 0 plus motion).
        centres: (K, 2) obstacle centres now [m].
        inflation: how much the planner grows the obstacles [m].
        path: (M, 2) the desired path, sampled [m].
        path_points: the drawn points of a drawn path (else empty) [m].
        footsteps: (S, 3) x, y [m], yaw [rad] of the footsteps taken.
        sides: (S,) True for left footsteps.
        chosen: the footstep the planner chose at the last touchdown.
        preview: (N, 3) x, y, heading of the planned next footsteps (the committed horizon
            when the planner plans one).
        backup: (M, 3) x, y, heading of the committed decision's backup footsteps.
        limits: the walker's step limits.
        history: (H, 3) step, min barrier, V of the last steps.
        messages: (id, level, text) of recent messages.
        edits_done: edits the session has taken from its queue (applied or refused) when the
            frame was taken; an edit's outcome shows in the first frame whose ``edits_done``
            reaches the ticket :meth:`~app.web.live.LiveSession.submit` returned.
        path_closed, path_spline: the path is a closed loop / a spline through its points.
        scene: the scene as opened (a new object at each scene load; edits are not in it).
    """

    version: int
    edit_stamp: float | None
    xpos: np.ndarray
    xquat: np.ndarray
    obstacles: tuple[Obstacle, ...]
    centres: np.ndarray
    inflation: float
    path: np.ndarray
    path_points: np.ndarray
    footsteps: np.ndarray
    sides: np.ndarray
    chosen: Footstep | None
    preview: np.ndarray
    backup: np.ndarray
    history: np.ndarray
    status: Status
    messages: tuple[tuple[int, str, str], ...]
    config: dict[str, str]
    limits: StepLimits
    edits_done: int
    path_closed: bool
    path_spline: bool
    scene: object

    @staticmethod
    def capture(
        snap: Snapshot,
        version: int,
        stamp: float | None,
        messages: tuple[tuple[int, str, str], ...],
        *,
        cache: FrameCache | None = None,
    ) -> Frame:
        """The frame of ``snap``. ``cache`` keeps what changes only at touchdowns and edits
        from being derived again every frame."""
        cache = cache or FrameCache()
        t, rows, dec = snap.time, snap.rows, snap.decision
        centres = np.array([o.center_at(t) for o in snap.obstacles]).reshape(-1, 2)
        path, path_points = cache.path(snap.path)
        r = cache.rows(snap.rows, snap.restarts)
        last = rows[-1] if rows else None
        status = Status(
            step=len(rows) - 1,
            time=t,
            playing=snap.playing,
            speed=snap.speed,
            dphi=None if dec is None else float(dec.dphi),
            solver_status="" if last is None else last.status,
            solve_time=None if dec is None else float(dec.solve_time),
            fallback="" if last is None else last.fallback,
            min_barrier=None if last is None else last.min_barrier,
            clearance=None if last is None else last.clearance,
            min_clearance=r.min_clearance,
            collisions=r.collisions,
            fallen=snap.fallen,
            reached_end=snap.reached_end,
            infeasible=bool(dec is not None and dec.status not in _ANSWERED),
            lagging=snap.lagging,
            preview_n=snap.preview_n,
            not_optimal=r.not_optimal,
            fallbacks=r.fallbacks,
            states=r.states,
            planner_state="" if dec is None else str(dec.state),
            inflation=snap.inflation_parts,
        )
        return Frame(
            version=version,
            edit_stamp=stamp,
            xpos=snap.xpos,
            xquat=snap.xquat,
            obstacles=snap.obstacles,
            centres=centres,
            inflation=snap.inflation,
            path=path,
            path_points=path_points,
            footsteps=r.footsteps,
            sides=r.sides,
            chosen=None if dec is None else dec.next_step,
            preview=cache.preview(snap.preview),
            backup=cache.backup(snap.backup),
            history=r.history,
            status=status,
            messages=messages,
            config=cache.config(snap.config),
            limits=snap.limits,
            edits_done=snap.edits_done,
            path_closed=bool(getattr(snap.path, "closed", False)),
            path_spline=getattr(snap.path, "interpolation", "linear") == "spline",
            scene=snap.scene,
        )


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False  # shared by successive frames: nobody may write into it
    return a


@dataclass(frozen=True)
class RowArrays:
    """What a frame shows of the trace rows: (S, 3) footsteps x, y [m], yaw [rad]; (S,) sides
    (True: left); (H, 3) step, min barrier, V of the last :data:`HISTORY` steps; the smallest
    clearance [m] so far (None before any) and the number of steps in collision; the steps not
    solved to optimality and the fallbacks applied, by kind."""

    footsteps: np.ndarray
    sides: np.ndarray
    history: np.ndarray
    min_clearance: float | None
    collisions: int
    not_optimal: int
    fallbacks: tuple[tuple[str, int], ...]
    states: tuple[tuple[str, int], ...]


class FrameCache:
    """The parts of a frame that change only at touchdowns and edits, derived once per change
    instead of once per frame: the trace rows' arrays (rows are frozen and only appended; a
    restart counts in ``restarts``), the sampled path (paths are frozen) and
    the preview (a new tuple at every refresh). The arrays are read-only, shared by frames."""

    def __init__(self) -> None:
        self._restarts, self._n, self._rows = None, -1, None
        self._path, self._path_arrays = None, None
        self._preview, self._preview_array = None, None
        self._backup, self._backup_array = None, None
        self._config, self._config_values = None, {}

    def rows(self, rows: tuple[TraceRow, ...], restarts: int) -> RowArrays:
        """The arrays of ``rows``, the rows so far since restart number ``restarts``."""
        if restarts != self._restarts or len(rows) != self._n:
            self._restarts, self._n = restarts, len(rows)
            hist = [
                (
                    r.step,
                    np.nan if r.min_barrier is None else r.min_barrier,
                    np.nan if r.V is None else r.V,
                )
                for r in rows[-HISTORY:]
            ]
            clear = [r.clearance for r in rows if r.clearance is not None]
            self._rows = RowArrays(
                footsteps=_frozen(np.array([(r.x, r.y, r.yaw) for r in rows]).reshape(-1, 3)),
                sides=_frozen(np.array([r.side == "left" for r in rows], dtype=bool)),
                history=_frozen(np.array(hist, dtype=float).reshape(-1, 3)),
                min_clearance=min(clear) if clear else None,
                collisions=sum(r.collision for r in rows),
                not_optimal=sum(r.status not in ("", *_ANSWERED) for r in rows),
                fallbacks=tuple(
                    Counter(r.fallback for r in rows if r.fallback not in ("none", "")).items()
                ),
                states=tuple(
                    Counter(
                        r.planner_state for r in rows if r.planner_state not in ("tracking", "")
                    ).items()
                ),
            )
        return self._rows

    def path(self, path) -> tuple[np.ndarray, np.ndarray]:
        """(M, 2) the path sampled every ~5 cm [m], and (P, 2) its drawn points (or empty)."""
        if path is not self._path:
            n = path_samples(getattr(path, "length", None))
            pts = np.asarray(getattr(path, "points", ()), dtype=float).reshape(-1, 2)
            sampled = np.array(path.sample(n), dtype=float)
            self._path, self._path_arrays = path, (_frozen(sampled), _frozen(pts))
        return self._path_arrays

    def preview(self, preview: tuple[Footstep, ...]) -> np.ndarray:
        """(N, 3) x, y [m], heading [rad] of the previewed footsteps."""
        if preview is not self._preview:
            self._preview, self._preview_array = preview, _poses(preview)
        return self._preview_array

    def backup(self, backup: tuple[Footstep, ...]) -> np.ndarray:
        """(M, 3) x, y [m], heading [rad] of the backup footsteps."""
        if backup is not self._backup:
            self._backup, self._backup_array = backup, _poses(backup)
        return self._backup_array

    def config(self, config: PlannerConfig) -> dict[str, str]:
        """The planner panel's text of every field of ``config`` (configs are frozen)."""
        if config is not self._config:
            self._config, self._config_values = config, config_values(config)
        return self._config_values


def _poses(steps: tuple[Footstep, ...]) -> np.ndarray:
    return _frozen(np.array([(s.x, s.y, s.heading) for s in steps], dtype=float).reshape(-1, 3))
