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
    # the CANopen fault catalogue (cia402 profile; docs/cia402.md "Fault catalogue")
    MUTE = "mute"  #: the node sends no frame at all (it still receives)
    HEARTBEAT_STOP = "heartbeat_stop"  #: no heartbeats; everything else works
    RESTART = "restart"  #: one spontaneous reset node now (boot-up again); nothing to clear
    SDO_ABORT = "sdo_abort"  #: every SDO request answered with abort ``abort_code``
    SDO_DELAY = "sdo_delay"  #: SDO answers leave ``delay_s`` (simulation time) late
    SDO_DROP = "sdo_drop"  #: SDO requests are served, their answers lost
    SDO_TOGGLE = "sdo_toggle"  #: segment answers carry the wrong toggle bit
    PDO_DROPOUT = "pdo_dropout"  #: no TPDOs
    PDO_FREEZE = "pdo_freeze"  #: each TPDO repeats the data it had at the injection (stale)
    PDO_LENGTH = "pdo_length"  #: TPDOs cut or zero-padded to ``length`` bytes
    EMCY = "emcy"  #: an error with ``emcy_code`` is raised (EMCY); clearing resets it


#: the faults of the CANopen catalogue (only a CANopen bank injects them)
CANOPEN_FAULTS = frozenset(FaultKind) - {
    FaultKind.CONTROLLER,
    FaultKind.ENCODER_STUCK,
    FaultKind.OPEN_CIRCUIT,
}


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
    def inject_fault(self, node: int, kind: FaultKind | str, **params: float) -> None:
        """Inject a fault on wheel ``node`` (1..3); ValueError for an unknown node or kind.

        ``params``: the fault's parameter (``abort_code``, ``delay_s``, ``length``,
        ``emcy_code``) for the CANopen catalogue, which only a CANopen bank has.
        """
        target = self._node(node)
        fault = FaultKind(kind)
        if fault in CANOPEN_FAULTS:
            self._protocol_fault(node, fault, params, True)
            return
        if fault is FaultKind.CONTROLLER:
            target.controller_fault = True
        elif fault is FaultKind.ENCODER_STUCK:
            self.view.set_encoder_stuck(target.wheel, True)
        else:
            self.view.set_open_circuit(target.wheel, True)
        self._log.emit(self.now_s, node, "inject", fault.value)

    def clear_fault(self, node: int, kind: FaultKind | str | None = None) -> None:
        """Remove the injected fault ``kind`` of ``node``, or every one (``kind`` None).

        A node in FAULT stays there until the host clears it, as on the real boards (DBC:
        0 written to index 0x20; CiA 402: a fault reset by the master).
        """
        target = self._node(node)
        fault = None if kind is None else FaultKind(kind)
        if fault in CANOPEN_FAULTS:
            assert fault is not None
            self._protocol_fault(node, fault, {}, False)
            return
        if fault in (None, FaultKind.CONTROLLER):
            target.controller_fault = False
        if fault in (None, FaultKind.ENCODER_STUCK):
            self.view.set_encoder_stuck(target.wheel, False)
        if fault in (None, FaultKind.OPEN_CIRCUIT):
            self.view.set_open_circuit(target.wheel, False)
        if fault is None:
            self._clear_protocol_faults(node)
        detail = "cleared" if fault is None else f"{fault.value} cleared"
        self._log.emit(self.now_s, node, "inject", detail)

    def _protocol_fault(
        self, node: int, fault: FaultKind, params: dict[str, float], active: bool
    ) -> None:
        """Inject or clear a fault of the CANopen catalogue (a CANopen bank overrides this)."""
        raise ValueError(f"fault {fault.value!r} needs the cia402 profile (CANopen drives)")

    def _clear_protocol_faults(self, node: int) -> None:
        """Clear every CANopen catalogue fault of ``node`` (none here)."""

    def _node(self, node: int) -> NodeT:
        if node not in self.nodes:
            numbers = ", ".join(map(str, self.nodes))
            raise ValueError(f"no node {node!r}; {self.numbering} are {numbers}")
        return self.nodes[node]
