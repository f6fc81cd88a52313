"""Bounded, non-blocking hand-off from the event loop to a zenoh publishing thread.

The loop calls :meth:`QueuedPublisher.offer` (a deque append and, when the thread sleeps,
an event set); the thread encodes and puts. When the thread falls behind, the oldest
items are dropped and counted: zenoh can never stall the CAN side.
"""

from __future__ import annotations

import logging
import threading
from collections import deque
from collections.abc import Callable
from typing import Any

log = logging.getLogger(__name__)


class QueuedPublisher:
    """A drop-oldest queue drained by one daemon thread that calls ``send(item)``."""

    def __init__(self, send: Callable[[Any], None], maxlen: int, name: str = "omnid-zenoh") -> None:
        self._send = send
        self._queue: deque[Any] = deque(maxlen=maxlen)
        self._wake = threading.Event()
        self._stopping = False
        self.offered = 0
        self.sent = 0
        self.failed = 0
        self.dropped = 0
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def offer(self, item: Any) -> None:
        """Queue ``item``; never blocks (the oldest item goes, and is counted, when full)."""
        if len(self._queue) == self._queue.maxlen:
            self.dropped += 1
        self._queue.append(item)
        self.offered += 1
        if not self._wake.is_set():
            self._wake.set()

    def _run(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            while self._queue:
                item = self._queue.popleft()
                try:
                    self._send(item)
                    self.sent += 1
                except Exception:  # a bad item must not kill the thread
                    self.failed += 1
                    log.exception("telemetry publish failed")
            if self._stopping:
                return

    def close(self, timeout_s: float = 1.0) -> None:
        """Send what is queued, then stop the thread (bounded wait)."""
        self._stopping = True
        self._wake.set()
        self._thread.join(timeout_s)
