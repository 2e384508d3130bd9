"""A one-line progress bar (steps done, rate, ETA) for terminals; silent when output is piped."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """Redraws ``label [####....] 12/80 steps  34.1 steps/s  ETA 2s`` at most ``hz`` times a second.

    Draws only when ``stream`` is a terminal (``isatty``), so logs and pipes stay clean.
    """

    def __init__(
        self,
        total: int | None,
        *,
        label: str = "",
        unit: str = "steps",
        stream: TextIO | None = None,
        hz: float = 10.0,
        enabled: bool | None = None,
    ) -> None:
        self.total = total
        self.label = label
        self.unit = unit
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = bool(isatty and isatty()) if enabled is None else enabled
        self.period = 1.0 / hz
        self.start = time.monotonic()
        self.last_draw = -1.0
        self.done = 0

    def line(self, now: float | None = None) -> str:
        """The text of the bar for the current count."""
        now = time.monotonic() if now is None else now
        elapsed = max(now - self.start, 1e-9)
        rate = self.done / elapsed
        parts = [self.label] if self.label else []
        if self.total:
            frac = min(self.done / self.total, 1.0)
            n = int(frac * 24)
            parts.append("[" + "#" * n + "." * (24 - n) + "]")
            parts.append(f"{self.done}/{self.total} {self.unit}")
            eta = (self.total - self.done) / rate if rate > 0 else float("inf")
            parts.append(f"{rate:.1f} {self.unit}/s")
            parts.append(f"ETA {eta:.0f}s" if eta != float("inf") else "ETA ?")
        else:
            parts += [f"{self.done} {self.unit}", f"{rate:.1f} {self.unit}/s"]
        return "  ".join(parts)

    def update(self, done: int) -> None:
        self.done = done
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self.last_draw >= self.period:
            self.last_draw = now
            self.stream.write("\r\x1b[2K" + self.line(now))
            self.stream.flush()

    def close(self) -> None:
        """Clear the bar (the caller prints the result)."""
        if self.enabled:
            self.stream.write("\r\x1b[2K")
            self.stream.flush()
