"""A one-line progress indicator on stderr, shown only when stderr is a terminal."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """``label: 42% (2.1/5.0 s simulated, 3 s elapsed)``, redrawn at most every 0.25 s."""

    def __init__(
        self,
        label: str,
        total_s: float,
        stream: TextIO | None = None,
        unit: str = "s simulated",
    ) -> None:
        """``unit`` names what ``update`` counts (seconds simulated, or e.g. variants done)."""
        self.label = label
        self.unit = unit
        self.total_s = total_s
        self.stream = sys.stderr if stream is None else stream
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self._start = time.monotonic()
        self._last_draw = -1.0
        self._drawn = False

    def update(self, done_s: float) -> None:
        """Report that ``done_s`` simulated seconds are finished."""
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._last_draw < 0.25:
            return
        self._last_draw = now
        pct = 100.0 * done_s / self.total_s if self.total_s > 0 else 100.0
        self.stream.write(
            f"\r{self.label}: {pct:5.1f}% ({done_s:.2f}/{self.total_s:.2f} {self.unit}, "
            f"{now - self._start:.0f} s elapsed)"
        )
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        """End the progress line."""
        if self.enabled and self._drawn:
            self.stream.write("\n")
            self.stream.flush()
