"""Events as JSON records: daemon events, node events and control changes alike.

Every record has ``t_s`` (simulation time) and ``kind``; the rest depends on the source.
"""

from __future__ import annotations

import dataclasses
import enum
from typing import Any


def _plain(value: Any) -> Any:
    """JSON-friendly form of enums, tuples, dataclasses and nested containers."""
    if isinstance(value, enum.Enum):
        return value.name.lower()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return str(value)


def event_record(event: object, t_s: float) -> dict[str, Any]:
    """A record for an event object from the daemon's event sink.

    Dataclass and named-tuple events keep their fields (a ``detail`` dict is merged in) and
    their own ``kind``; node events (with a ``node`` field) get ``source = "node"``. Anything
    else is recorded with its type name and text. ``t_s`` is used when the event has none.
    """
    fields: Any
    if dataclasses.is_dataclass(event) and not isinstance(event, type):
        fields = _plain(event)
    elif isinstance(event, tuple) and hasattr(event, "_asdict"):
        fields = _plain(event._asdict())
    elif isinstance(event, dict):
        fields = _plain(event)
    else:
        fields = {"kind": type(event).__name__.lower(), "text": str(event)}
    detail = fields.pop("detail", None)
    if isinstance(detail, dict):
        fields = {**detail, **fields}
    elif detail is not None:
        fields["detail"] = detail
    record: dict[str, Any] = {"t_s": t_s, "kind": type(event).__name__.lower(), **fields}
    record.setdefault("source", "node" if "node" in record else "daemon")
    return record
