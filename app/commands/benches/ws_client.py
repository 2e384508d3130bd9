"""A minimal viser websocket client, and simulated browser tabs for the server bench.

It speaks viser's internal wire protocol, which is why ``viser`` is pinned to a minor release:
the subprotocol is ``viser-v{version}``; client messages are msgpack dicts with a ``"type"``;
server packets are ``[8 B inner size][8 B compressed size][zstd msgpack][binary buffers]``,
numpy arrays being ``{"__binary_index": i, "dtype": ...}`` placeholders into the buffers.
The server only dispatches a client's messages after its first ``ViewerCameraMessage``, so
:meth:`ViserClient.connect` sends one.

``python -m app.commands.benches.ws_client URL --clients N --seconds S`` runs N tabs in a process of
their own (as real browsers are), so they do not compete with the server for its GIL: tab 0
drags obstacle 1 onto the footstep preview it was last sent and away again, timing each edit
until a new preview arrives; the others only listen. It prints ``TABS_START`` when the
measured window opens and ``TABS_RESULT {json}`` when it closes (:func:`run_tabs`).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import time
from typing import Any

import msgspec
import numpy as np
import viser
import websockets
import zstandard

CAMERA = {
    "type": "ViewerCameraMessage",
    "wxyz": (1.0, 0.0, 0.0, 0.0),
    "position": (0.0, -4.0, 3.0),
    "fov": 1.0,
    "near": 0.01,
    "far": 100.0,
    "image_height": 480,
    "image_width": 640,
    "look_at": (2.0, 0.0, 0.0),
    "up_direction": (0.0, 0.0, 1.0),
}
START, RESULT = "TABS_START", "TABS_RESULT"


def decode_packet(raw: bytes, *, arrays: bool = False) -> list[dict[str, Any]]:
    """The messages of one server packet; with ``arrays``, binary placeholders become numpy
    arrays (flat, of the placeholder's dtype), else they are left as placeholders."""
    inner = int.from_bytes(raw[:8], "little")
    size = int.from_bytes(raw[8:16], "little")
    payload = zstandard.ZstdDecompressor().decompress(raw[16 : 16 + size], max_output_size=inner)
    packet = msgspec.msgpack.decode(payload)
    messages = list(packet["messages"])
    if not arrays:
        return messages
    buffers, offset = [], 16 + size
    for n in packet.get("binaryBufferLengths", ()):
        offset += (8 - offset % 8) % 8  # each buffer is 8-byte aligned in the packet
        buffers.append(raw[offset : offset + n])
        offset += n
    return [_resolve(m, buffers) for m in messages]


def _resolve(value: Any, buffers: list[bytes]) -> Any:
    if isinstance(value, dict):
        if "__binary_index" in value:
            return np.frombuffer(buffers[value["__binary_index"]], dtype=value["dtype"])
        return {k: _resolve(v, buffers) for k, v in value.items()}
    if isinstance(value, list):
        return [_resolve(v, buffers) for v in value]
    return value


class ViserClient:
    """One simulated browser tab: counts packets and messages, and can send edits.

    It keeps the footstep preview it was last sent: ``preview`` (N, 3) [m] marker positions.
    """

    def __init__(self, url: str, *, origin: str | None = None) -> None:
        self.url = url
        self.origin = origin
        """the ``Origin`` header to send (a browser always sends one; ``None``: none)"""
        self.packets = 0
        self.messages = 0
        self.seen: dict[str, float] = {}  # node name -> perf_counter of its last update
        self.preview = np.zeros((0, 3))
        self._ws = None

    async def connect(self) -> None:
        self._ws = await websockets.connect(
            self.url,
            subprotocols=[f"viser-v{viser.__version__}"],
            max_size=None,
            origin=self.origin,
        )
        await self.send(CAMERA)

    async def send(self, message: dict[str, Any]) -> None:
        assert self._ws is not None
        await self._ws.send(msgspec.msgpack.encode(message))

    async def receive(self, timeout: float) -> list[dict[str, Any]] | None:
        """The messages of the next packet, or None after ``timeout`` [s]; notes when each
        named node was updated and the latest preview."""
        assert self._ws is not None
        try:
            raw = await asyncio.wait_for(self._ws.recv(), timeout=timeout)
        except TimeoutError:
            return None
        now = time.perf_counter()
        self.packets += 1
        messages = decode_packet(raw, arrays=True)
        for m in messages:
            self.messages += 1
            name = m.get("name")
            if isinstance(name, str):
                self.seen[name] = now
            if name == "/preview":
                pos = (m.get("props") or m.get("updates") or {}).get("batched_positions")
                if pos is not None:
                    self.preview = np.asarray(pos, dtype=float).reshape(-1, 3)
        return messages

    async def receive_for(self, seconds: float) -> None:
        """Read packets for ``seconds`` [s]."""
        end = time.perf_counter() + seconds
        while (left := end - time.perf_counter()) > 0:
            if await self.receive(left) is None:
                break

    async def close(self) -> None:
        if self._ws is not None:
            await self._ws.close()
            self._ws = None


def drag_target(preview: np.ndarray, onto: bool) -> tuple[float, float]:
    """Where to drag the obstacle [m]: ``onto`` the 9th previewed footstep (just off its
    centre) if there is one, else far from the path, so that every drag changes the preview."""
    if onto and len(preview) > 8:
        return float(preview[8, 0]), float(preview[8, 1]) + 0.05
    return 8.0, 2.5


async def drag_and_time(client: ViserClient, seconds: float) -> tuple[list[float], int]:
    """Drag obstacle 1 onto the preview and away again for ``seconds`` [s]. Returns each
    drag's send-to-new-preview time [s], and how many drags the server refused (a
    notification came instead: the obstacle would have been dropped onto the robot)."""
    lat, refused, placed = [], 0, False
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        onto = not placed and len(client.preview) > 8
        x, y = drag_target(client.preview, onto)
        while await client.receive(0.002) is not None:
            pass  # drop packets already on their way, so only a new preview counts
        t0 = time.perf_counter()
        await client.send(
            {
                "type": "TransformControlsUpdateMessage",
                "name": "/obstacles/1",
                "wxyz": (1.0, 0.0, 0.0, 0.0),
                "position": (x, y, 0.0),
            }
        )
        while (left := 0.5 - (time.perf_counter() - t0)) > 0:
            messages = await client.receive(left)
            if messages is None:
                break
            types = {m.get("type") for m in messages}
            if "NotificationShowMessage" in types:
                refused += 1
                break
            if any(m.get("name") == "/preview" for m in messages):
                lat.append(time.perf_counter() - t0)
                placed = onto
                break
        await asyncio.sleep(0.15)
    return lat, refused


async def run_tabs(url: str, n: int, seconds: float) -> dict[str, Any]:
    """Connect ``n`` tabs, take the initial scene, then run the measured window of ``seconds``
    [s] (announced on stdout): tab 0 drags, all count packets."""
    clients = [ViserClient(url) for _ in range(n)]
    for c in clients:
        await c.connect()
    await asyncio.gather(*(c.receive_for(1.0) for c in clients))  # the initial scene
    for c in clients:
        c.packets = 0
    print(START, flush=True)
    t0 = time.perf_counter()
    (lat, refused), *_ = await asyncio.gather(
        drag_and_time(clients[0], seconds), *(c.receive_for(seconds) for c in clients[1:])
    )
    wall = time.perf_counter() - t0
    result = {
        "wall_s": wall,
        "packets_per_s": [c.packets / wall for c in clients],
        "edit_to_preview_s": lat,
        "refused_edits": refused,
    }
    print(RESULT, json.dumps(result), flush=True)
    for c in clients:
        await c.close()
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="simulated viser tabs (stepsafe bench server)")
    parser.add_argument("url", help="ws://host:port of the server")
    parser.add_argument("--clients", type=int, default=4)
    parser.add_argument("--seconds", type=float, default=8.0)
    args = parser.parse_args(argv)
    asyncio.run(run_tabs(args.url, args.clients, args.seconds))
    return 0


if __name__ == "__main__":
    sys.exit(main())
