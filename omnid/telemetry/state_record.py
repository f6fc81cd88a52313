"""The state record published on ``omnid/<robot>/state``: snapshot, JSON and binary encodings.

Field names match the columns of ``omnid simulate``'s CSV (``omnid/trace.py``): the JSON
record is ``{"t_s", "pose": {x_m, y_m, heading_rad}, "twist": {vx_mps, vy_mps, omega_radps},
"wheels": [{slip_mps, force_n, ...}, x3]}``. The binary encoding is one little-endian struct,
named by the schema ``omnid.state.v1`` in the zenoh encoding.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

from omnid.protocol.frames import ErrorFlag, State

if TYPE_CHECKING:
    from omnid.physics import Robots

SCHEMA = "omnid.state.v1"
JSON_ENCODING = f"application/json;{SCHEMA}"
BINARY_ENCODING = f"application/octet-stream;{SCHEMA}"

POSE_FIELDS = ("x_m", "y_m", "heading_rad")
TWIST_FIELDS = ("vx_mps", "vy_mps", "omega_radps")
#: per-wheel float fields, in record order
WHEEL_FLOAT_FIELDS = (
    "slip_mps",
    "force_n",
    "normal_force_n",
    "wheel_radps",
    "motor_radps",
    "current_a",
    "voltage_v",
    "temperature_c",
)

#: binary state code of a node whose state is not a protocol ``State``
UNKNOWN_STATE_CODE = 255

# t_s, pose, twist; then per wheel: 8 doubles, int64 encoder count, uint8 state, uint32 errors
_HEAD = struct.Struct("<7d")
_WHEEL = struct.Struct("<8dqBI")
BINARY_SIZE = _HEAD.size + 3 * _WHEEL.size


class WheelSnapshot(NamedTuple):
    """One wheel's values at one instant (engineering units as named)."""

    floats: tuple[float, ...]  # WHEEL_FLOAT_FIELDS order
    encoder_count: int
    state: str
    errors: int


class StateSnapshot(NamedTuple):
    """Everything one state record holds; cheap to build on the loop, encoded elsewhere."""

    t_s: float
    chassis: tuple[float, ...]  # POSE_FIELDS + TWIST_FIELDS
    wheels: tuple[WheelSnapshot, WheelSnapshot, WheelSnapshot]


def take_snapshot(
    robots: Robots, index: int, states: Sequence[str], errors: Sequence[int]
) -> StateSnapshot:
    """Copy robot ``index``'s state out of the batched ``Robots`` arrays (a few microseconds)."""
    i = index
    chassis = (
        float(robots.x_m[i]),
        float(robots.y_m[i]),
        float(robots.heading_rad[i]),
        float(robots.vx_mps[i]),
        float(robots.vy_mps[i]),
        float(robots.omega_radps[i]),
    )
    columns = [getattr(robots, name)[i].tolist() for name in WHEEL_FLOAT_FIELDS]
    counts = robots.encoder_count[i].tolist()
    wheels = tuple(
        WheelSnapshot(tuple(float(col[w]) for col in columns), int(counts[w]), states[w], errors[w])
        for w in range(3)
    )
    return StateSnapshot(float(robots.t_s), chassis, wheels)  # type: ignore[arg-type]


def to_record(snap: StateSnapshot) -> dict[str, Any]:
    """The JSON-shaped record of a snapshot."""
    pose = dict(zip(POSE_FIELDS, snap.chassis[:3], strict=True))
    twist = dict(zip(TWIST_FIELDS, snap.chassis[3:], strict=True))
    wheels = []
    for wheel in snap.wheels:
        item: dict[str, Any] = dict(zip(WHEEL_FLOAT_FIELDS, wheel.floats, strict=True))
        item["encoder_count"] = wheel.encoder_count
        item["state"] = wheel.state
        item["errors"] = wheel.errors
        wheels.append(item)
    return {"t_s": snap.t_s, "pose": pose, "twist": twist, "wheels": wheels}


def encode_json(snap: StateSnapshot) -> bytes:
    """Compact JSON bytes of the record (non-finite numbers become null)."""
    record = to_record(snap)
    try:
        return json.dumps(record, separators=(",", ":"), allow_nan=False).encode()
    except ValueError:
        return json.dumps(_finite(record), separators=(",", ":")).encode()


def encode_binary(snap: StateSnapshot) -> bytes:
    """The ``omnid.state.v1`` struct: ``<7d`` then per wheel ``<8dqBI`` (state code, errors)."""
    parts = [_HEAD.pack(snap.t_s, *snap.chassis)]
    for wheel in snap.wheels:
        code = state_code(wheel.state)
        parts.append(_WHEEL.pack(*wheel.floats, wheel.encoder_count, code, wheel.errors))
    return b"".join(parts)


def state_name(code: int) -> str:
    """Lower-case name of a protocol node state code (``2`` -> ``"enabled"``)."""
    try:
        return State(code).name.lower()
    except ValueError:
        return "unknown"


def state_code(name: str) -> int:
    """Protocol code of a lower-case state name; 255 when it is not one."""
    member = State.__members__.get(name.upper())
    return UNKNOWN_STATE_CODE if member is None else int(member)


def flag_names(errors: int) -> list[str]:
    """Lower-case names of the error flags set in ``errors`` (unknown bits as ``bitN``)."""
    names = [f.name.lower() for f in ErrorFlag if f.name and errors & f.value]
    known = sum(f.value for f in ErrorFlag)
    names += [f"bit{b}" for b in range(32) if errors & ~known & (1 << b)]
    return names


def decode_state(payload: bytes, encoding: str) -> dict[str, Any]:
    """Decode a state payload of either encoding into the JSON-shaped record."""
    if encoding.startswith("application/octet-stream"):
        if len(payload) != BINARY_SIZE:
            raise ValueError(f"{SCHEMA} binary record is {BINARY_SIZE} bytes, got {len(payload)}")
        head = _HEAD.unpack_from(payload, 0)
        wheels = []
        for w in range(3):
            *floats, count, code, errs = _WHEEL.unpack_from(payload, _HEAD.size + w * _WHEEL.size)
            state = state_name(code)
            wheels.append(WheelSnapshot(tuple(floats), count, state, errs))
        return to_record(StateSnapshot(head[0], head[1:], tuple(wheels)))  # type: ignore[arg-type]
    record = json.loads(payload)
    if not isinstance(record, dict):
        raise ValueError("state record is not a JSON object")
    return record


def flatten(record: dict[str, Any]) -> dict[str, Any]:
    """Trace-style flat columns (``x_m``, ``slip1_mps``, ``state2``...) from a record."""
    flat: dict[str, Any] = {"t_s": record["t_s"], **record["pose"], **record["twist"]}
    for i, wheel in enumerate(record["wheels"], start=1):
        for name, value in wheel.items():
            stem, _, unit = name.rpartition("_")
            column = f"{stem}{i}_{unit}" if unit in _UNIT_SUFFIXES else f"{name}{i}"
            flat[column] = value
    return flat


_UNIT_SUFFIXES = {"mps", "n", "radps", "a", "v", "c"}


def _finite(obj: Any) -> Any:
    """Replace NaN and infinities (invalid JSON) by None, recursively."""
    if isinstance(obj, float):
        return obj if obj == obj and obj not in (float("inf"), float("-inf")) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    return obj
