"""CAN protocol layer: typed frames and a codec compiled once from a DBC plus a role mapping.

Pure package (no bus, no asyncio, no logging, no clock); the only file access is in
:mod:`omnid.protocol.files`.
"""

from omnid.protocol.frames import (
    KIND_OF,
    CanFrame,
    Command,
    CommandAll,
    ErrorCode,
    ErrorFlag,
    Feedback,
    FrameKind,
    Heartbeat,
    Mode,
    Op,
    Rejected,
    RejectReason,
    Request,
    Response,
    State,
    Status,
    Sync,
    TypedFrame,
)

__all__ = [
    "KIND_OF",
    "CanFrame",
    "Command",
    "CommandAll",
    "ErrorCode",
    "ErrorFlag",
    "Feedback",
    "FrameKind",
    "Heartbeat",
    "Mode",
    "Op",
    "Rejected",
    "RejectReason",
    "Request",
    "Response",
    "State",
    "Status",
    "Sync",
    "TypedFrame",
]
