"""Typed CAN frames: the bus-neutral raw :class:`CanFrame` and one dataclass per message kind.

Pure module. Values in typed frames are in engineering units (rpm, A, V, degC); the codec applies
the DBC scaling and any unit conversion (mA -> A). Enum-valued fields are plain ``int`` so that a
decoded frame is cheap to build; the ``IntEnum`` classes below name the values and compare equal.
The codec builds frames through their slot descriptors, so keep them free of ``__post_init__``.
A field's default is the value decoded when the protocol maps no signal for it.

A new message kind is a :class:`FrameKind` member, its frame class and one row of
:data:`MESSAGE_KINDS`; its roles are fields of :class:`~omnid.protocol.roles.ProtocolParams`.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class CanFrame:
    """A raw classic/FD CAN frame, independent of any bus library."""

    can_id: int
    data: bytes
    is_extended: bool = False
    is_remote: bool = False
    is_error: bool = False
    is_fd: bool = False


class FrameKind(enum.Enum):
    """The message kinds of the protocol; each typed frame class has one."""

    COMMAND = "command"
    COMMAND_ALL = "command_all"
    FEEDBACK = "feedback"
    STATUS = "status"
    REQUEST = "request"
    RESPONSE = "response"
    HEARTBEAT = "heartbeat"
    SYNC = "sync"
    KICK = "kick"
    KICKER_STATUS = "kicker_status"
    KICKER_HEARTBEAT = "kicker_heartbeat"


class Mode(enum.IntEnum):
    """Command mode."""

    DISABLE = 0  #: free-wheel, bridge open
    SPEED = 1  #: closed-loop speed control
    BRAKE = 2  #: terminals shorted


class State(enum.IntEnum):
    """Controller state reported in Status and Heartbeat."""

    BOOT = 0
    DISABLED = 1
    ENABLED = 2
    FAULT = 3


class ErrorFlag(enum.IntFlag):
    """Bits of ``Status.errors``."""

    CURRENT_LIMIT = 1 << 0
    COMMAND_TIMEOUT = 1 << 1
    VOLTAGE_SATURATED = 1 << 2
    BAD_FRAME = 1 << 3
    OVERTEMPERATURE = 1 << 4
    ENCODER_FAULT = 1 << 5
    COUNTER_GAP = 1 << 6


class Op(enum.IntEnum):
    """Request and response opcodes."""

    READ = 0x40
    WRITE = 0x23
    READ_OK = 0x43
    WRITE_OK = 0x60
    ERROR = 0x80


class ErrorCode(enum.IntEnum):
    """``Response.error_code`` values."""

    OK = 0
    UNKNOWN_INDEX = 1
    READ_ONLY = 2
    OUT_OF_RANGE = 3
    UNKNOWN_OP = 4
    BAD_LENGTH = 5


class RejectReason(enum.Enum):
    """Why :meth:`Protocol.decode` did not return a typed frame."""

    UNKNOWN_ID = "unknown_id"  #: standard ID not in the protocol
    WRONG_DLC = "wrong_dlc"  #: data length differs from the message's DLC
    EXTENDED_ID = "extended_id"  #: 29-bit ID where the protocol has none with that ID
    REMOTE_FRAME = "remote_frame"  #: RTR frame
    ERROR_FRAME = "error_frame"  #: bus error frame
    FD_FRAME = "fd_frame"  #: CAN FD frame on a classic-CAN protocol
    OUT_OF_RANGE = "out_of_range"  #: a signal outside its DBC [min, max]
    MALFORMED = "malformed"  #: a frame object whose fields have the wrong types


@dataclass(frozen=True, slots=True)
class Rejected:
    """A frame the codec refused; ``node`` (1..3) and ``kind`` are set when the ID was known."""

    reason: RejectReason
    node: int | None = None
    kind: FrameKind | None = None


@dataclass(frozen=True, slots=True)
class Command:
    """Host -> node: speed set point at the motor shaft. ``counter`` is None if not in protocol."""

    node: int
    target_motor_rpm: float = 0.0
    mode: int = Mode.SPEED.value  #: a protocol without a mode signal commands speed control
    counter: int | None = None


@dataclass(frozen=True, slots=True)
class CommandAll:
    """Host -> all nodes: three set points (node 1..3) in one frame."""

    target_motor_rpm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mode: int = Mode.SPEED.value
    counter: int | None = None


@dataclass(frozen=True, slots=True)
class Feedback:
    """Node -> host: encoder count (wraps at the signal width), speed and motor current."""

    node: int
    encoder_count: int = 0
    actual_speed_rpm: float = 0.0
    current_a: float = 0.0


@dataclass(frozen=True, slots=True)
class Status:
    """Node -> host: state, error flags, terminal and supply voltage, temperature, last counter."""

    node: int
    state: int = 0
    errors: int = 0
    voltage_v: float = 0.0
    supply_voltage_v: float = 0.0
    temperature_c: float = 0.0
    last_counter: int = 0


@dataclass(frozen=True, slots=True)
class Request:
    """Host -> node: parameter read (op 0x40) or write (op 0x23) at ``index``."""

    node: int
    op: int = 0
    index: int = 0
    value: float = 0.0


@dataclass(frozen=True, slots=True)
class Response:
    """Node -> host: answer to a Request; ``value`` is the value read or written, else 0."""

    node: int
    op: int = 0
    index: int = 0
    error_code: int = 0
    value: float = 0.0


@dataclass(frozen=True, slots=True)
class Heartbeat:
    """Node -> host: the node's state, sent at boot and periodically."""

    node: int
    state: int = 0


