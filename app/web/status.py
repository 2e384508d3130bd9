"""Text of the web app's status panel, alert line and messages, and the live plot's data."""

from __future__ import annotations

import math

import numpy as np

from app.web.frame import Status
from controllers.navigation.limits import StepLimits
from controllers.results import PlannerState

STATE_TEXT = {
    PlannerState.TRACKING: "**tracking**: following the path",
    PlannerState.EVADING: "**evading**: an obstacle constrains the plan",
    PlannerState.BLOCKED: "**BLOCKED**: no safe progress within the horizon; holding a safe stance",
    PlannerState.UNAVOIDABLE: (
        "**UNAVOIDABLE**: no safe first step; taking the step that maximizes the time to collision"
    ),
}
"""The planner state banner's line for each :class:`~controllers.results.PlannerState`."""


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
        ("planner", s.planner_state or "-"),
        ("inflation [m]", inflation_text(s.inflation)),
    ]
    return "| | |\n|---|---|\n" + "\n".join(f"| {k} | {v} |" for k, v in rows)


def state_markdown(s: Status) -> str:
    """The planner state banner: what the planner does at the last touchdown and why (empty
    before a decision and after a fall)."""
    if not s.planner_state:
        return ""
    try:
        return "planner " + STATE_TEXT[PlannerState(s.planner_state)]
    except ValueError:  # a state this app does not know yet: shown as it is
        return f"planner **{s.planner_state}**"


_IN_TOTAL = ("footprint", "map_error", "margin")
"""The parts :attr:`~controllers.navigation.inflation.Inflation.total` adds up today; the text
checks the sum and lists every part plainly if the inflation's model changed."""


def inflation_text(parts: tuple[tuple[str, float], ...]) -> str:
    """The inflation's parts [m] so a user sees why a gap is refused: the ones that add up to
    the total first (``footprint 0.136 + map error 0.0333 + margin 0 = 0.17``), then the ones
    the barriers add on top where they apply (``; + centre offset 0.0957, motion 0.054 ...``)."""
    if not parts:
        return "-"
    by_name = dict(parts)
    total = by_name.pop("total", None)

    def shown(names) -> list[str]:
        return [f"{k.replace('_', ' ')} {by_name[k]:.3g}" for k in names]

    inside = [k for k in _IN_TOTAL if k in by_name]
    if total is None or abs(sum(by_name[k] for k in inside) - total) > 1e-12:
        return ", ".join(shown(by_name)) + ("" if total is None else f"; total {total:.3g}")
    text = " + ".join(shown(inside)) + f" = {total:.3g}"
    extra = shown(k for k in by_name if k not in _IN_TOTAL)
    return text + (f"; + {', '.join(extra)} where they apply" if extra else "")


def limits_markdown(limits: StepLimits) -> str:
    """What the walker takes in one step (its published :class:`StepLimits`)."""
    lim = limits
    return (
        f"**Walker limits**: turn |dphi| <= {lim.max_turn:g} rad up to {lim.full_turn_length:g} m"
        f" steps, {lim.fast_turn:g} rad at {lim.max_length:g} m; step length "
        f"[{lim.min_length:g}, {lim.max_length:g}] m, changing <= {lim.max_length_change:g} m"
        f" per step; side step |s| <= {lim.max_side:g} m at |length| <= {lim.side_length:g} m"
        f" after a step no longer; a step's turn limit binds the {lim.settle_steps} turns before it"
    )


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
    """The run's persistent count of steps not solved to optimality, of fallbacks by kind and
    of steps by planner state other than tracking (replaces one notification per step)."""
    kinds = ", ".join(f"{kind} {n}" for kind, n in s.fallbacks) or "none"
    text = f"steps not optimal: **{s.not_optimal}**; fallbacks: {kinds}"
    if s.states:
        text += "; steps " + ", ".join(f"{state} {n}" for state, n in s.states)
    return text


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
