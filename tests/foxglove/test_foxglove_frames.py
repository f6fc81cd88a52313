"""The raw CAN frame message, against frames written out byte by byte (omnid.dbc, README table)."""

from __future__ import annotations

import pytest

from omnid.foxglove.can_frames import frame_message
from omnid.protocol import CanFrame, load_default_protocol

PROTO = load_default_protocol()


@pytest.mark.parametrize(
    ("can_id", "data", "kind", "node", "direction", "fields"),
    [
        # MC1_Feedback: EncoderCount int32 293438, ActualSpeed int16 690 rpm, Current 908 mA
        (0x181, "3E7A0400B2028C03", "feedback", 1, "node->host",
         {"encoder_count": 293438, "actual_speed_rpm": 690.0, "current_a": 0.908}),
        # MC1_Command: TargetSpeed 10000 x 0.1 rpm, Mode 1, Counter 0x26
        (0x201, "1027000001260000", "command", 1, "host->node",
         {"target_motor_rpm": 1000.0, "mode": 1, "counter": 38}),
        # MC3_Heartbeat, DLC 1: State 2 (enabled)
        (0x703, "02", "heartbeat", 3, "node->host", {"state": 2}),
        # Sync, DLC 0
        (0x080, "", "sync", None, "host->node", {"counter": None}),
    ],
)  # fmt: skip
def test_known_frames_are_decoded_with_their_direction(
    can_id: int, data: str, kind: str, node: int | None, direction: str, fields: dict
) -> None:
    msg = frame_message(CanFrame(can_id, bytes.fromhex(data)), PROTO, 1.5)
    assert (msg["kind"], msg["node"], msg["direction"]) == (kind, node, direction)
    assert msg["id"] == can_id and msg["dlc"] == len(data) // 2
    assert msg["data"] == data.lower() and msg["t_s"] == 1.5
    for name, value in fields.items():
        assert msg["fields"][name] == (None if value is None else pytest.approx(value))
    assert (msg["extended"], msg["remote"], msg["error"], msg["fd"]) == (False,) * 4


def test_unknown_and_bad_frames_keep_their_bytes() -> None:
    unknown = frame_message(CanFrame(0x123, b"\x01\x02"), PROTO, 0.0)
    assert (unknown["kind"], unknown["direction"], unknown["data"]) == ("unknown", "?", "0102")
    assert unknown["fields"] == {"rejected": "unknown_id"}
    short = frame_message(CanFrame(0x181, b"\x00\x00"), PROTO, 0.0)  # Feedback with DLC 2
    assert (short["kind"], short["node"], short["fields"]) == (
        "feedback",
        1,
        {"rejected": "wrong_dlc"},
    )
    raw = frame_message(CanFrame(0x181, bytes(8), is_extended=True), None, 0.0)
    assert (raw["kind"], raw["fields"], raw["extended"]) == ("unknown", {}, True)
