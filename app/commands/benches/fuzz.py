"""Random client messages for the web app: ordinary edits and hostile ones, as a browser tab
(or a script posing as one) could send them.

A :class:`Fuzzer` learns the GUI inputs from the messages the server sent its client (every
``Gui...Message`` carrying a ``uuid`` and a ``value``: label, kind, ``min``/``max``, options) and
then draws messages of every type viser accepts from a client: ``GuiUpdateMessage`` for any input
(a value of its kind within its range, or with probability ``hostile`` a wrong one: another type,
NaN, infinities, 1e308, huge lists and strings, a path outside the folder), gizmo drags
(``TransformControlsUpdateMessage``), ground clicks (``ScenePointerMessage``), camera moves,
upload starts and share requests. Seeded: the same seed draws the same messages.

``python -m app.commands.benches.fuzz URL --clients N --seconds S`` runs N such tabs in a process
of their own (``stepsafe bench soak``); it prints ``FUZZ_RESULT {json}`` (messages sent by type,
packets received, reconnections) when done.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import random
import sys
import time
from collections import Counter
from typing import Any

from app.commands.benches.ws_client import CAMERA, ViserClient

RESULT = "FUZZ_RESULT"

HOSTILE_VALUES: tuple[Any, ...] = (
    None,
    True,
    -1,
    0,
    2**63 - 1,
    1e308,
    -1e308,
    math.nan,
    math.inf,
    -math.inf,
    "",
    "1e400",
    "../../etc/passwd",
    "x" * 100_000,
    "0,0; 1e9,0",
    "-1e5,0; 1e5,0",
    [],
    [1.0] * 10_000,
    [[1.0, 2.0]],
    {"a": 1},
    {"name": "upload.toml", "content": "x"},
)
"""Values no GUI input should accept as they are."""

RUN_BUTTONS = ("Pause", "Step", "Reset", "Load scene")
"""Buttons that stop or restart the walk; a soak presses them only rarely."""


def learn_inputs(messages: list[dict[str, Any]], inputs: dict[str, dict[str, Any]]) -> None:
    """Add the GUI inputs created or updated in ``messages`` to ``inputs`` (uuid -> props)."""
    for m in messages:
        kind = m.get("type", "")
        if kind.startswith("Gui") and "uuid" in m and "value" in m:
            props = dict(m.get("props") or {})
            inputs[m["uuid"]] = {"kind": kind, "value": m["value"], **props}


class Fuzzer:
    """Draws client messages (see the module docstring).

    Args:
        seed: the random seed.
        hostile: probability that a GUI value is a hostile one.
        run_buttons: probability of keeping a press of :data:`RUN_BUTTONS` (else Play instead).
    """

    def __init__(self, seed: int, *, hostile: float = 0.5, run_buttons: float = 1.0) -> None:
        self.rng = random.Random(seed)
        self.hostile = hostile
        self.run_buttons = run_buttons
        self.inputs: dict[str, dict[str, Any]] = {}
        self.sent: Counter[str] = Counter()

    def message(self) -> dict[str, Any]:
        """One random message (a dict for :meth:`ViserClient.send`)."""
        r = self.rng.random()
        if r < 0.6 and self.inputs:
            m = self._gui_update()
        elif r < 0.78:
            m = self._gizmo()
        elif r < 0.9:
            m = self._click()
        elif r < 0.94:
            m = {**CAMERA, "position": (self._coord(), self._coord(), 3.0)}
        elif r < 0.97:
            m = {
                "type": "FileTransferStartUpload",
                "source_component_uuid": self._uuid(),
                "transfer_uuid": f"t{self.rng.randrange(10**6)}",
                "filename": "../../scene.toml",
                "mime_type": "text/plain",
                "part_count": 1,
                "size_bytes": self.rng.choice((10, 10**9)),
            }
        else:
            m = {"type": "ShareUrlRequest"}
        self.sent[m["type"]] += 1
        return m

    def _uuid(self) -> str:
        return self.rng.choice(list(self.inputs)) if self.inputs else "none"

    def _coord(self) -> float:
        return self.rng.uniform(-1.0, 8.0)

    def _hostile(self) -> Any:
        return self.rng.choice(HOSTILE_VALUES)

    def _gui_update(self) -> dict[str, Any]:
        uuid = self._uuid()
        spec = self.inputs[uuid]
        if self.rng.random() < self.hostile:
            if self.rng.random() < 0.1:
                updates: dict[str, Any] = {"label": self._hostile()}  # not a value at all
            else:
                updates = {"value": self._hostile()}
        else:
            updates = {"value": self._ordinary(spec)}
            run_button = spec["kind"] == "GuiButtonMessage" and spec.get("label") in RUN_BUTTONS
            if run_button and self.rng.random() >= self.run_buttons:
                play = [u for u, s in self.inputs.items() if s.get("label") == "Play"]
                uuid = play[0] if play else uuid
        return {"type": "GuiUpdateMessage", "uuid": uuid, "updates": updates}

    def _ordinary(self, spec: dict[str, Any]) -> Any:
        """A value of the input's kind within its range (still possibly refused by the app)."""
        kind, value, rng = spec["kind"], spec["value"], self.rng
        if kind == "GuiButtonMessage":
            return True
        if isinstance(value, bool):
            return rng.random() < 0.5
        if isinstance(value, int | float):
            lo, hi = spec.get("min"), spec.get("max")
            lo = float(lo) if lo is not None else 0.5 * float(value)
            hi = float(hi) if hi is not None else 2.0 * float(value) + 1.0
            if isinstance(value, float):
                return rng.uniform(lo, hi)
            return rng.randint(int(lo), int(hi))
        if isinstance(value, list | tuple):
            return [round(rng.uniform(-0.3, 0.3), 3) for _ in value]
        if spec.get("options"):
            return rng.choice(list(spec["options"]))
        n = rng.randint(1, 6)  # a points field
        return "; ".join(f"{i * 0.8:.2f}, {rng.uniform(-1, 1):.2f}" for i in range(n))

    def _gizmo(self) -> dict[str, Any]:
        wxyz: Any = (1.0, 0.0, 0.0, 0.0)
        position: Any = (self._coord(), self.rng.uniform(-2.0, 2.0), 0.0)
        if self.rng.random() < self.hostile:
            wxyz, position = self.rng.choice(
                (
                    ((math.nan, 0.0, 0.0, 0.0), position),
                    (wxyz, (1e308, -1e308, 0.0)),
                    (wxyz, (math.inf, 0.0, 0.0)),
                    (wxyz, [1.0] * 10_000),
                    ([1.0], position),
                    (wxyz, (1e5, 0.0, 0.0)),
                )
            )
        return {
            "type": "TransformControlsUpdateMessage",
            "name": f"/obstacles/{self.rng.randrange(3)}",
            "wxyz": wxyz,
            "position": position,
        }

    def _click(self) -> dict[str, Any]:
        origin: Any = (self._coord(), -3.0, 3.0)
        direction: Any = (0.0, 0.6, -0.8)
        if self.rng.random() < self.hostile:
            origin, direction = self.rng.choice(
                (
                    ((math.nan, 0.0, 1.0), direction),
                    (origin, (0.0, 0.0, 1e-300)),
                    (origin, (1e308, 1e308, -1e-308)),
                    ([0.0] * 10_000, direction),
                )
            )
        return {
            "type": "ScenePointerMessage",
            "event_type": "click",
            "ray_origin": origin,
            "ray_direction": direction,
            "screen_pos": [[0.5, 0.5]],
            "modifier": None,
        }


