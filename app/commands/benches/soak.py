"""``stepsafe bench soak``: the web app under random edits from simulated tabs for minutes.

Serves the default scene (playing, real time) and runs ``--clients`` tabs in a child process
(:mod:`app.commands.benches.fuzz`, as the server bench's tabs: real browsers do not share the
server's interpreter lock) that send random edits, about 4 a second each: GUI values of every
input (a fifth of them hostile: wrong types, NaN, 1e308, huge lists and strings), gizmo drags,
ground clicks, uploads and share requests. Like a user, the bench presses Reset and Play when
the run stops (path end, a fall, a fault). It reports

- ``rss_mb``: the server process's resident memory at the start and the end, and its slope
  [MB/min] fitted over the whole soak and over its second half (a leak keeps a positive slope);
- ``windows``: per window of ``--window`` seconds, the simulated time advanced [s] (the loop
  never stopped if every window advanced), the RSS at its end and the restarts in it;
- ``tracebacks``: tracebacks logged (any record with exception info) or printed to stderr
  (viser prints its callbacks' errors), and ``faults``: supervisor episodes
  (:mod:`app.web.supervisor`);
- what the tabs sent, by message type, and how many the server refused at its door.

``--json`` prints the report as JSON, and nothing else, on stdout.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import subprocess
import sys
import threading
import time
from typing import Any

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--minutes", type=float, default=10.0, help="soak length [min]")
    parser.add_argument("--clients", type=int, default=4, help="simulated browser tabs")
    parser.add_argument("--window", type=float, default=10.0, help="report window [s]")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random edits")
    parser.add_argument("--json", action="store_true", help="print the report as JSON only")


def rss_mb() -> float:
    """This process's resident set size [MB] (Linux ``/proc``)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


class _Tracebacks(logging.Handler):
    """Counts log records that carry a traceback."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.count = 0

    def emit(self, record: logging.LogRecord) -> None:
        if record.exc_info or "Traceback" in record.getMessage():
            self.count += 1


class _CountingStream:
    """A text stream that forwards to ``inner`` and counts the tracebacks written to it."""

    def __init__(self, inner: Any) -> None:
        self.inner, self.count = inner, 0

    def write(self, text: str) -> int:
        self.count += text.count("Traceback (most recent call last)")
        return self.inner.write(text)

    def flush(self) -> None:
        self.inner.flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


def _slope(samples: list[tuple[float, float]]) -> float | None:
    """Least-squares slope [MB/min] of (wall [s], RSS [MB]) samples."""
    if len(samples) < 3:
        return None
    t, m = np.array(samples).T
    return float(np.polyfit(t / 60.0, m, 1)[0])


def _keep_walking(live) -> int:
    """Press Reset and Play when the run stopped, as a user would. Returns restarts made."""
    from app.web import edits

    if live.playing:
        return 0
    if live.fallen or live.reached_end or live.supervisor.fault is not None:
        live.submit(edits.Reset())
        live.submit(edits.Play())
        return 1
    live.submit(edits.Play())  # a tab pressed Pause or Step
    return 0


def _soak(served, args: argparse.Namespace) -> dict[str, Any]:
    from app.commands.benches.fuzz import RESULT

    seconds = args.minutes * 60.0
    url = f"ws://127.0.0.1:{served.port}"
    cmd = [sys.executable, "-m", "app.commands.benches.fuzz", url]
    cmd += ["--clients", str(args.clients), "--seconds", str(seconds), "--seed", str(args.seed)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    timer = threading.Timer(seconds + 60.0, proc.kill)  # a hung child must not hang the bench
    timer.start()
    live = served.live
    t0, rss0 = time.perf_counter(), rss_mb()
    samples, windows = [(0.0, rss0)], []
    last_sim, window_sim, window_restarts = live.biped.time, 0.0, 0
    next_window = args.window
    try:
        while proc.poll() is None:
            time.sleep(0.5)
            now, sim = time.perf_counter() - t0, live.biped.time
            window_sim += sim - last_sim if sim >= last_sim else sim  # a restart began at 0
            last_sim = sim
            window_restarts += _keep_walking(live)
            samples.append((now, rss_mb()))
            if now >= next_window:
                windows.append(
                    {
                        "end_s": round(now, 2),
                        "sim_advanced_s": round(window_sim, 3),
                        "rss_mb": round(samples[-1][1], 1),
                        "restarts": window_restarts,
                    }
                )
                window_sim, window_restarts = 0.0, 0
                next_window += args.window
        out, err = proc.communicate()
    finally:
        timer.cancel()
        proc.kill()
        proc.wait()
    lines = [x for x in out.splitlines() if x.startswith(RESULT)]
    if not lines:
        from controllers.errors import StepsafeError

        tail = err.strip().splitlines()
        raise StepsafeError(f"simulated clients failed: {tail[-1] if tail else 'no output'}")
    tabs = json.loads(lines[-1][len(RESULT) :])
    half = [s for s in samples if s[0] >= samples[-1][0] / 2]
    return {
        "minutes": args.minutes,
        "clients": args.clients,
        "window_s": args.window,
        "rss_mb": {
            "start": round(rss0, 1),
            "end": round(samples[-1][1], 1),
            "slope_mb_per_min": _slope(samples),
            "slope_second_half_mb_per_min": _slope(half),
        },
        "windows": windows,
        "sim_time_s": round(live.biped.time, 2),
        "sent": tabs["sent"],
        "client_packets": tabs["packets"],
        "client_reconnects": tabs["reconnects"],
        "refused_at_door": served.intake.refused,
        "faults": live.supervisor.episodes,
    }


def run(args: argparse.Namespace) -> int:
    from controllers.errors import check

    check(args.minutes > 0, "--minutes", args.minutes, "must be > 0")
    check(1 <= args.clients <= 32, "--clients", args.clients, "must be in [1, 32]")
    check(args.window >= 1.0, "--window", args.window, "must be >= 1 [s]")
    counter = _Tracebacks()
    root = logging.getLogger()
    root.addHandler(counter)
    logging.getLogger("stepsafe").setLevel(logging.ERROR)  # refused edits are expected here
    stderr = _CountingStream(sys.stderr)
    try:
        # viser prints its banner on stdout: keep stdout for the report alone.
        with contextlib.redirect_stdout(sys.stderr), contextlib.redirect_stderr(stderr):
            from app.web.serve import start_app

            served = start_app(port=0, playing=True)
            try:
                report = _soak(served, args)
            finally:
                served.stop()
    finally:
        root.removeHandler(counter)
    report["tracebacks"] = {"logged": counter.count, "printed": stderr.count}
    if args.json:
        print(json.dumps(report, indent=1))
        return 0
    r = report["rss_mb"]
    print(
        f"soak {args.minutes:g} min, {args.clients} tabs: RSS {r['start']} -> {r['end']} MB, "
        f"slope {r['slope_mb_per_min']} MB/min (second half {r['slope_second_half_mb_per_min']})"
    )
    for w in report["windows"]:
        print(
            f"  window to {w['end_s']:7.1f} s: simulated {w['sim_advanced_s']:6.2f} s, "
            f"RSS {w['rss_mb']} MB, restarts {w['restarts']}"
        )
    print(
        f"sent {sum(report['sent'].values())} messages {report['sent']}; refused at the door "
        f"{report['refused_at_door']}; faults {report['faults']}; tracebacks "
        f"{report['tracebacks']}"
    )
    return 0
