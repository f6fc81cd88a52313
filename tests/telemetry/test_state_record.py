"""State record encodings: JSON field names, the binary struct layout byte for byte."""

from __future__ import annotations

import json
import math
import struct

import pytest

from omnid.telemetry.state_record import (
    BINARY_ENCODING,
    BINARY_SIZE,
    JSON_ENCODING,
    StateSnapshot,
    WheelSnapshot,
    decode_state,
    encode_binary,
    encode_json,
    flag_names,
    flatten,
)


def _snap() -> StateSnapshot:
    wheels = tuple(
        WheelSnapshot(
            floats=tuple(float(10 * w + k) for k in range(8)),
            encoder_count=-1000 * (w + 1),
            state=("enabled", "fault", "boot")[w],
            errors=(0, 0x20, 0x3)[w],
        )
        for w in range(3)
    )
    return StateSnapshot(1.5, (0.25, -0.5, 0.125, 2.0, 0.0, -1.0), wheels)  # type: ignore[arg-type]


def test_json_record_fields() -> None:
    record = json.loads(encode_json(_snap()))
    assert record["t_s"] == 1.5
    assert record["pose"] == {"x_m": 0.25, "y_m": -0.5, "heading_rad": 0.125}
    assert record["twist"] == {"vx_mps": 2.0, "vy_mps": 0.0, "omega_radps": -1.0}
    assert len(record["wheels"]) == 3
    w2 = record["wheels"][1]
    assert list(w2) == [
        "slip_mps",
        "force_n",
        "normal_force_n",
        "wheel_radps",
        "motor_radps",
        "current_a",
        "voltage_v",
        "temperature_c",
        "encoder_count",
        "state",
        "errors",
    ]
    assert w2["slip_mps"] == 10.0 and w2["temperature_c"] == 17.0
    assert w2["encoder_count"] == -2000 and w2["state"] == "fault" and w2["errors"] == 0x20


def test_json_nan_becomes_null() -> None:
    snap = _snap()._replace(t_s=math.nan)
    assert json.loads(encode_json(snap))["t_s"] is None


def test_binary_layout_literal_bytes() -> None:
    data = encode_binary(_snap())
    assert len(data) == BINARY_SIZE == 56 + 3 * 77
    assert data[:8] == struct.pack("<d", 1.5) == b"\x00\x00\x00\x00\x00\x00\xf8\x3f"
    wheel1 = data[56 + 77 : 56 + 2 * 77]
    # encoder count -2000 as int64 LE, state FAULT = 3, errors 0x20 as uint32 LE
    assert wheel1[64:] == b"\x30\xf8\xff\xff\xff\xff\xff\xff" + b"\x03" + b"\x20\x00\x00\x00"
    assert data[56 + 2 * 77 + 72] == 0  # BOOT


def test_binary_and_json_decode_to_the_same_record() -> None:
    snap = _snap()
    from_binary = decode_state(encode_binary(snap), BINARY_ENCODING)
    from_json = decode_state(encode_json(snap), JSON_ENCODING)
    assert from_binary == from_json


def test_binary_wrong_size_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="287 bytes"):
        decode_state(b"\x00" * 10, BINARY_ENCODING)


def test_flatten_matches_trace_columns() -> None:
    flat = flatten(decode_state(encode_json(_snap()), JSON_ENCODING))
    for col in ("t_s", "x_m", "y_m", "heading_rad", "vx_mps", "vy_mps", "omega_radps"):
        assert col in flat
    for i in (1, 2, 3):
        for stem in (
            "slip{}_mps",
            "force{}_n",
            "wheel{}_radps",
            "motor{}_radps",
            "current{}_a",
            "voltage{}_v",
            "normal_force{}_n",
            "temperature{}_c",
            "encoder_count{}",
            "state{}",
            "errors{}",
        ):
            assert stem.format(i) in flat
    assert flat["force3_n"] == 21.0


def test_flag_names() -> None:
    assert flag_names(0) == []
    assert flag_names(0x21) == ["current_limit", "encoder_fault"]
    assert flag_names(1 << 20) == ["bit20"]
