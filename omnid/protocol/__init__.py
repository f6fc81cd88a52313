"""CAN protocol layer: typed frames and a codec compiled once from a DBC plus a role mapping.

Pure package (no bus, no asyncio, no logging, no clock); the only file access is in
:mod:`omnid.protocol.files`.
"""

from omnid.protocol.codec import Protocol, shifted_dbc_text
from omnid.protocol.files import (
    default_dbc_text,
    load_default_protocol,
    load_protocol,
    read_dbc_text,
)
from omnid.protocol.frames import (
    KIND_OF,
    MESSAGE_KINDS,
    CanFrame,
    Command,
    CommandAll,
    ErrorCode,
    ErrorFlag,
    Feedback,
    FrameKind,
    Heartbeat,
    MessageKind,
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
from omnid.protocol.roles import ROLES, ProtocolError, ProtocolParams, RoleError, default_roles

__all__ = [
    "KIND_OF",
    "MESSAGE_KINDS",
    "ROLES",
    "Protocol",
    "ProtocolError",
    "ProtocolParams",
    "RoleError",
    "default_dbc_text",
    "default_roles",
    "load_default_protocol",
    "load_protocol",
    "read_dbc_text",
    "shifted_dbc_text",
    "CanFrame",
    "Command",
    "CommandAll",
    "ErrorCode",
    "ErrorFlag",
    "Feedback",
    "FrameKind",
    "Heartbeat",
    "MessageKind",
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
