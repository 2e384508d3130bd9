"""``stepsafe bench server``: the web app under simulated browser tabs.

Runs the server on the default scene (playing, real time) first with no client (the
baseline) and then with ``--clients`` websocket clients (:mod:`app.benches.ws_client`), one of
which drags an obstacle back and forth across the footstep preview. For each run it reports

- ``realtime_ratio``: simulated time / wall time (the loop is paced to real time, so 1.0 means
  it kept up; it must stay >= 1 - 1e-2 with 4 clients);
- ``tick_load``: the fraction of wall time the loop spent ticking (CPU headroom);
- ``frames_per_s``: frames the server drew and flushed, and ``packets_per_s`` per client;
- ``edit_to_preview_ms``: server side, from an edit's arrival to the flush of the frame with
  its new preview (p50/p90/max; target p90 <= 50 ms), and the same seen by the editing client.

The clients run in this process (on its event loop), so they compete with the server for the
CPU: the figures are pessimistic. Ratios are against the no-client baseline of the same run.
"""

from __future__ import annotations

import argparse
import asyncio
import json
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


async def _editor(client, served, seconds: float) -> list[float]:
    """Drag obstacle 1 onto the preview and away again, timing each preview's arrival."""
    from app.benches.ws_client import decode_packet

    lat, end, k = [], time.perf_counter() + seconds, 0
    while time.perf_counter() < end:
        x, y = _target(served, k)
        k += 1
        while True:  # drop packets already on their way, so only a new preview counts
            try:
                await asyncio.wait_for(client._ws.recv(), timeout=0.002)
            except TimeoutError:
                break
            client.packets += 1
        t0 = time.perf_counter()
        await client.send(
            {
                "type": "TransformControlsUpdateMessage",
                "name": "/obstacles/1",
                "wxyz": (1.0, 0.0, 0.0, 0.0),
                "position": (x, y, 0.0),
            }
        )
        while time.perf_counter() - t0 < 0.5:
            try:
                raw = await asyncio.wait_for(client._ws.recv(), timeout=0.5)
            except TimeoutError:
                break
            client.packets += 1
            if any(m.get("name") == "/preview" for m in decode_packet(raw)):
                lat.append(time.perf_counter() - t0)
                break
        await asyncio.sleep(0.15)
    return lat


def _target(served, k: int) -> tuple[float, float]:
    """Even edits: onto the 9th previewed footstep; odd ones: far away."""
    preview = served.live.frame().preview
    if k % 2 == 0 and len(preview) > 8:
        return float(preview[8, 0]), float(preview[8, 1]) + 0.05
    return 8.0, 2.5


async def _direct_editor(served, seconds: float) -> list[float]:
    """The baseline's edits: submitted in-process, as a GUI callback would."""
    from app.edits import MoveObstacle

    end, k = time.perf_counter() + seconds, 0
    while time.perf_counter() < end:
        served.live.submit(MoveObstacle(1, *_target(served, k)))
        k += 1
        await asyncio.sleep(0.2)
    return []


async def _clients(served, n: int, seconds: float) -> dict:
    from app.benches.ws_client import ViserClient

    url = f"ws://127.0.0.1:{served.port}"
    clients = [ViserClient(url) for _ in range(n)]
    for c in clients:
        await c.connect()
    await asyncio.gather(*(c.receive_for(1.0) for c in clients))  # initial scene
    for c in clients:
        c.packets = 0
    t0 = time.perf_counter()
    sim0, frames0, tick0 = (
        served.live.biped.time,
        served.web.frames_sent,
        served.live.ticked_wall,
    )
    served.web.latencies.clear()
    tasks = [c.receive_for(seconds) for c in clients[1:]]
    editor = _editor(clients[0], served, seconds) if clients else _direct_editor(served, seconds)
    results = await asyncio.gather(editor, *tasks)
    wall = time.perf_counter() - t0
    out = {
        "clients": n,
        "wall_s": wall,
        "realtime_ratio": (served.live.biped.time - sim0) / (wall * served.live.speed),
        "tick_load": (served.live.ticked_wall - tick0) / wall,
        "frames_per_s": (served.web.frames_sent - frames0) / wall,
        "packets_per_s": float(np.mean([c.packets / wall for c in clients])) if clients else None,
        "edit_to_preview_ms": _pct(list(served.web.latencies)),
        "client_edit_to_preview_ms": _pct(results[0] if clients else []),
    }
    for c in clients:
        await c.close()
    return out


def _run_one(n: int, seconds: float) -> dict:
    import logging

    from app.serve import start_app

    logging.getLogger("stepsafe").setLevel(logging.ERROR)  # refused drags are expected here
    served = start_app(port=0, playing=True)
    try:
        time.sleep(1.0)  # let the loop settle
        return asyncio.run(_clients(served, n, seconds))
    finally:
        served.stop()


def run(args: argparse.Namespace) -> int:
    from controllers.errors import check

    check(args.clients >= 1, "--clients", args.clients, "must be >= 1")
    check(args.seconds >= 2.0, "--seconds", args.seconds, "must be >= 2")
    base = _run_one(0, args.seconds)
    loaded = _run_one(args.clients, args.seconds)
    report = {
        "scene": "playground (default)",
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
                f"edit->preview p50 {lat['p50_ms']} ms p90 {lat['p90_ms']} ms"
            )
        print("targets:", report["targets"])
    return 0
