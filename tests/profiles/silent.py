"""A third drive profile, written as a user of the profile table would: ``silent``.

Its three nodes only send a heartbeat (``0x720 + node + protocol.id_offset``, one byte: the
state) every ``controller.heartbeat_period_s``; every other frame is counted and ignored. A Sync
(0x080) advances lockstep time by one heartbeat period. :func:`register` adds its row to
:data:`omnid.profiles.PROFILES` (the one line a new profile needs there).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import TYPE_CHECKING

from omnid.nodes import DriveView, FirmwareEvent, FirmwareParams, NodeState
from omnid.profiles import PROFILES
from omnid.protocol import CanFrame

if TYPE_CHECKING:
    from omnid.config import Config
    from omnid.physics.params import ControllerParams

NAME = "silent"
HEARTBEAT_BASE = 0x720
SYNC_ID = 0x080


def register() -> None:
    """The profile's one row in the table."""
    PROFILES[NAME] = (__name__, "PROFILE")


class SilentBank:
    """Three nodes that only heartbeat; a :class:`~omnid.nodes.drive_bank.DriveBank`."""

    def __init__(self, view: DriveView, offset: int, period_s: float) -> None:
        self.view = view
        self.ids = tuple(HEARTBEAT_BASE + offset + n for n in (1, 2, 3))
        self.period_s = period_s
        self._next_s = 0.0
        self._counts: Counter[str] = Counter()
        self.booted = False

    @property
    def counters(self) -> dict[str, int]:
        return dict(self._counts)

    def _beats(self) -> list[CanFrame]:
        self._counts["tx_heartbeat"] += 3
        return [CanFrame(i, bytes([int(NodeState.DISABLED)])) for i in self.ids]

    def boot(self, t_s: float) -> list[CanFrame]:
        self.booted = True
        self._next_s = t_s + self.period_s
        return self._beats()

    def handle(self, frame: CanFrame, t_s: float) -> list[CanFrame]:
        self._counts["rx_ignored"] += 1
        return []

    def on_tick(self, t_s: float) -> list[CanFrame]:
        if t_s + 1e-9 < self._next_s:
            return []
        self._next_s += self.period_s
        return self._beats()

    def has_events(self) -> bool:
        return False

    def drain_events(self) -> list[FirmwareEvent]:
        return []

    def states(self) -> dict[int, NodeState]:
        return {n: NodeState.DISABLED for n in (1, 2, 3)}

    def errors(self) -> dict[int, int]:
        return {n: 0 for n in (1, 2, 3)}

    def inject_fault(self, node: int, kind: str, **params: float) -> None:
        raise ValueError("the silent profile has no faults to inject")

    def clear_fault(self, node: int, kind: str | None = None) -> None:
        raise ValueError("the silent profile has no faults to clear")


class SilentUnit:
    """The built drive: heartbeats mark jitter; a Sync advances one heartbeat period."""

    answers_sync_at_once = False
    has_sync = True

    def __init__(self, bank: SilentBank) -> None:
        self.bank = bank
        self.feedback_keys = frozenset((i, False) for i in bank.ids)
        self.jitter_period_s = bank.period_s

    def is_sync(self, frame: CanFrame) -> bool:
        return frame.can_id == SYNC_ID and not frame.is_extended and len(frame.data) <= 1

    def ticks_per_sync(self, rate_hz: float) -> int:
        return max(1, round(self.bank.period_s * rate_hz))

    def nodes_text(self) -> str:
        return "silent nodes " + ",".join(f"0x{i:03X}" for i in self.bank.ids)

    def start_text(self, rate_hz: float) -> str:
        return f"{self.nodes_text()}, controller {rate_hz:g} Hz"

    def report_rx_overrun(self, t_s: float, count: int) -> None:
        pass


@dataclass(frozen=True)
class SilentDrive:
    offset: int = 0
    description: str = "silent"

    def own_ids(self) -> frozenset[int]:
        return frozenset(HEARTBEAT_BASE + self.offset + n for n in (1, 2, 3))

    def frame_decoder(self) -> None:
        return None

    def sync_period_s(self, firmware: FirmwareParams) -> float:
        return float(firmware.heartbeat_period_s)

    def build(
        self, view: DriveView, firmware: FirmwareParams, controller: ControllerParams
    ) -> SilentUnit:
        return SilentUnit(SilentBank(view, self.offset, float(firmware.heartbeat_period_s)))


class SilentProfile:
    name = NAME

    def configure(self, config: Config) -> SilentDrive:
        return SilentDrive(int(config.value("protocol.id_offset")))  # type: ignore[call-overload]


PROFILE = SilentProfile()
