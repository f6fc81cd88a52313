"""What every bank of nodes has, whatever its profile: counters, events, injected faults."""

from __future__ import annotations

import enum
from collections import Counter
from typing import Generic, Protocol, TypeVar

from omnid.nodes.drive_view import DriveView
from omnid.nodes.event_log import EventLog, FirmwareEvent


class FaultKind(enum.Enum):
    """Faults the telemetry side can inject with :meth:`BankBase.inject_fault`."""

    CONTROLLER = "controller"  #: the controller reports an internal fault -> FAULT
    ENCODER_STUCK = "encoder_stuck"  #: the physics encoder stops counting -> ENCODER_FAULT flag
    OPEN_CIRCUIT = "open_circuit"  #: the motor winding is disconnected (no flag; no current)


class FaultableNode(Protocol):
    """What fault injection needs of a node: its wheel (0..2) and the injected fault."""

    wheel: int
    controller_fault: bool


NodeT = TypeVar("NodeT", bound=FaultableNode)


class BankBase(Generic[NodeT]):
    """The plumbing of a bank of one robot's nodes, keyed by wheel number 1..3.

    Counters and the event log share one ``Counter`` (``events_dropped`` is a counter); the
    subclass fills :attr:`nodes` and hands its nodes ``self._log.emit`` as their event sink.
    """

    #: what the keys of :attr:`nodes` are called in the error of an unknown one
    numbering = "nodes"

    def __init__(self, view: DriveView, max_events: int) -> None:
        self.view = view
        self._counts: Counter[str] = Counter()
        self._log = EventLog(self._counts, max_events)
        self.nodes: dict[int, NodeT] = {}
        self.booted = False
        self.now_s = 0.0

    # events and counters ------------------------------------------------------------------
    def has_events(self) -> bool:
        """Whether :meth:`drain_events` has anything (cheap; checked every tick)."""
        return self._log.has_events()

    def drain_events(self) -> list[FirmwareEvent]:
        """Events since the last call, oldest first (bounded; overflow is counted)."""
        return self._log.drain()

    @property
    def counters(self) -> dict[str, int]:
        """Frames received/sent by kind, refused frames by reason, timeouts, faults, ..."""
        return dict(self._counts)

    # fault injection (telemetry) ----------------------------------------------------------
    def inject_fault(self, node: int, kind: FaultKind | str) -> None:
        """Inject a fault on wheel ``node`` (1..3); ValueError for an unknown node or kind."""
        target = self._node(node)
        fault = FaultKind(kind)
        if fault is FaultKind.CONTROLLER:
            target.controller_fault = True
        elif fault is FaultKind.ENCODER_STUCK:
            self.view.set_encoder_stuck(target.wheel, True)
        else:
            self.view.set_open_circuit(target.wheel, True)
        self._log.emit(self.now_s, node, "inject", fault.value)

    def clear_fault(self, node: int) -> None:
        """Remove every injected fault cause of ``node``.

        A node in FAULT stays there until the host clears it, as on the real boards (DBC:
        0 written to index 0x20; CiA 402: a fault reset by the master).
        """
        target = self._node(node)
        target.controller_fault = False
        self.view.set_encoder_stuck(target.wheel, False)
        self.view.set_open_circuit(target.wheel, False)
        self._log.emit(self.now_s, node, "inject", "cleared")

    def _node(self, node: int) -> NodeT:
        if node not in self.nodes:
            numbers = ", ".join(map(str, self.nodes))
            raise ValueError(f"no node {node!r}; {self.numbering} are {numbers}")
        return self.nodes[node]
