"""A test rig: the real physics, the real protocol and a NodeBank, driven tick by tick.

Tables are written in the canopen style ``(t_s, RX | TX, can_id, data)``. The rig plays the RX
rows at their times (between controller ticks, as the daemon does), ticks the physics and the
firmware, and records every frame in and out; a test compares the record, filtered to the IDs
the table is about, with the table.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace

from omnid.nodes import DriveView, FirmwareParams, NodeBank
from omnid.physics import RobotParams, Robots
from omnid.protocol import CanFrame, Protocol, load_default_protocol

RX, TX = "RX", "TX"
Row = tuple[float, str, int, bytes]

#: Slow periodic frames so tables stay short: feedback and status every 50 ms, heartbeat 100 ms.
SLOW = FirmwareParams(feedback_period_s=0.05, status_period_s=0.05, heartbeat_period_s=0.1)

#: Status of a node at rest: DISABLED, no flags, 0 V, supply 24.000 V, 25 degC, counter 0.
STATUS_REST = bytes.fromhex("01 00 00 00 c0 5d 19 00")


@dataclass
class Rig:
    """Robot 0 of a one-robot batch with its three nodes."""

    firmware: FirmwareParams = SLOW
    params: RobotParams = field(default_factory=RobotParams)
    protocol: Protocol | None = None
    log: list[Row] = field(default_factory=list)
    ticks: int = 0

    def __post_init__(self) -> None:
        self.robots = Robots(self.params)
        if self.protocol is None:
            self.protocol = load_default_protocol()
        self.view = DriveView(self.robots, 0)
        self.bank = NodeBank(self.protocol, self.view, self.firmware, self.params.controller)
        self.dt_s = self.params.controller.period_s

    @property
    def t_s(self) -> float:
        return self.ticks * self.dt_s

    def _record(self, t_s: float, frames: Iterable[CanFrame]) -> None:
        for f in frames:
            self.log.append((round(t_s, 6), TX, f.can_id, bytes(f.data)))

    def boot(self) -> None:
        self._record(self.t_s, self.bank.boot(self.t_s))

    def run_until(self, t_s: float) -> None:
        """Tick physics and firmware until the last tick at or before ``t_s``."""
        while (self.ticks + 1) * self.dt_s <= t_s + 1e-9:
            self.robots.tick()
            self.ticks += 1
            self._record(self.t_s, self.bank.on_tick(self.t_s))

    def send(self, t_s: float, can_id: int, data: bytes, **flags: bool) -> list[CanFrame]:
        """Deliver a frame at ``t_s`` (after the ticks up to then); returns the answers."""
        self.run_until(t_s)
        self.log.append((round(t_s, 6), RX, can_id, bytes(data)))
        out = self.bank.handle(CanFrame(can_id, bytes(data), **flags), t_s)
        self._record(t_s, out)
        return out

    def play(self, table: Sequence[Row], until_s: float | None = None) -> None:
        """Send the table's RX rows at their times, then run to ``until_s`` (or the last row)."""
        for t_s, direction, can_id, data in table:
            if direction == RX:
                self.send(t_s, can_id, data)
        self.run_until(until_s if until_s is not None else max(r[0] for r in table))

    def transcript(self, ids: Iterable[int], since_s: float = -1.0) -> list[Row]:
        """The recorded rows with these IDs, from ``since_s`` on."""
        wanted = set(ids)
        return [r for r in self.log if r[2] in wanted and r[0] >= since_s - 1e-9]

    def frames(self, can_id: int) -> list[tuple[float, bytes]]:
        """Recorded TX payloads of one ID with their times."""
        return [(t, d) for t, d_, i, d in self.log if i == can_id and d_ == TX]


def feedback_fields(data: bytes) -> tuple[int, int, int]:
    """EncoderCount (counts), ActualSpeed (rpm), Current (mA) from a Feedback payload."""
    return struct.unpack("<ihh", data)


def with_firmware(**changes: float) -> FirmwareParams:
    """SLOW with some fields changed."""
    return replace(SLOW, **changes)
