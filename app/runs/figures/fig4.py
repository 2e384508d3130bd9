"""``stepsafe paper fig4``: the biped walking constant heading changes and a circle (Fig. 4).

Walks the MuJoCo biped under the stride-to-stride controller (eq. 24) with constant heading
changes of 0, +-0.05 and +-0.1 rad/step and around a circle (2 pi / 48 rad/step), and writes

* ``fig4a.png``: the pelvis paths of the constant-command walks (paper Fig. 4a),
* ``fig4b.png``: top-down footsteps of the circle walk,
* ``fig4b_snapshots.png``: rendered snapshots of the circle walk composited into one image, as
  in the paper (MuJoCo's offscreen renderer through EGL; skipped with a note if unavailable),
* ``fig4_paths.csv`` (pelvis at 50 Hz) and ``fig4_footsteps.csv`` (touchdowns),
* ``summary.json``, also printed (``--json`` prints it as JSON).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

CONSTANT = (0.0, 0.05, -0.05, 0.1, -0.1)  # [rad/step]
CIRCLE_STEPS = 48


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--steps", type=int, default=40, help="footsteps per constant walk")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def _walk(biped, dphi: float, steps: int, name: str, paths: list, feet: list, frames=None) -> dict:
    biped.reset()
    desired = biped.last_touchdown.heading
    errors, falls = [], 0
    every = max(1, round(0.02 / biped.gait.config.control_dt))
    ticks = 0
    feet.append((name, biped.last_touchdown, desired))
    for _ in range(steps):
        biped.command(dphi)
        desired += dphi
        while True:
            td = biped.tick()
            ticks += 1
            if ticks % every == 0:
                p = biped.pelvis_position()
                paths.append((name, biped.time, float(p[0]), float(p[1])))
            if td is not None or biped.fallen:
                break
        if td is None:
            falls += 1
            break
        feet.append((name, td, desired))
        errors.append(td.heading - desired)
        if frames is not None:
            frames(td.step_index)
    settled = [abs(e) for e in errors[5:]] or [0.0]
    last = feet[-1][1]
    return {
        "dphi_rad": dphi,
        "steps": len(errors),
        "falls": falls,
        "final_heading_rad": last.heading,
        "desired_final_heading_rad": desired,
        "heading_error_max_rad": max(settled),
        "heading_error_rms_rad": math.sqrt(sum(e * e for e in settled) / len(settled)),
        "end_xy_m": [last.x, last.y],
    }


class _Snapshots:
    """Offscreen renders of the walk every ``every`` steps, composited into one picture."""

    def __init__(self, biped, *, every: int) -> None:
        self.biped, self.every, self.images, self.error = biped, every, [], None
        try:
            import mujoco

            self.renderer = mujoco.Renderer(biped.model, 600, 800)
            self.camera = mujoco.MjvCamera()
        except Exception as exc:  # no OpenGL here: the figure is optional
            self.renderer, self.error = None, f"{type(exc).__name__}: {exc}"

    def __call__(self, step: int) -> None:
        if self.renderer is None or step % self.every:
            return
        self.images.append(self._render())

    def _render(self):
        cam = self.camera
        cam.lookat[:] = (0.0, 0.85, 0.3)
        cam.distance, cam.azimuth, cam.elevation = 4.6, -90.0, -58.0
        self.renderer.update_scene(self.biped.data, camera=cam)
        return self.renderer.render().copy()

    def save(self, path: Path) -> str:
        """Composite: per pixel, the frame farthest from the median (the floor) wins."""
        if self.renderer is None or not self.images:
            return f"skipped ({self.error or 'no frames'})"
        import matplotlib.pyplot as plt
        import numpy as np

        stack = np.stack(self.images).astype(float)  # (F, H, W, 3)
        median = np.median(stack, axis=0)
        pick = np.abs(stack - median).sum(axis=-1).argmax(axis=0)  # (H, W)
        h, w = pick.shape
        composite = stack[pick, np.arange(h)[:, None], np.arange(w)[None, :]]
        plt.imsave(path, composite.astype(np.uint8))
        self.renderer.close()
        return f"{len(self.images)} frames"


def _circle_fit(points: list[tuple[float, float]]) -> tuple[float, float, float]:
    """Least-squares circle (cx, cy, r) through points (Kasa fit) [m]."""
    import numpy as np

    p = np.array(points)
    A = np.column_stack([2 * p[:, 0], 2 * p[:, 1], np.ones(len(p))])
    rhs = (p**2).sum(axis=1)
    (cx, cy, c), *_ = np.linalg.lstsq(A, rhs, rcond=None)
    return float(cx), float(cy), float(math.sqrt(c + cx * cx + cy * cy))


def run(args: argparse.Namespace) -> int:
    import os

    import matplotlib

    matplotlib.use("Agg")
    # MuJoCo's offscreen renderer needs a GL backend chosen before mujoco is imported.
    os.environ.setdefault("MUJOCO_GL", "egl")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    from controllers.errors import check
    from robot.biped import Biped
    from robot.mjcf import foot_geometry

    check(args.steps >= 6, "--steps", args.steps, "must be >= 6")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    biped = Biped()
    paths: list = []
    feet: list = []
    summary: dict = {}
    for dphi in CONSTANT:
        name = f"dphi={dphi:+.2f}"
        summary[name] = _walk(biped, dphi, args.steps, name, paths, feet)
    circle = 2 * math.pi / CIRCLE_STEPS
    snapshots = _Snapshots(biped, every=CIRCLE_STEPS // 8)
    summary["circle"] = _walk(biped, circle, CIRCLE_STEPS, "circle", paths, feet, snapshots)
    summary["circle"]["snapshots"] = snapshots.save(out / "fig4b_snapshots.png")
    circle_feet = [(td.x, td.y) for n, td, _ in feet if n == "circle"]
    cx, cy, r = _circle_fit(circle_feet[2:])
    summary["circle"]["fitted_radius_m"] = r
    summary["circle"]["closure_m"] = math.dist(circle_feet[0], circle_feet[-1])

    with (out / "fig4_paths.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["run", "time_s", "pelvis_x_m", "pelvis_y_m"])
        w.writerows(paths)
    with (out / "fig4_footsteps.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["run", "step", "side", "x_m", "y_m", "yaw_rad", "heading_rad",
                    "desired_heading_rad", "time_s"])  # fmt: skip
        for name, td, desired in feet:
            w.writerow([name, td.step_index, td.side, td.x, td.y, td.yaw, td.heading, desired,
                        td.time])  # fmt: skip

    fig, ax = plt.subplots(figsize=(6.5, 5))
    for name in summary:
        if name == "circle":
            continue
        xs = [p[2] for p in paths if p[0] == name]
        ys = [p[3] for p in paths if p[0] == name]
        ax.plot(xs, ys, label=f"{name} rad/step")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"Fig. 4a: pelvis paths, constant heading changes ({args.steps} steps)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "fig4a.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 6))
    foot = foot_geometry()
    for name, td, _ in feet:
        if name != "circle":
            continue
        corners = foot.corners(td.x, td.y, td.yaw)
        colour = "tab:blue" if td.side == "left" else "tab:red"
        ax.add_patch(Polygon(corners, closed=True, fc=colour, ec="k", alpha=0.5, lw=0.5))
    xs = [p[2] for p in paths if p[0] == "circle"]
    ys = [p[3] for p in paths if p[0] == "circle"]
    ax.plot(xs, ys, "k-", lw=0.8, label="pelvis")
    t = [2 * math.pi * i / 200 for i in range(201)]
    ax.plot([cx + r * math.cos(a) for a in t], [cy + r * math.sin(a) for a in t], "g--", lw=0.8,
            label=f"fitted circle r = {r:.2f} m")  # fmt: skip
    ax.plot([], [], "s", color="tab:blue", alpha=0.5, label="left foot")
    ax.plot([], [], "s", color="tab:red", alpha=0.5, label="right foot")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"Fig. 4b: circle walk, {circle:.3f} rad/step, footsteps")
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "fig4b.png", dpi=120)
    plt.close(fig)

    text = json.dumps(summary, indent=1, allow_nan=False) + "\n"
    (out / "summary.json").write_text(text)
    if args.json:
        sys.stdout.write(text)
    else:
        for name, s in summary.items():
            extra = ""
            if name == "circle":
                extra = f", radius {s['fitted_radius_m']:.3f} m, closure {s['closure_m']:.3f} m"
            print(
                f"{name}: {s['steps']} steps, falls {s['falls']}, heading error after 5 steps "
                f"max {s['heading_error_max_rad']:.4f} rad rms {s['heading_error_rms_rad']:.4f}"
                f"{extra}"
            )
        print(f"wrote {out}")
    return 1 if any(s["falls"] for s in summary.values()) else 0
