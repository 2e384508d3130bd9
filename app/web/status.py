"""Text of the web app's status panel, alert line and messages, and the live plot's data."""

from __future__ import annotations

import math

import numpy as np

from app.web.frame import Status


def _num(value: float | None, fmt: str = ".3g") -> str:
    if value is None or not math.isfinite(value):
        return "-"
    return format(value, fmt)


def status_markdown(s: Status) -> str:
    """The status table: state, step, dphi, solver status and time, fallback, barrier,
    clearance. The state is final when the run stops: stopped on an error, fallen, at the path
    end, or paused at a step (after Step or Pause)."""
    if s.fault:
        state = f"stopped on an error ({s.fault}): press Reset or Load"
    elif s.fallen:
        state = "fallen, Reset to restart"
    elif s.reached_end:
        state = f"reached the path end at step {s.step}, Reset to replay"
    elif s.playing:
        state = "running" + (" (slower than real time)" if s.lagging else "")
    else:
        state = f"paused at step {s.step}"
    solve = "-" if s.solve_time is None else f"{s.solve_time * 1e3:.2f} ms"
    rows = [
        ("state", state),
        ("speed", f"{s.speed:g}x real time"),
        ("step / time", f"{s.step} / {s.time:.2f} s"),
        ("dphi", f"{_num(s.dphi)} rad"),
        ("solver", f"{s.solver_status or '-'} ({solve})"),
        ("fallback", s.fallback or "-"),
        ("min barrier B", _num(s.min_barrier)),
        ("clearance (last / min)", f"{_num(s.clearance)} / {_num(s.min_clearance)} m"),
        ("collisions", str(s.collisions)),
    ]
    return "| | |\n|---|---|\n" + "\n".join(f"| {k} | {v} |" for k, v in rows)


def alert_markdown(s: Status) -> str:
    """One plain line when something is wrong (fall, infeasible step, collision), else empty."""
    if s.fault:
        return f"**ERROR**: {s.fault}. The session is paused: press **Reset** or **Load**."
    if s.fallen:
        return "**FALLEN**: the robot fell. Press **Reset**."
    parts = []
    if s.infeasible:
        parts.append(f"**INFEASIBLE** step {s.step}: fallback *{s.fallback}* applied")
    if s.collisions:
        parts.append(f"**COLLISION** ({s.collisions} steps)")
    if s.reached_end:
        parts.append("**Reached the path end**: the robot stopped. Press **Reset** to replay.")
    return "; ".join(parts)


def counter_markdown(s: Status) -> str:
    """The run's persistent count of steps not solved to optimality and of fallbacks by kind
    (replaces one notification per step)."""
    kinds = ", ".join(f"{kind} {n}" for kind, n in s.fallbacks) or "none"
    return f"steps not optimal: **{s.not_optimal}**; fallbacks: {kinds}"


def messages_markdown(messages: tuple[tuple[int, str, str], ...], n: int = 5) -> str:
    """The last ``n`` messages, newest first."""
    lines = [f"- *{level}*: {text}" for _, level, text in reversed(messages[-n:])]
    return "\n".join(lines)


def history_arrays(history: np.ndarray) -> tuple[np.ndarray, ...] | None:
    """(step, min B, V) columns for the uPlot chart (NaN -> gaps); None below 2 rows."""
    if len(history) < 2:
        return None
    h = np.where(np.isfinite(history), history, np.nan)
    return (h[:, 0].copy(), h[:, 1].copy(), h[:, 2].copy())
