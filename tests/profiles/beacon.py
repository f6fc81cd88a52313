"""An auxiliary node group beside a robot's drive, as a kicker board would be: ``beacon``.

It owns two IDs: a request ``0x7A0 + offset`` (answered at once on ``0x7A1 + offset`` with the
request's bytes reversed) and its own periodic frame ``0x7A1 + offset`` every ``period_s`` of
simulation time (data: the tick count, little-endian uint32).
"""

from __future__ import annotations

import struct
from collections import Counter
from dataclasses import dataclass
from typing import TYPE_CHECKING

from omnid.nodes import DriveView, FirmwareEvent
from omnid.protocol import CanFrame

if TYPE_CHECKING:
    from omnid.physics.params import ControllerParams

REQUEST_ID = 0x7A0
ANSWER_ID = 0x7A1


class BeaconNodes:
    """The built group: a :class:`~omnid.profiles.base.NodeGroup`."""

    def __init__(self, offset: int, period_s: float) -> None:
        self.request_id = REQUEST_ID + offset
        self.answer_id = ANSWER_ID + offset
        self.period_s = period_s
        self._next_s = 0.0
        self._beats = 0
        self._counts: Counter[str] = Counter()

    @property
    def counters(self) -> dict[str, int]:
        return dict(self._counts)

    def boot(self, t_s: float) -> list[CanFrame]:
        self._next_s = t_s + self.period_s
        return []

    def handle(self, frame: CanFrame, t_s: float) -> list[CanFrame]:
        if frame.can_id != self.request_id:
            self._counts["rx_foreign"] += 1
            return []
        self._counts["rx_request"] += 1
        return [CanFrame(self.answer_id, bytes(reversed(frame.data)))]

    def on_tick(self, t_s: float) -> list[CanFrame]:
        if t_s + 1e-9 < self._next_s:
            return []
        self._next_s += self.period_s
        self._beats += 1
        self._counts["tx_beacon"] += 1
        return [CanFrame(self.answer_id, struct.pack("<I", self._beats))]

    def has_events(self) -> bool:
        return False

    def drain_events(self) -> list[FirmwareEvent]:
        return []


@dataclass(frozen=True)
class Beacon:
    """The configured group: an :class:`~omnid.profiles.base.AuxiliaryNodes`."""

    offset: int = 0
    period_s: float = 0.01
    name: str = "beacon"

    def own_ids(self) -> frozenset[int]:
        return frozenset({REQUEST_ID + self.offset, ANSWER_ID + self.offset})

    def build(self, view: DriveView, controller: ControllerParams) -> BeaconNodes:
        return BeaconNodes(self.offset, self.period_s)
