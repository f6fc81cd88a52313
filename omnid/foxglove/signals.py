"""Topics, the numeric-signal JSON schema and message, and rate decimation (no Foxglove import).

The signal message is the state record of ``omnid/<robot>/state`` (docs/telemetry.md) as
Foxglove's Plot panel likes it: ``{"t_s", "pose": {...}, "twist": {...}, "wheels": [{...} x3]}``
with each wheel's ``state`` as the protocol code and its name beside it.
"""

from __future__ import annotations

import math
from typing import Any

from omnid.telemetry.state_record import POSE_FIELDS, TWIST_FIELDS, WHEEL_FLOAT_FIELDS, state_code

#: JSON-schema title of the signal channel
SIGNALS_SCHEMA_NAME = "omnid.Signals"
CAN_SCHEMA_NAME = "omnid.CanFrame"
#: frame of the field (parent) and of each robot's body (child): ``<robot>/base``
FIELD_FRAME = "field"
_TIME_TOLERANCE_S = 1e-9


def topics(robot: str) -> dict[str, str]:
    """Topic of each channel of ``robot``.

    >>> topics("robot1")["pose"]
    '/omnid/robot1/pose'
    """
    names = ("pose", "scene", "signals", "log", "can")
    return {name: f"/omnid/{robot}/{name}" for name in names} | {"tf": "/tf"}


def body_frame(robot: str) -> str:
    """The robot's body frame id (child of :data:`FIELD_FRAME`)."""
    return f"{robot}/base"


def _numbers(names: tuple[str, ...], unit_doc: str) -> dict[str, Any]:
    return {n: {"type": "number", "description": f"{n} ({unit_doc})"} for n in names}


def signals_schema() -> dict[str, Any]:
    """JSON schema of the signal messages (Foxglove shows its fields in the Plot panel)."""
    wheel: dict[str, Any] = _numbers(WHEEL_FLOAT_FIELDS, "unit in the name")
    wheel["encoder_count"] = {"type": "integer", "description": "unwrapped encoder count"}
    wheel["state"] = {"type": "integer", "description": "node state: 0 boot .. 3 fault"}
    wheel["state_name"] = {"type": "string"}
    wheel["errors"] = {"type": "integer", "description": "Status error flags"}
    return {
        "title": SIGNALS_SCHEMA_NAME,
        "type": "object",
        "properties": {
            "t_s": {"type": "number", "description": "simulation time, s"},
            "pose": {"type": "object", "properties": _numbers(POSE_FIELDS, "field frame")},
            "twist": {"type": "object", "properties": _numbers(TWIST_FIELDS, "robot frame")},
            "command": {
                "type": "object",
                "description": "body velocity the set speeds ask for (inverse of the kinematics)",
                "properties": _numbers(TWIST_FIELDS, "robot frame"),
            },
            "wheels": {"type": "array", "items": {"type": "object", "properties": wheel}},
        },
    }


def can_schema() -> dict[str, Any]:
    """JSON schema of the raw CAN frame messages."""
    return {
        "title": CAN_SCHEMA_NAME,
        "type": "object",
        "properties": {
            "t_s": {"type": "number"},
            "id": {"type": "integer"},
            "extended": {"type": "boolean"},
            "remote": {"type": "boolean"},
            "error": {"type": "boolean"},
            "fd": {"type": "boolean"},
            "dlc": {"type": "integer"},
            "data": {"type": "string", "description": "payload, hex"},
            "direction": {"type": "string", "description": "host->node or node->host"},
            "kind": {"type": "string"},
            "node": {"type": ["integer", "null"]},
            "fields": {"type": "object", "description": "decoded by the active protocol"},
        },
    }


def signals_message(record: dict[str, Any], command: dict[str, float] | None = None) -> dict:
    """The signal message of a state record (non-finite numbers become null).

    >>> rec = {"t_s": 1.0, "pose": {}, "twist": {}, "wheels": [{"state": "enabled"}]}
    >>> signals_message(rec)["wheels"][0]
    {'state': 2, 'state_name': 'enabled'}
    """
    wheels = []
    for wheel in record.get("wheels", []):
        item = {k: _finite(v) for k, v in wheel.items() if k != "state"}
        if "state" in wheel:
            item["state"] = state_code(str(wheel["state"]))
            item["state_name"] = str(wheel["state"])
        wheels.append(item)
    out: dict[str, Any] = {
        "t_s": _finite(record.get("t_s")),
        "pose": {k: _finite(v) for k, v in record.get("pose", {}).items()},
        "twist": {k: _finite(v) for k, v in record.get("twist", {}).items()},
        "wheels": wheels,
    }
    if command is not None:
        out["command"] = {k: _finite(v) for k, v in command.items()}
    return out


def _finite(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def log_time_ns(t_s: float) -> int:
    """Message time on the simulation time axis, ns (t = 0 at the daemon's start).

    >>> log_time_ns(1.25)
    1250000000
    """
    return max(0, round(t_s * 1e9))


class Decimator:
    """Says which instants are due at ``rate_hz`` on simulation time; never bursts to catch up.

    >>> d = Decimator(50.0)
    >>> [t for t in (0.0, 0.01, 0.02, 0.03, 0.04) if d.due(t)]
    [0.0, 0.02, 0.04]
    """

    def __init__(self, rate_hz: float, start_s: float = 0.0) -> None:
        self.period_s = 1.0 / rate_hz
        self.next_s = start_s

    def due(self, t_s: float) -> bool:
        """Whether ``t_s`` reaches the next instant (and if so, schedule the one after)."""
        if t_s + _TIME_TOLERANCE_S < self.next_s:
            return False
        self.next_s += self.period_s
        if self.next_s <= t_s:  # fell behind (a paused loop, a gap in a recording)
            self.next_s = t_s + self.period_s
        return True
