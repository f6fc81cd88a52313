"""The daemon's channels: one transport per distinct channel, and where a received frame goes.

On a channel a frame goes to the node group that owns its ID (a robot's drive, or one of its
auxiliary groups); a frame no group owns (a broadcast such as NMT or SYNC, or an unknown ID)
goes to every group on the channel. In lockstep a robot's Sync then advances time.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import TYPE_CHECKING

from omnid.daemon.transport import BusTransport

if TYPE_CHECKING:
    from omnid.daemon.composition import DaemonSetup
    from omnid.daemon.faults import FaultKnobs
    from omnid.daemon.robot_slot import RobotSlot
    from omnid.daemon.stats import Counters
    from omnid.nodes.drive_bank import NodeGroup
    from omnid.protocol import CanFrame


class Channel:
    """The robots on one channel, its transport, and the owner of each frame ID."""

    def __init__(self, slots: list[RobotSlot]) -> None:
        self.slots = tuple(slots)
        self.name = slots[0].channel
        self.transport: BusTransport | None = None
        self.groups: tuple[NodeGroup, ...] = tuple(g for s in slots for g in s.groups)
        #: frame ID -> the one group that owns it; other IDs go to every group
        self.route: dict[int, tuple[NodeGroup, ...]] = {}
        if len(self.groups) > 1:
            self.route = {i: (g,) for s in slots for i, g in s.owners.items()}


class ChannelRouter:
    """Opens a transport per channel and hands each received frame to its groups.

    ``on_sync(slot)`` is called (lockstep only) when a frame is ``slot``'s Sync;
    ``on_bus_state(channel, kind, reason)`` when a transport detaches or comes back.
    """

    def __init__(
        self,
        setup: DaemonSetup,
        slots: list[RobotSlot],
        counters: Counters,
        faults: FaultKnobs,
        now_s: Callable[[], float],
        on_sync: Callable[[RobotSlot], None],
        on_bus_state: Callable[[Channel, str, str], None],
    ) -> None:
        self._now_s = now_s
        self._on_sync = on_sync
        self._lockstep = setup.daemon.lockstep
        by_name: dict[str, list[RobotSlot]] = {}
        for slot in slots:
            by_name.setdefault(slot.channel, []).append(slot)
        self.channels = [Channel(group) for group in by_name.values()]
        if setup.bus_factory is not None and len(self.channels) > 1:
            raise ValueError("DaemonSetup.bus_factory serves one channel; the team has several")
        for channel in self.channels:
            # realtime: a virtual bus is read once per tick (BusTransport.poll), not by a
            # thread; a drive that answers a SYNC at once (CANopen's TPDOs) has its channel
            # read by the transport's thread (SYNC to TPDO p99 0.66 ms instead of 1.35 ms, for
            # about 11 % of a core more: docs/cia402.md)
            at_once = any(s.drive.answers_sync_at_once for s in channel.slots)
            channel.transport = BusTransport(
                setup.spec_for(channel.name),
                setup.daemon,
                counters,
                faults,
                partial(self.on_frame, channel),
                partial(on_bus_state, channel),
                setup.bus_factory,
                poll_rx=not self._lockstep and not at_once,
            )
        self.transports = [c.transport for c in self.channels if c.transport is not None]
        #: each robot's transport, by batch row
        self.of_slot = [self._transport_of(s) for s in slots]

    def _transport_of(self, slot: RobotSlot) -> BusTransport:
        channel = next(c for c in self.channels if slot in c.slots)
        assert channel.transport is not None
        return channel.transport

    def poll(self) -> None:
        """Take the frames polled buses received since the last call."""
        for transport in self.transports:
            transport.poll()

    def on_frame(self, channel: Channel, frame: CanFrame) -> None:
        """A frame received on ``channel``: its groups answer; a Sync advances lockstep."""
        t_s = self._now_s()
        transport = channel.transport
        assert transport is not None
        for group in channel.route.get(frame.can_id, channel.groups):
            for out in group.handle(frame, t_s):
                transport.send(out)
        if self._lockstep:
            for slot in channel.slots:
                if slot.drive.is_sync(frame):
                    self._on_sync(slot)
                    break

    @property
    def attached(self) -> bool:
        """Whether every channel's bus is attached."""
        return all(t.attached for t in self.transports)

    @property
    def rx_overflow(self) -> int:
        """Frames dropped by every channel's full receive queue, in all."""
        return sum(t.rx_overflow for t in self.transports)
