"""What the live session shows: trace rows built tick by tick, and frames of copied state.

A :class:`Frame` is taken by the simulation thread under its lock and holds only copies
(numpy arrays, frozen dataclasses), so the renderer can draw it while the loop goes on.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from app.runs.trace import TraceRow, touchdown_row
from controllers.navigation.footstep_map import Footstep
from controllers.navigation.obstacles import Obstacle
from controllers.navigation.planner import Decision

if TYPE_CHECKING:
    from app.web.live import LiveSession

HISTORY = 120
"""Steps kept for the live plot of the barriers and V."""


def build_row(
    live: LiveSession,
    step: Footstep,
    yaw: float,
    t: float,
    decision: Decision | None,
    fallen: bool,
) -> TraceRow:
    """Trace row of touchdown ``step`` at ``t`` [s] and the decision taken at it, built like
    :class:`app.runs.session.Session` rows (``stepsafe play``)."""
    fmap = live.biped.footstep_map
    centre = step.position if fallen else fmap.centre(step)
    barriers = np.zeros(0) if fallen else live.planner.barrier_values(step, t)
    return touchdown_row(
        step=len(live.trace.rows),
        time=t,
        footstep=step,
        yaw=yaw,
        cross_track=float(live.tracker.update(centre).error),
        decision=decision,
        barriers=barriers,
        clearance=live.monitor.clearance,
        collision=live.monitor.collision,
        fallen=fallen,
    )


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
    """steps of this run whose program was not solved to optimality (infeasible or failed)"""
    fallbacks: tuple[tuple[str, int], ...]
    """(fallback kind, steps of this run that applied it), in order of first use"""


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
        preview: (N, 3) x, y, heading of the planned next footsteps.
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
    history: np.ndarray
    status: Status
    messages: tuple[tuple[int, str, str], ...]
    config: dict
    edits_done: int
    path_closed: bool
    path_spline: bool
    scene: object

    @staticmethod
    def capture(
        live: LiveSession,
        version: int,
        stamp: float | None,
        messages,
        *,
        cache: FrameCache | None = None,
    ) -> Frame:
        """Copy the session's state (call with its lock held). ``cache`` keeps what changes
        only at touchdowns and edits from being derived again every frame."""
        cache = cache or FrameCache()
        b, planner, rows = live.biped, live.planner, live.trace.rows
        t = b.time
        obstacles = tuple(planner.obstacles)
        centres = np.array([o.center_at(t) for o in obstacles]).reshape(-1, 2)
        path, path_points = cache.path(planner.path)
        r = cache.rows(live.trace)
        last = rows[-1] if rows else None
        dec = live.decision
        status = Status(
            step=len(rows) - 1,
            time=t,
            playing=live.playing,
            speed=live.speed,
            dphi=None if dec is None else float(dec.dphi),
            solver_status="" if last is None else last.status,
            solve_time=None if dec is None else float(dec.solve_time),
            fallback="" if last is None else last.fallback,
            min_barrier=None if last is None else last.min_barrier,
            clearance=None if last is None else last.clearance,
            min_clearance=r.min_clearance,
            collisions=r.collisions,
            fallen=live.fallen,
            reached_end=live.reached_end,
            infeasible=bool(dec is not None and not dec.feasible),
            lagging=live.lagging,
            preview_n=live.preview_n,
            not_optimal=r.not_optimal,
            fallbacks=r.fallbacks,
        )
        cfg = planner.config
        return Frame(
            version=version,
            edit_stamp=stamp,
            xpos=b.data.xpos.copy(),
            xquat=b.data.xquat.copy(),
            obstacles=obstacles,
            centres=centres,
            inflation=float(planner.inflation["total"]),
            path=path,
            path_points=path_points,
            footsteps=r.footsteps,
            sides=r.sides,
            chosen=None if dec is None else dec.next_step,
            preview=cache.preview(live.preview),
            history=r.history,
            status=status,
            messages=messages,
            config={"gamma": cfg.gamma, "c3": cfg.c3, "p": cfg.p, "dphi_max": cfg.dphi_max},
            edits_done=live.edits_done,
            path_closed=bool(getattr(planner.path, "closed", False)),
            path_spline=getattr(planner.path, "interpolation", "linear") == "spline",
            scene=live.scene,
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


class FrameCache:
    """The parts of a frame that change only at touchdowns and edits, derived once per change
    instead of once per frame: the trace rows' arrays (rows are frozen and only appended; a
    restart starts a new :class:`~app.runs.trace.Trace`), the sampled path (paths are frozen) and
    the preview (a new tuple at every refresh). The arrays are read-only, shared by frames."""

    def __init__(self) -> None:
        self._trace, self._n, self._rows = None, -1, None
        self._path, self._path_arrays = None, None
        self._preview, self._preview_array = None, None

    def rows(self, trace) -> RowArrays:
        rows = trace.rows
        if trace is not self._trace or len(rows) != self._n:
            self._trace, self._n = trace, len(rows)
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
                not_optimal=sum(r.status not in ("optimal", "") for r in rows),
                fallbacks=tuple(
                    Counter(r.fallback for r in rows if r.fallback not in ("none", "")).items()
                ),
            )
        return self._rows

    def path(self, path) -> tuple[np.ndarray, np.ndarray]:
        """(M, 2) the path sampled every ~5 cm [m], and (P, 2) its drawn points (or empty)."""
        if path is not self._path:
            n = max(64, int(path.length / 0.05)) if hasattr(path, "length") else 200
            pts = np.asarray(getattr(path, "points", ()), dtype=float).reshape(-1, 2)
            sampled = np.array(path.sample(n), dtype=float)
            self._path, self._path_arrays = path, (_frozen(sampled), _frozen(pts))
        return self._path_arrays

    def preview(self, preview: tuple[Footstep, ...]) -> np.ndarray:
        """(N, 3) x, y [m], heading [rad] of the previewed footsteps."""
        if preview is not self._preview:
            array = np.array([(s.x, s.y, s.heading) for s in preview]).reshape(-1, 3)
            self._preview, self._preview_array = preview, _frozen(array)
        return self._preview_array
