"""Top-down pictures of a run: path, obstacles, footsteps by side, and barrier/V panels.

Matplotlib with the Agg backend (no display). Moving obstacles are drawn as their swept track
with a few poses labelled by time; dashed outlines are the obstacles inflated as the planner
sees them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from app.runs.trace import Trace
from app.scenes.scene import Scene
from controllers.navigation.distance import offset_boundary

SIDE_COLOURS = {"left": "tab:blue", "right": "tab:orange"}


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_scene(
    ax: Any,
    scene: Scene,
    trace: Trace,
    *,
    upto: int | None = None,
    inflation: float = 0.0,
    poses: int = 4,
) -> None:
    """Draw path, obstacles and footsteps ``0..upto`` of ``trace`` on ``ax`` (equal axes).

    With ``upto`` set, moving obstacles are drawn at the time of that touchdown only.
    """
    rows = trace.rows if upto is None else trace.rows[: upto + 1]
    path = scene.path.sample(400)
    ax.plot(path[:, 0], path[:, 1], color="tab:green", lw=2, label="desired path", zorder=1)
    t_end = rows[-1].time if rows else 0.0
    for obstacle in scene.obstacles:
        if obstacle.moving and upto is None:
            times = np.linspace(0.0, t_end, 200)
            track = np.array([obstacle.center_at(t) for t in times])
            ax.plot(track[:, 0], track[:, 1], color="tab:red", ls=":", lw=1, zorder=1)
            for t in np.linspace(0.0, t_end, poses):
                _ellipse(ax, obstacle.ellipse_at(float(t)), inflation, alpha=0.25)
                c = obstacle.center_at(float(t))
                ax.annotate(f"t={t:.0f}s", c, fontsize=7, ha="center", va="center")
        else:
            t = rows[-1].time if (upto is not None and rows) else 0.0
            _ellipse(ax, obstacle.ellipse_at(t), inflation, alpha=0.6)
    for side, colour in SIDE_COLOURS.items():
        pts = np.array([(r.x, r.y) for r in rows if r.side == side and not r.fallen])
        if len(pts):
            ax.scatter(pts[:, 0], pts[:, 1], s=9, color=colour, label=f"{side} foot", zorder=3)
    hits = np.array([(r.x, r.y) for r in rows if r.collision])
    if len(hits):
        ax.scatter(hits[:, 0], hits[:, 1], s=60, marker="x", color="k", label="collision")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.3)


def _ellipse(ax: Any, ellipse: Any, inflation: float, *, alpha: float) -> None:
    pts = ellipse.sample(64)
    ax.fill(pts[:, 0], pts[:, 1], color="tab:red", alpha=alpha, lw=0, zorder=2)
    if inflation > 0.0:
        big = offset_boundary(ellipse, inflation)  # what the distance barrier keeps out of
        big = np.vstack((big, big[:1]))
        ax.plot(big[:, 0], big[:, 1], color="tab:red", ls="--", lw=0.6, zorder=2)


def plot_run(
    scene: Scene, trace: Trace, out: str | Path, *, inflation: float = 0.0, title: str = ""
) -> Path:
    """Write the top-down view over barrier values and ``V`` against the step to ``out``."""
    plt = _pyplot()
    fig, (top, mid, bot) = plt.subplots(
        3, 1, figsize=(8, 9), gridspec_kw={"height_ratios": [3, 1, 1]}, constrained_layout=True
    )
    draw_scene(top, scene, trace, inflation=inflation)
    top.legend(loc="best", fontsize=7)
    top.set_title(title or scene.name or "stepsafe run")
    k = np.array([r.step for r in trace.rows])
    if scene.obstacles and trace.rows:
        b = np.array(
            [r.barriers if r.barriers else (np.nan,) * len(scene.obstacles) for r in trace.rows]
        )
        for i, obstacle in enumerate(scene.obstacles):
            mid.plot(k, b[:, i], lw=1, label=obstacle.name or f"obstacle {i}")
        mid.axhline(0.0, color="k", lw=0.6)
        mid.set_yscale("symlog", linthresh=1.0)
        mid.legend(fontsize=7, loc="best")
    mid.set_ylabel("B_i (enforced)")
    v = np.array([np.nan if r.V is None else r.V for r in trace.rows])
    bot.plot(k, v, color="tab:purple", lw=1)
    bot.set_ylabel("V [m^2]")
    bot.set_xlabel("step k")
    for ax in (mid, bot):
        ax.grid(True, lw=0.3)
    out = Path(out)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _extent(scene: Scene, trace: Trace, pad: float = 1.2) -> tuple[tuple, tuple]:
    """x and y limits [m] around the path and the footsteps (obstacles far from them are
    left out of the window, as in the paper's snapshots)."""
    pts = [scene.path.sample(200), np.array([(r.x, r.y) for r in trace.rows]).reshape(-1, 2)]
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0) - pad, allp.max(axis=0) + pad
    return (lo[0], hi[0]), (lo[1], hi[1])


def plot_snapshots(
    scene: Scene,
    trace: Trace,
    out: str | Path,
    *,
    steps: list[int],
    inflation: float = 0.0,
    title: str = "",
) -> Path:
    """Write one top-down panel per step in ``steps``: footsteps so far, obstacles at that time
    (paper Fig. 8)."""
    plt = _pyplot()
    n = len(steps)
    cols = min(n, 3)
    rows = (n + cols - 1) // cols
    (x0, x1), (y0, y1) = _extent(scene, trace)
    aspect = min(max((y1 - y0) / (x1 - x0), 0.3), 2.0)
    fig, axes = plt.subplots(
        rows,
        cols,
        figsize=(4.6 * cols, 4.6 * aspect * rows + 0.8),
        squeeze=False,
        constrained_layout=True,
    )
    for ax, k in zip(axes.flat, steps, strict=False):
        draw_scene(ax, scene, trace, upto=k, inflation=inflation)
        ax.set_title(f"k = {k}, t = {trace.rows[min(k, len(trace.rows) - 1)].time:.1f} s")
        # The same window in every panel, so the obstacle's motion reads from panel to panel.
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    if title:
        fig.suptitle(title)
    out = Path(out)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_topdown(
    scene: Scene, trace: Trace, out: str | Path, *, inflation: float = 0.0, title: str = ""
) -> Path:
    """Write the top-down view alone (the paper's Figs. 5 and 7): path, obstacles, footsteps."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    draw_scene(ax, scene, trace, inflation=inflation)
    ax.legend(loc="best", fontsize=7)
    ax.set_title(title or scene.name)
    out = Path(out)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
