"""What a drive profile is, and what every group of nodes on a robot's bus offers the daemon.

A robot's bus carries node groups (:class:`omnid.nodes.drive_bank.NodeGroup`) ticked by one
clock: its drive (the three wheel controllers of one :class:`DriveProfile`) and any auxiliary
groups (a kicker board, a sensor node). Each group
owns its frame IDs: on a channel shared by several groups a frame goes to the group owning its
ID, and a frame no group owns (a broadcast, or an unknown ID) goes to every group on the channel.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from omnid.config import Config
    from omnid.nodes import DriveView, FirmwareParams
    from omnid.nodes.drive_bank import DriveBank, NodeGroup
    from omnid.physics.params import ControllerParams
    from omnid.protocol import CanFrame
    from omnid.protocol import Protocol as FrameProtocol

#: (CAN ID, extended) of a frame
FrameKey = tuple[int, bool]


class AuxiliaryNodes(Protocol):
    """A robot's auxiliary node group as configured: its name, its IDs, how to build it."""

    @property
    def name(self) -> str:
        """Its counters' prefix in the daemon's counters (``<name>.<counter>``)."""
        ...

    def own_ids(self) -> frozenset[int]: ...
    def build(self, view: DriveView, controller: ControllerParams) -> NodeGroup: ...


class DriveUnit(Protocol):
    """A robot's built drive: its bank and what the daemon watches on it."""

    @property
    def bank(self) -> DriveBank: ...
    @property
    def feedback_keys(self) -> frozenset[FrameKey]:
        """The frames that mark feedback jitter and READY (leading a robot's frames of a tick)."""
        ...

    @property
    def jitter_period_s(self) -> float:
        """The simulation-time period of those frames."""
        ...

    @property
    def has_sync(self) -> bool:
        """Whether a Sync frame exists to advance lockstep time."""
        ...

    @property
    def answers_sync_at_once(self) -> bool:
        """Whether a Sync is answered as it arrives (its channel is read by a thread)."""
        ...

    def is_sync(self, frame: CanFrame) -> bool: ...
    def ticks_per_sync(self, rate_hz: float) -> int:
        """Lockstep controller ticks per Sync."""
        ...

    def nodes_text(self) -> str:
        """``nodes 1,2,3`` or ``CANopen CiA 402 drives, node IDs 4,5,6``."""
        ...

    def start_text(self, rate_hz: float) -> str:
        """The single robot's part of the start line (nodes, protocol, rates)."""
        ...

    def report_rx_overrun(self, t_s: float, count: int) -> None:
        """The channel's receive queue has dropped ``count`` frames in all (a bus overrun)."""
        ...


class DriveConfig(Protocol):
    """One robot's drive as configured by its profile (frozen; built per robot)."""

    @property
    def description(self) -> str:
        """What the drive speaks, for the start line: ``omnid.dbc``, ``cia402.eds``."""
        ...

    def own_ids(self) -> frozenset[int]:
        """The frame IDs only this robot's drive uses on its channel (no broadcasts)."""
        ...

    def frame_decoder(self) -> FrameProtocol | None:
        """The protocol that decodes its frames for recordings and Foxglove; None: raw."""
        ...

    def sync_period_s(self, firmware: FirmwareParams) -> float:
        """Simulation time that one Sync advances in lockstep."""
        ...

    def build(
        self, view: DriveView, firmware: FirmwareParams, controller: ControllerParams
    ) -> DriveUnit: ...


class DriveProfile(Protocol):
    """A row of :data:`omnid.profiles.PROFILES`: reads a robot's configuration into its drive."""

    @property
    def name(self) -> str: ...
    def configure(self, config: Config) -> DriveConfig:
        """The drive of the robot whose configuration is ``config`` (its own sections)."""
        ...

    # optional: ``kicker(config) -> AuxiliaryNodes | None``, the robot's kicker board on a field
    # in this profile's protocol (docs/field.md); a profile without it has no kicker board
