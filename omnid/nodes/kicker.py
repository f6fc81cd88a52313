"""The kicker board: a node on the robot's bus beside the three drives (docs/field.md).

It takes ``Kicker_Command`` frames (a new rolling counter value is a new command: a repeat
does not kick twice), charges its capacitor at the charger's power, fires the solenoid for
the commanded pulse, and sends ``Kicker_Status`` every status period and a heartbeat. The
capacitor and pulse are :mod:`omnid.physics.kicker`; whether the ball moves is the world's
(:meth:`omnid.physics.world.World.kick`). Firmware habits of the drives: bad frames counted by
reason, latched error flags (cleared by a command with ``ClearErrors``), a command timeout
that stops the charger.
"""

from __future__ import annotations

import enum
from collections import Counter
from dataclasses import dataclass
from typing import TYPE_CHECKING

from omnid.nodes.event_log import EventLog, FirmwareEvent
from omnid.physics.kicker import charged_voltage_v, pulse
from omnid.protocol import CanFrame, Rejected
from omnid.protocol.frames import FrameKind, Kick, KickerHeartbeat, KickerStatus
from omnid.schema import ParameterError, check_fields, param

if TYPE_CHECKING:
    from omnid.nodes.drive_view import DriveView
    from omnid.physics.params import ControllerParams
    from omnid.physics.world_params import KickerParams
    from omnid.protocol import Protocol

#: the node number of the kicker in events (the drives are 1..3)
KICKER_NODE = 0


class KickerError(enum.IntFlag):
    """Latched error flags of ``Kicker_Status.Errors``."""

    COUNTER_GAP = 1  #: a command counter skipped values
    PULSE_RANGE = 2  #: a pulse longer than ``kicker.max_pulse_s`` (not fired)
    TIMEOUT = 4  #: no command for ``kicker.command_timeout_s``: the charger stopped
    NOT_READY = 8  #: a kick below ``kicker.ready_voltage_v`` (not fired)
    BAD_FRAME = 16  #: a kicker frame with a wrong DLC or out-of-range signal


class KickerState(enum.IntEnum):
    """Heartbeat state."""

    BOOT = 0
    OPERATIONAL = 1
    FAULT = 3


@dataclass(frozen=True)
class KickerBoardParams:
    """The board's firmware half of the ``kicker`` section (the physics half is
    :class:`~omnid.physics.world_params.KickerParams`)."""

    on_bus: bool = param(
        True, unit="-", doc="a kicker board on each robot's bus when a field exists (dbc profile)"
    )
    status_period_s: float = param(0.01, unit="s", ge=1e-3, le=10.0, doc="Kicker_Status period")
    heartbeat_period_s: float = param(
        0.1, unit="s", ge=1e-3, le=60.0, doc="Kicker_Heartbeat period (after boot)"
    )
    command_timeout_s: float = param(
        1.0, unit="s", gt=0.0, le=600.0, doc="no command for this long stops the charger"
    )
    ready_voltage_v: float = param(
        200.0, unit="V", ge=0.0, le=2000.0, doc="the board kicks only at or above this voltage"
    )
    canopen_node_id: int = param(
        16,
        unit="-",
        ge=1,
        le=127,
        doc="the board's node-ID on a CANopen robot (protocol.profile = cia402; EDS "
        "omnid/protocol/kicker.eds)",
    )

    def validate(self) -> None:
        """Field checks."""
        check_fields(self, "kicker")


