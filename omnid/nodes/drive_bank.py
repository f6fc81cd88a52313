"""The interfaces the daemon and its services use of a robot's nodes, whatever the profile.

A :class:`NodeGroup` is any group of a robot's nodes on its bus (a drive, a kicker board): frames
in, frames out as simulation time passes, events and counters. A :class:`DriveBank` is the
group of the three wheel drives, with their states and fault injection for telemetry;
:class:`omnid.nodes.NodeBank` (DBC profile) and :class:`omnid.nodes.cia402.Cia402Bank`
(CANopen) both provide it.
"""

from __future__ import annotations

from typing import Protocol

from omnid.nodes.bank_base import FaultKind
from omnid.nodes.event_log import FirmwareEvent
from omnid.protocol.frames import CanFrame
from omnid.protocol.frames import State as NodeState


class NodeGroup(Protocol):
    """Nodes of one robot that answer frames and send their own as simulation time passes."""

    @property
    def counters(self) -> dict[str, int]: ...
    def boot(self, t_s: float) -> list[CanFrame]: ...
    def handle(self, frame: CanFrame, t_s: float) -> list[CanFrame]: ...
    def on_tick(self, t_s: float) -> list[CanFrame]: ...
    def has_events(self) -> bool: ...
    def drain_events(self) -> list[FirmwareEvent]: ...


class DriveBank(NodeGroup, Protocol):
    """The three drives of one robot: a node group with states and faults for telemetry."""

    def states(self) -> dict[int, NodeState]: ...
    def errors(self) -> dict[int, int]: ...
    def inject_fault(self, node: int, kind: FaultKind | str, **params: float) -> None: ...
    def clear_fault(self, node: int, kind: FaultKind | str | None = None) -> None: ...
