"""Typed CAN frames: the bus-neutral raw :class:`CanFrame` and one dataclass per message kind.

Pure module. Values in typed frames are in engineering units (rpm, A, V, degC); the codec applies
the DBC scaling and any unit conversion (mA -> A). Enum-valued fields are plain ``int`` so that a
decoded frame is cheap to build; the ``IntEnum`` classes below name the values and compare equal.
The codec builds frames through their slot descriptors, so keep them free of ``__post_init__``.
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
    target_motor_rpm: float
    mode: int
    counter: int | None


@dataclass(frozen=True, slots=True)
class CommandAll:
    """Host -> all nodes: three set points (node 1..3) in one frame."""

    target_motor_rpm: tuple[float, float, float]
    mode: int
    counter: int | None


@dataclass(frozen=True, slots=True)
class Feedback:
    """Node -> host: encoder count (wraps at the signal width), speed and motor current."""

    node: int
    encoder_count: int
    actual_speed_rpm: float
    current_a: float


@dataclass(frozen=True, slots=True)
class Status:
    """Node -> host: state, error flags, terminal and supply voltage, temperature, last counter."""

    node: int
    state: int
    errors: int
    voltage_v: float
    supply_voltage_v: float
    temperature_c: float
    last_counter: int


@dataclass(frozen=True, slots=True)
class Request:
    """Host -> node: parameter read (op 0x40) or write (op 0x23) at ``index``."""

    node: int
    op: int
    index: int
    value: float


@dataclass(frozen=True, slots=True)
class Response:
    """Node -> host: answer to a Request; ``value`` is the value read or written, else 0."""

    node: int
    op: int
    index: int
    error_code: int
    value: float


@dataclass(frozen=True, slots=True)
class Heartbeat:
    """Node -> host: the node's state, sent at boot and periodically."""

    node: int
    state: int


@dataclass(frozen=True, slots=True)
class Sync:
    """Host -> all: advance one period in lockstep mode; ``counter`` None for a DLC 0 Sync."""

    counter: int | None = None


TypedFrame = Command | CommandAll | Feedback | Status | Request | Response | Heartbeat | Sync

KIND_OF: dict[type, FrameKind] = {
    Command: FrameKind.COMMAND,
    CommandAll: FrameKind.COMMAND_ALL,
    Feedback: FrameKind.FEEDBACK,
    Status: FrameKind.STATUS,
    Request: FrameKind.REQUEST,
    Response: FrameKind.RESPONSE,
    Heartbeat: FrameKind.HEARTBEAT,
    Sync: FrameKind.SYNC,
}
