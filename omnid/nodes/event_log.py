"""The firmware events of one bank, held until the daemon drains them after a tick."""

from __future__ import annotations

from collections import Counter, deque
from typing import NamedTuple


class FirmwareEvent(NamedTuple):
    """Something the daemon logs and telemetry publishes."""

    t_s: float
    node: int
    kind: str  #: state, fault, flag, clear, param, inject
    detail: str


class EventLog:
    """A bounded queue of events, oldest first; an event beyond ``max_events`` pushes out the
    oldest and counts ``events_dropped`` in ``counts`` (the bank's counters).

    >>> counts: Counter[str] = Counter()
    >>> log = EventLog(counts, max_events=1)
    >>> log.emit(0.0, 1, "state", "a"); log.emit(0.1, 1, "state", "b")
    >>> [e.detail for e in log.drain()], counts["events_dropped"], log.has_events()
    (['b'], 1, False)
    """

    def __init__(self, counts: Counter[str], max_events: int = 1024) -> None:
        self._counts = counts
        self._events: deque[FirmwareEvent] = deque(maxlen=max_events)

    def emit(self, t_s: float, node: int, kind: str, detail: str) -> None:
        """Queue one event (the nodes' ``emit`` callback)."""
        if len(self._events) == self._events.maxlen:
            self._counts["events_dropped"] += 1
        self._events.append(FirmwareEvent(t_s, node, kind, detail))

    def has_events(self) -> bool:
        """Whether :meth:`drain` has anything (cheap; checked every tick)."""
        return bool(self._events)

    def drain(self) -> list[FirmwareEvent]:
        """The events since the last call, oldest first."""
        out = list(self._events)
        self._events.clear()
        return out