class KickerBoard:
    """The built board of one robot: a :class:`~omnid.nodes.drive_bank.NodeGroup` on the DBC
    protocol ``proto``. With ``proto = None`` it is the firmware alone (charger, commands,
    flags, status), for a board that speaks another protocol (:mod:`.kicker_canopen`)."""

    def __init__(
        self,
        proto: Protocol | None,
        view: DriveView,
        physics: KickerParams,
        firmware: KickerBoardParams,
        counter_modulus: int | None = None,
    ) -> None:
        self.proto = proto
        self.view = view
        self.physics = physics
        self.firmware = firmware
        self.voltage_v = 0.0
        self.charge = True  #: the charger runs until a command turns it off
        self.kicks = 0
        self.errors = KickerError(0)
        self.state = KickerState.BOOT
        self._last_counter: int | None = None
        self._modulus = (
            proto.counter_modulus(FrameKind.KICK) if proto is not None else counter_modulus
        )
        self._last_command_s = 0.0
        self._last_t_s = 0.0
        self._next_status_s = 0.0
        self._next_heartbeat_s = 0.0
        self._counts: Counter[str] = Counter()
        self._log = EventLog(self._counts)

    # --- NodeGroup
    @property
    def counters(self) -> dict[str, int]:
        """Frames in and out, rejections by reason, kicks, errors raised."""
        return dict(self._counts)

    def start(self, t_s: float) -> None:
        """Power on at ``t_s``: the charger runs, the command timeout starts."""
        self._last_t_s = self._last_command_s = t_s
        self.state = KickerState.OPERATIONAL

    def boot(self, t_s: float) -> list[CanFrame]:
        """The boot heartbeat; status and heartbeats follow at their periods."""
        self.start(t_s)
        self._next_status_s = t_s + self.firmware.status_period_s
        self._next_heartbeat_s = t_s + self.firmware.heartbeat_period_s
        return [self._send(KickerHeartbeat(int(KickerState.BOOT)))]

    def handle(self, frame: CanFrame, t_s: float) -> list[CanFrame]:
        """A frame for the board: a kick command, or a counted rejection."""
        self._counts["rx_frames"] += 1
        assert self.proto is not None, "the firmware alone decodes no DBC frames"
        typed = self.proto.decode(frame)
        if isinstance(typed, Rejected):
            self._counts[f"rejected_{typed.reason.value}"] += 1
            if typed.kind is FrameKind.KICK:
                self._flag(KickerError.BAD_FRAME, t_s, f"bad kick frame: {typed.reason.value}")
            return []
        if not isinstance(typed, Kick):
            self._counts["rejected_not_a_command"] += 1
            return []
        self.command(typed, t_s)
        return []

    def advance(self, t_s: float) -> None:
        """Charge up to ``t_s``; the command timeout stops the charger."""
        dt = t_s - self._last_t_s
        self._last_t_s = t_s
        if self.charge and t_s - self._last_command_s > self.firmware.command_timeout_s:
            self.charge = False
            self._flag(KickerError.TIMEOUT, t_s, "command timeout: charger stopped")
        if self.charge:
            self.voltage_v = charged_voltage_v(self.physics, self.voltage_v, dt)

    def on_tick(self, t_s: float) -> list[CanFrame]:
        """Charge, time out, and the periodic frames due at ``t_s``."""
        fw = self.firmware
        self.advance(t_s)
        out: list[CanFrame] = []
        if t_s + 1e-9 >= self._next_status_s:
            self._next_status_s += fw.status_period_s
            if self._next_status_s <= t_s:
                self._next_status_s = t_s + fw.status_period_s
            out.append(self._send(self.status()))
        if t_s + 1e-9 >= self._next_heartbeat_s:
            self._next_heartbeat_s += fw.heartbeat_period_s
            if self._next_heartbeat_s <= t_s:
                self._next_heartbeat_s = t_s + fw.heartbeat_period_s
            out.append(self._send(KickerHeartbeat(int(self.state))))
        return out

    def has_events(self) -> bool:
        return self._log.has_events()

    def drain_events(self) -> list[FirmwareEvent]:
        return self._log.drain()

    # --- the board
    def status(self) -> KickerStatus:
        """What ``Kicker_Status`` reports now."""
        world = self.view.world
        ball = world is not None and world.kick_zone(self.view.index, self.physics)
        return KickerStatus(
            voltage_v=self.voltage_v,
            charging=int(self.charge and self.voltage_v < self.physics.max_voltage_v),
            ready=int(self.voltage_v >= self.firmware.ready_voltage_v),
            ball_detected=int(ball),
            kick_count=self.kicks,
            errors=int(self.errors),
            last_counter=self._last_counter or 0,
        )

    def command(self, cmd: Kick, t_s: float) -> None:
        """A kick command (decoded from the bus): charger, clear, and a kick on a new counter."""
        self._last_command_s = t_s
        if cmd.clear_errors:
            if self.errors:
                self._log.emit(t_s, KICKER_NODE, "clear", f"kicker flags 0x{int(self.errors):02X}")
            self.errors = KickerError(0)
            self.state = KickerState.OPERATIONAL
        self.charge = bool(cmd.charge)
        new = cmd.counter is None or cmd.counter != self._last_counter
        if cmd.counter is not None and self._last_counter is not None and self._modulus:
            expected = (self._last_counter + 1) % self._modulus
            if new and cmd.counter != expected:
                self._counts["counter_gaps"] += 1
                self._flag(
                    KickerError.COUNTER_GAP,
                    t_s,
                    f"counter {cmd.counter} after {self._last_counter}",
                )
        if cmd.counter is not None:
            self._last_counter = cmd.counter
        if not new:
            self._counts["repeats"] += 1
            return
        if cmd.mode in (1, 2) and cmd.pulse_ms > 0.0:
            self._fire(cmd.pulse_ms * 1e-3, cmd.mode == 2, t_s)

    def _fire(self, pulse_s: float, chip: bool, t_s: float) -> None:
        if pulse_s > self.physics.max_pulse_s:
            self._counts["rejected_pulse"] += 1
            self._flag(KickerError.PULSE_RANGE, t_s, f"pulse {pulse_s * 1e3:g} ms not fired")
            return
        if self.voltage_v < self.firmware.ready_voltage_v:
            self._counts["rejected_not_ready"] += 1
            self._flag(KickerError.NOT_READY, t_s, f"kick at {self.voltage_v:.1f} V not fired")
            return
        energy, self.voltage_v = pulse(self.physics, self.voltage_v, pulse_s)
        self.kicks += 1
        self._counts["kicks"] += 1
        world = self.view.world
        speed = 0.0
        if world is not None:
            speed = world.kick(self.view.index, energy, chip=chip, kicker=self.physics)
        what = "chip" if chip else "flat"
        ball = f"ball at {speed:.2f} m/s" if speed > 0.0 else "no ball on the plate"
        self._log.emit(
            t_s, KICKER_NODE, "kick", f"{what} {pulse_s * 1e3:g} ms, {energy:.1f} J: {ball}"
        )

    def _flag(self, flag: KickerError, t_s: float, detail: str) -> None:
        self._counts[f"flag_{flag.name.lower()}"] += 1  # type: ignore[union-attr]
        if not self.errors & flag:
            self._log.emit(t_s, KICKER_NODE, "flag", f"kicker {detail}")
        self.errors |= flag

    def _send(self, frame: KickerStatus | KickerHeartbeat) -> CanFrame:
        assert self.proto is not None, "the firmware alone sends no DBC frames"
        self._counts["tx_frames"] += 1
        return self.proto.encode(frame)


