"""``stepsafe bench server``: the web app under simulated browser tabs.

Runs the server on the default scene (playing, real time) first with no client (the
baseline) and then with ``--clients`` websocket clients (:mod:`app.commands.benches.ws_client`). The
clients run in a process of their own, as real browsers do, so they do not compete with the
server for its interpreter lock; one of them drags an obstacle back and forth across the
footstep preview it was sent. In the baseline the same drags are submitted in-process, as a
GUI callback does. For each run it reports

- ``realtime_ratio``: simulated time / wall time (the loop is paced to real time, so 1.0 means
  it kept up; it must stay >= 1 - 1e-2 with 4 clients);
- ``tick_load``: the fraction of wall time the loop spent ticking (CPU headroom);
- ``frames_per_s``: frames the server drew and flushed, and ``packets_per_s`` per client;
- ``edit_to_preview_ms``: server side, from an edit's arrival (its submission to the session)
  to the flush of the frame with its new preview (p50/p90/max; target p90 <= 50 ms), and
  ``client_edit_to_preview_ms``: the editing client's, from sending the drag to receiving the
  next packet with a new preview (drags the server refused, ``refused_edits``, left out);
- where that time goes: ``replan_ms``, the preview re-planned after an edit batch (one fresh
  horizon ``decide`` per batch, however many clients or queued drags), ``replans_per_edit``
  (re-plans / edits applied: 1 or less, a batch of queued edits is re-planned once), and
  ``touchdown_ms``, the ticks that ended a step (the touchdown's ``decide``): an edit that
  arrives during one waits for it.

The machine has 2 cores shared by the server and the clients' process: figures are medians of
a noisy quantity, and ratios are against the no-client baseline of the same run.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import subprocess
import sys
import threading
import time

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--clients", type=int, default=4, help="simulated browser tabs")
    parser.add_argument("--seconds", type=float, default=8.0, help="wall time per run [s]")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")


def _pct(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {"p50_ms": None, "p90_ms": None, "max_ms": None, "n": 0}
    v = np.asarray(values) * 1e3
    return {
        "p50_ms": float(np.percentile(v, 50)),
        "p90_ms": float(np.percentile(v, 90)),
        "max_ms": float(v.max()),
        "n": len(v),
    }


class _Window:
    """Counters of the served app at the start of a measured window."""

    def __init__(self, served) -> None:
        self.served = served
        served.web.latencies.clear()
        self.t0 = time.perf_counter()
        self.sim0, self.frames0 = served.live.biped.time, served.web.frames_sent
        self.tick0 = served.live.ticked_wall
        self.edits0 = served.live.edits_done
        served.live.run.replan_walls.clear()
        served.live.run.touchdown_walls.clear()

    def close(self, n: int, packets_per_s: float | None, client_lat: list[float]) -> dict:
        s = self.served
        wall = time.perf_counter() - self.t0
        return {
            "clients": n,
            "wall_s": wall,
            "realtime_ratio": (s.live.biped.time - self.sim0) / (wall * s.live.speed),
            "tick_load": (s.live.ticked_wall - self.tick0) / wall,
            "frames_per_s": (s.web.frames_sent - self.frames0) / wall,
            "packets_per_s": packets_per_s,
            "edit_to_preview_ms": _pct(list(s.web.latencies)),
            "client_edit_to_preview_ms": _pct(client_lat),
            "replan_ms": _pct(list(s.live.run.replan_walls)),
            "replans_per_edit": len(s.live.run.replan_walls)
            / max(1, s.live.edits_done - self.edits0),
            "touchdown_ms": _pct(list(s.live.run.touchdown_walls)),
        }


def _direct_edits(served, seconds: float) -> dict:
    """The baseline: the drags submitted in-process every 0.2 s, as a GUI callback would."""
    from app.commands.benches.ws_client import drag_target
    from app.web.edits import MoveObstacle

    window = _Window(served)
    placed = False
    while time.perf_counter() - window.t0 < seconds:
        preview = served.live.frame().preview
        onto = not placed and len(preview) > 8
        served.live.submit(MoveObstacle(1, *drag_target(preview, onto)))
        placed = onto
        time.sleep(0.2)
    return window.close(0, None, [])


def _remote_tabs(served, n: int, seconds: float) -> dict:
    """``n`` tabs in a child process (:func:`app.commands.benches.ws_client.run_tabs`); the window
    is
    the one the child announces on its stdout."""
    from app.commands.benches.ws_client import RESULT, START
    from controllers.errors import StepsafeError

    cmd = [sys.executable, "-m", "app.commands.benches.ws_client", f"ws://127.0.0.1:{served.port}"]
    cmd += ["--clients", str(n), "--seconds", str(seconds)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # A child that hangs must not hang the bench: kill it well after its window should end.
    timer = threading.Timer(seconds + 60.0, proc.kill)
    timer.start()
    try:
        window = None
        for line in proc.stdout:
            if line.startswith(START):
                window = _Window(served)
            elif line.startswith(RESULT) and window is not None:
                r = json.loads(line[len(RESULT) :])
                out = window.close(n, float(np.mean(r["packets_per_s"])), r["edit_to_preview_s"])
                return {**out, "refused_edits": r["refused_edits"]}
        err = proc.stderr.read().strip().splitlines()
        raise StepsafeError(f"simulated clients failed: {err[-1] if err else 'no output'}")
    finally:
        timer.cancel()
        proc.kill()
        proc.wait()
        proc.stdout.close()
        proc.stderr.close()


def _run_one(n: int, seconds: float) -> dict:
    import logging

    from app.web.serve import start_app

    logging.getLogger("stepsafe").setLevel(logging.ERROR)  # refused drags are expected here
    served = start_app(port=0, playing=True)
    try:
        time.sleep(1.0)  # let the loop settle
        return _remote_tabs(served, n, seconds) if n else _direct_edits(served, seconds)
    finally:
        served.stop()


def run(args: argparse.Namespace) -> int:
    from controllers.errors import check

    check(args.clients >= 1, "--clients", args.clients, "must be >= 1")
    check(args.seconds >= 2.0, "--seconds", args.seconds, "must be >= 2")
    # viser prints a banner and "Server stopped" (rich, to whatever sys.stdout is then, from its
    # server thread too): with --json, stdout carries the report only, so they go to stderr.
    with contextlib.redirect_stdout(sys.stderr) if args.json else contextlib.nullcontext():
        base = _run_one(0, args.seconds)
        loaded = _run_one(args.clients, args.seconds)
    report = {
        "scene": "playground (default)",
        "clients_in": "a separate process",
        "baseline": base,
        "loaded": loaded,
        "ratios": {
            "realtime_ratio": loaded["realtime_ratio"] / base["realtime_ratio"],
            "tick_load": loaded["tick_load"] / base["tick_load"],
            "frames_per_s": loaded["frames_per_s"] / base["frames_per_s"],
        },
        "targets": {
            "realtime_ratio_ge_1": loaded["realtime_ratio"] >= 0.99,
            "edit_to_preview_p90_le_50ms": (loaded["edit_to_preview_ms"]["p90_ms"] or 1e9) <= 50.0,
        },
    }
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        for name, r in (("baseline", base), ("loaded", loaded)):
            lat = r["edit_to_preview_ms"]
            print(
                f"{name:8s} clients {r['clients']}  realtime {r['realtime_ratio']:.3f}  "
                f"tick load {r['tick_load']:.2f}  frames/s {r['frames_per_s']:.1f}  "
                f"edit->preview p50 {lat['p50_ms']} ms p90 {lat['p90_ms']} ms  "
                f"replan p50 {r['replan_ms']['p50_ms']} ms ({r['replans_per_edit']:.2f}/edit)  "
                f"touchdown p50 {r['touchdown_ms']['p50_ms']} ms"
            )
        print("targets:", report["targets"])
    return 0
