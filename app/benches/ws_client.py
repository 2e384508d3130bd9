"""A minimal viser websocket client, for the server bench and tests (no browser).

It speaks viser's internal wire protocol, which is why ``viser`` is pinned to a minor release:
the subprotocol is ``viser-v{version}``; client messages are msgpack dicts with a ``"type"``;
server packets are ``[8 B inner size][8 B compressed size][zstd msgpack][binary buffers]``.
The server only dispatches a client's messages after its first ``ViewerCameraMessage``, so
:meth:`ViserClient.connect` sends one.
"""

from __future__ import annotations

import asyncio
import time
from typing import Any

import msgspec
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


def decode_packet(raw: bytes) -> list[dict[str, Any]]:
    """The messages of one server packet (binary buffers left out)."""
    inner = int.from_bytes(raw[:8], "little")
    size = int.from_bytes(raw[8:16], "little")
    payload = zstandard.ZstdDecompressor().decompress(raw[16 : 16 + size], max_output_size=inner)
    return list(msgspec.msgpack.decode(payload)["messages"])


class ViserClient:
    """One simulated browser tab: counts packets and messages, and can send edits."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.packets = 0
        self.messages = 0
        self.seen: dict[str, float] = {}  # node name -> perf_counter of its last update
        self._ws = None

    async def connect(self) -> None:
        self._ws = await websockets.connect(
            self.url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None
        )
        await self.send(CAMERA)

    async def send(self, message: dict[str, Any]) -> None:
        assert self._ws is not None
        await self._ws.send(msgspec.msgpack.encode(message))

    async def receive_for(self, seconds: float) -> None:
        """Read packets for ``seconds`` [s], noting when each named node was updated."""
        assert self._ws is not None
        end = time.perf_counter() + seconds
        while (left := end - time.perf_counter()) > 0:
            try:
                raw = await asyncio.wait_for(self._ws.recv(), timeout=left)
            except TimeoutError:
                break
            now = time.perf_counter()
            self.packets += 1
            for m in decode_packet(raw):
                self.messages += 1
                name = m.get("name")
                if isinstance(name, str):
                    self.seen[name] = now

    async def close(self) -> None:
        if self._ws is not None:
            await self._ws.close()
            self._ws = None
