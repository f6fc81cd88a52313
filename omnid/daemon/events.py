"""The daemon's event sink: node events and :class:`DaemonEvent` fanned out to services."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeAlias

if TYPE_CHECKING:
    from omnid.daemon.stats import Counters
    from omnid.nodes import FirmwareEvent

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class DaemonEvent:
    """Something the daemon itself noticed: bus down/up, overrun, start, stop."""

    t_s: float  #: simulation time
    kind: str  #: ``bus_down``, ``bus_up``, ``overrun``, ``started``, ``stopping``
    detail: dict[str, Any] = field(default_factory=dict)


#: what the sink delivers: the firmware's events and the daemon's own
Event: TypeAlias = "FirmwareEvent | DaemonEvent"
EventHandler: TypeAlias = "Callable[[Event], None]"


class EventSink:
    """Fan-out of events (node events from ``bank.drain_events()`` and :class:`DaemonEvent`).

    Handlers are called synchronously on the loop and must be cheap; a handler that raises is
    logged and counted (``event_handler_errors``), never propagated.
    """

    def __init__(self, counters: Counters, count: str | None = "events") -> None:
        self._handlers: list[EventHandler] = []
        self._counters = counters
        self._count = count  #: counter of emitted events (None: another sink counts them)

    def subscribe(self, handler: EventHandler) -> Callable[[], None]:
        """Call ``handler(event)`` for every event; returns a function that unsubscribes."""
        self._handlers.append(handler)
        return lambda: self._handlers.remove(handler) if handler in self._handlers else None

    def emit(self, event: Event) -> None:
        """Deliver ``event`` to every handler."""
        if self._count is not None:
            self._counters.inc(self._count)
        for handler in tuple(self._handlers):
            try:
                handler(event)
            except Exception:
                self._counters.inc("event_handler_errors")
                log.exception("event handler %r failed", handler)