@dataclass(frozen=True, slots=True)
class Sync:
    """Host -> all: advance one period in lockstep mode; ``counter`` None for a DLC 0 Sync."""

    counter: int | None = None


@dataclass(frozen=True, slots=True)
class Kick:
    """Host -> kicker board: a kick (``mode`` 1 flat, 2 chip; 0 none) of ``pulse_ms``, the
    charger on or off, clear the error flags; a new ``counter`` value is a new command."""

    pulse_ms: float = 0.0
    mode: int = 0
    charge: int = 1
    clear_errors: int = 0
    counter: int | None = None


@dataclass(frozen=True, slots=True)
class KickerStatus:
    """Kicker board -> host: capacitor voltage, charger, ready, light barrier, kicks, flags."""

    voltage_v: float = 0.0
    charging: int = 0
    ready: int = 0
    ball_detected: int = 0
    kick_count: int = 0
    errors: int = 0
    last_counter: int = 0


@dataclass(frozen=True, slots=True)
class KickerHeartbeat:
    """Kicker board -> host: its state (0 boot, 1 operational, 3 fault)."""

    state: int = 0


TypedFrame = (
    Command
    | CommandAll
    | Feedback
    | Status
    | Request
    | Response
    | Heartbeat
    | Sync
    | Kick
    | KickerStatus
    | KickerHeartbeat
)


@dataclass(frozen=True, slots=True)
class MessageKind:
    """What a message kind is: its typed frame class and its message in the shipped omnid.dbc."""

    kind: FrameKind
    frame_class: type
    message: str  #: message name in omnid.dbc, ``{n}`` = node 1..3 for per-node kinds
    allow_empty: bool = False  #: a DLC 0 frame is valid; its roles may name a bare message

    @property
    def per_node(self) -> bool:
        """Each node has its own message (the frame has a ``node`` field), else one is shared."""
        return "node" in self.frame_class.__dataclass_fields__  # type: ignore[attr-defined]


_K = FrameKind
#: The one table of message kinds; everything else about a kind is derived from it.
MESSAGE_KINDS: dict[FrameKind, MessageKind] = {
    k.kind: k
    for k in (
        MessageKind(_K.COMMAND, Command, "MC{n}_Command"),
        MessageKind(_K.COMMAND_ALL, CommandAll, "MC_CommandAll"),
        MessageKind(_K.FEEDBACK, Feedback, "MC{n}_Feedback"),
        MessageKind(_K.STATUS, Status, "MC{n}_Status"),
        MessageKind(_K.REQUEST, Request, "MC{n}_Request"),
        MessageKind(_K.RESPONSE, Response, "MC{n}_Response"),
        MessageKind(_K.HEARTBEAT, Heartbeat, "MC{n}_Heartbeat"),
        MessageKind(_K.SYNC, Sync, "Sync", allow_empty=True),
        MessageKind(_K.KICK, Kick, "Kicker_Command"),
        MessageKind(_K.KICKER_STATUS, KickerStatus, "Kicker_Status"),
        MessageKind(_K.KICKER_HEARTBEAT, KickerHeartbeat, "Kicker_Heartbeat"),
    )
}
#: the kicker board's kinds: compiled by :meth:`Protocol.kicker_from_params`, not with the drives
KICKER_KINDS = frozenset({_K.KICK, _K.KICKER_STATUS, _K.KICKER_HEARTBEAT})
del _K

#: The kind of a typed frame: ``KIND_OF[type(frame)]``.
KIND_OF: dict[type, FrameKind] = {k.frame_class: k.kind for k in MESSAGE_KINDS.values()}