@dataclass(frozen=True)
class KickerBoardConfig:
    """The configured board: an :class:`~omnid.profiles.base.AuxiliaryNodes`."""

    proto: Protocol
    physics: KickerParams
    firmware: KickerBoardParams
    name: str = "kicker"

    def own_ids(self) -> frozenset[int]:
        """The command's ID: the frame the board listens to."""
        return frozenset({self.proto.frame_id(FrameKind.KICK)})

    def build(self, view: DriveView, controller: ControllerParams) -> KickerBoard:
        return KickerBoard(self.proto, view, self.physics, self.firmware)


def kicker_board(
    proto: Protocol, physics: KickerParams, firmware: KickerBoardParams
) -> KickerBoardConfig | None:
    """The board of a robot whose DBC has the kicker frames, or None (no frames or
    ``kicker.on_bus = false``)."""
    kinds = (FrameKind.KICK, FrameKind.KICKER_STATUS, FrameKind.KICKER_HEARTBEAT)
    if not firmware.on_bus:
        return None
    missing = [k.value for k in kinds if not proto.supports(k)]
    if len(missing) == len(kinds):
        return None
    if missing:
        raise ParameterError(
            "protocol.kick_pulse",
            "",
            f"all three kicker messages or none; {', '.join(missing)} not mapped",
        )
    return KickerBoardConfig(proto, physics, firmware)