async def fuzz_tab(url: str, fuzzer: Fuzzer, count: int | None, seconds: float, rate: float):
    """One tab: connect, learn the inputs, then send ``count`` messages (None: until
    ``seconds`` [s] pass) at ``rate`` [1/s] while reading packets; reconnects if the server
    drops it. Returns (packets received, reconnections)."""
    packets = reconnects = sent = 0
    end = time.perf_counter() + seconds
    while time.perf_counter() < end and (count is None or sent < count):
        client = ViserClient(url)
        await client.connect()
        try:
            learn_end = time.perf_counter() + 1.0  # the initial scene and GUI
            while (left := learn_end - time.perf_counter()) > 0:
                if (msgs := await client.receive(left)) is None:
                    break
                learn_inputs(msgs, fuzzer.inputs)
            while time.perf_counter() < end and (count is None or sent < count):
                await client.send(fuzzer.message())
                sent += 1
                step_end = time.perf_counter() + 1.0 / rate
                while (left := step_end - time.perf_counter()) > 0:
                    msgs = await client.receive(left)
                    if msgs is None:
                        break
                    packets += 1
                    learn_inputs(msgs, fuzzer.inputs)
        except Exception:  # the server closed this connection: a browser would reconnect
            reconnects += 1
        finally:
            await client.close()
    return packets, reconnects


async def run_fuzz(args: argparse.Namespace) -> dict[str, Any]:
    """``args.clients`` tabs fuzzing ``args.url`` (see :func:`main`'s options)."""
    fuzzers = [
        Fuzzer(args.seed + i, hostile=args.hostile, run_buttons=args.run_buttons)
        for i in range(args.clients)
    ]
    results = await asyncio.gather(
        *(fuzz_tab(args.url, f, args.count, args.seconds, args.rate) for f in fuzzers),
        return_exceptions=True,
    )
    sent: Counter[str] = Counter()
    for f in fuzzers:
        sent.update(f.sent)
    ok = [r for r in results if isinstance(r, tuple)]
    return {
        "sent": dict(sent),
        "packets": sum(p for p, _ in ok),
        "reconnects": sum(n for _, n in ok),
        "failed_tabs": len(results) - len(ok),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="random client messages (stepsafe bench soak)")
    parser.add_argument("url", help="ws://host:port of the server")
    parser.add_argument("--clients", type=int, default=4)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--rate", type=float, default=4.0, help="messages per second per tab")
    parser.add_argument("--hostile", type=float, default=0.2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--count", type=int, default=None, help="messages per tab (or --seconds)")
    parser.add_argument(
        "--run-buttons", type=float, default=0.05, help="share of Pause/Step/Reset/Load kept"
    )
    result = asyncio.run(run_fuzz(parser.parse_args(argv)))
    print(RESULT, json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
