"""Seams for services that run inside the daemon (zenoh telemetry, scenarios, ...).

A :class:`Service` is started once the bus is attached and closed, in reverse order, at
shutdown. ``after_tick`` runs on the control loop after every advance of time: it must be cheap
and must never block (hand heavy work to a thread or a bounded queue).
"""

from __future__ import annotations

import asyncio
import importlib
import logging
import random
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

if TYPE_CHECKING:
    from omnid.daemon.stats import Counters

log = logging.getLogger(__name__)


class ServiceStartError(RuntimeError):
    """A service cannot start (e.g. its port is taken): ``omnid run`` prints it and exits 1."""


@dataclass(frozen=True, slots=True)
class DaemonEvent:
    """Something the daemon itself noticed: bus down/up, overrun, start, stop."""

    t_s: float  #: simulation time
    kind: str  #: ``bus_down``, ``bus_up``, ``overrun``, ``started``, ``stopping``
    detail: dict[str, Any] = field(default_factory=dict)


EventHandler = Callable[[object], None]


class EventSink:
    """Fan-out of events (node events from ``bank.drain_events()`` and :class:`DaemonEvent`).

    Handlers are called synchronously on the loop and must be cheap; a handler that raises is
    logged and counted (``event_handler_errors``), never propagated.
    """

    def __init__(self, counters: Counters) -> None:
        self._handlers: list[EventHandler] = []
        self._counters = counters

    def subscribe(self, handler: EventHandler) -> Callable[[], None]:
        """Call ``handler(event)`` for every event; returns a function that unsubscribes."""
        self._handlers.append(handler)
        return lambda: self._handlers.remove(handler) if handler in self._handlers else None

    def emit(self, event: object) -> None:
        """Deliver ``event`` to every handler."""
        self._counters.inc("events")
        for handler in tuple(self._handlers):
            try:
                handler(event)
            except Exception:
                self._counters.inc("event_handler_errors")
                log.exception("event handler %r failed", handler)


class FaultKnobs:
    """Transport fault injection, applied to frames in both directions (rx and tx).

    ``drop_rate`` is the probability of losing each frame, ``delay_s`` holds each frame back.
    Writable at runtime (telemetry control requests); the RNG is seeded for repeatable runs.
    """

    def __init__(self, seed: int = 0) -> None:
        self._drop_rate = 0.0
        self._delay_s = 0.0
        self.rng = random.Random(seed)

    @property
    def drop_rate(self) -> float:
        """Probability in [0, 1] that a frame is lost."""
        return self._drop_rate

    @drop_rate.setter
    def drop_rate(self, value: float) -> None:
        if not 0.0 <= float(value) <= 1.0:
            raise ValueError(f"frame drop rate {value!r}: a probability in [0, 1]")
        self._drop_rate = float(value)

    @property
    def delay_s(self) -> float:
        """Delay in s added to every frame (0 = none)."""
        return self._delay_s

    @delay_s.setter
    def delay_s(self, value: float) -> None:
        if not 0.0 <= float(value) <= 10.0:
            raise ValueError(f"frame delay {value!r} s: a number of seconds in [0, 10]")
        self._delay_s = float(value)

    @property
    def active(self) -> bool:
        """Whether any fault is set (checked on the hot path)."""
        return self._drop_rate > 0.0 or self._delay_s > 0.0

    def drop(self) -> bool:
        """Draw whether the next frame is lost."""
        return self._drop_rate > 0.0 and self.rng.random() < self._drop_rate


@dataclass
class ServiceContext:
    """What a service may use. ``robots`` and ``bank`` are live: read them in ``after_tick``."""

    loop: asyncio.AbstractEventLoop
    config: object | None  #: the loaded config (``omnid.config``), None when built directly
    robots: Any  #: ``omnid.physics.Robots``
    bank: Any  #: ``omnid.nodes.NodeBank``
    events: EventSink
    faults: FaultKnobs
    counters: Callable[[], dict[str, float]]  #: snapshot of the daemon's counters
    lockstep: bool


@runtime_checkable
class Service(Protocol):
    """A component plugged into the daemon (see module doc)."""

    name: str

    async def start(self, ctx: ServiceContext) -> None:
        """Open resources; called once after the bus is attached."""

    def after_tick(self, t_s: float) -> None:
        """Called after each advance of simulation time to ``t_s``; cheap, non-blocking."""

    async def close(self) -> None:
        """Release resources; bounded by the daemon's shutdown timeout."""


class ServiceProvider(Protocol):
    """Adds a service's options to ``omnid run`` and builds the service from them.

    A provider module listed in :data:`PROVIDER_MODULES` exposes one as ``PROVIDER``.
    """

    def add_arguments(self, parser: Any) -> None:
        """Add options to the ``omnid run`` parser (an ``argparse.ArgumentParser``)."""

    def create(self, args: Any, config: Any, robot_params: Any) -> Service | None:
        """The service for these options and config, or None when it is switched off.

        May raise ``ParameterError`` or ``omnid.config.ConfigError`` (exit code 2).
        """


#: Modules whose ``PROVIDER`` plugs a service into ``omnid run``; a missing module is skipped.
PROVIDER_MODULES: tuple[str, ...] = ("omnid.telemetry.provider",)


def load_providers(modules: tuple[str, ...] = PROVIDER_MODULES) -> list[ServiceProvider]:
    """Import the provider modules that exist (an error inside one propagates)."""
    out: list[ServiceProvider] = []
    for name in modules:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            log.debug("service provider %s not installed", name)
            continue
        out.append(module.PROVIDER)
    return out
