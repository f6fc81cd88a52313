"""The raw CAN frame message: id, flags, data, direction and the fields the protocol decodes."""

from __future__ import annotations

import dataclasses
import enum
from typing import Any

from omnid.protocol import CanFrame, FrameKind, Protocol, Rejected
from omnid.protocol.frames import KIND_OF

#: message kinds the host sends to the nodes; the others are sent by the nodes
HOST_TO_NODE = frozenset(
    {FrameKind.COMMAND, FrameKind.COMMAND_ALL, FrameKind.REQUEST, FrameKind.SYNC}
)


def frame_message(frame: CanFrame, protocol: Protocol | None, t_s: float) -> dict[str, Any]:
    """The JSON message of one frame seen on the bus at simulation time ``t_s``.

    ``direction`` follows from the message kind (``host->node`` for commands, requests and
    Syncs, ``node->host`` for what the controllers send), ``"?"`` for a frame the protocol
    does not know; ``fields`` are the typed frame's values (the reason when rejected, empty
    without a protocol).

    >>> from omnid.protocol import load_default_protocol
    >>> msg = frame_message(CanFrame(0x201, bytes.fromhex("1027000001260000")),
    ...                     load_default_protocol(), 0.5)
    >>> msg["direction"], msg["kind"], msg["node"], msg["fields"]["target_motor_rpm"]
    ('host->node', 'command', 1, 1000.0)
    """
    decoded = protocol.decode(frame) if protocol is not None else None
    out: dict[str, Any] = {
        "t_s": t_s,
        "id": frame.can_id,
        "extended": frame.is_extended,
        "remote": frame.is_remote,
        "error": frame.is_error,
        "fd": frame.is_fd,
        "dlc": len(frame.data),
        "data": bytes(frame.data).hex(),
    }
    kind: FrameKind | None
    if decoded is None:
        kind, out["fields"], out["node"] = None, {}, None
    elif isinstance(decoded, Rejected):
        kind = decoded.kind
        out["fields"] = {"rejected": decoded.reason.value}
        out["node"] = decoded.node
    else:
        kind = KIND_OF[type(decoded)]
        fields = {f.name: _plain(getattr(decoded, f.name)) for f in dataclasses.fields(decoded)}
        out["node"] = fields.pop("node", None)
        out["fields"] = fields
    out["kind"] = kind.value if kind is not None else "unknown"
    if kind is None:
        out["direction"] = "?"
    else:
        out["direction"] = "host->node" if kind in HOST_TO_NODE else "node->host"
    return out


def _plain(value: Any) -> Any:
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value
