"""decode() never raises: each bad input gives Rejected with a reason from the fixed enum."""

from __future__ import annotations

import random

import pytest

from omnid.protocol import (
    CanFrame,
    FrameKind,
    Protocol,
    Rejected,
    RejectReason,
    Sync,
)

R = RejectReason
K = FrameKind
CASES: list[tuple[str, CanFrame, Rejected]] = [
    ("unknown standard id", CanFrame(0x7FF, bytes(8)), Rejected(R.UNKNOWN_ID)),
    ("unknown id with out-of-11-bit value", CanFrame(0x12345, bytes(8)), Rejected(R.UNKNOWN_ID)),
    ("feedback with DLC 7", CanFrame(0x182, bytes(7)), Rejected(R.WRONG_DLC, 2, K.FEEDBACK)),
    ("request with DLC 4", CanFrame(0x603, bytes(4)), Rejected(R.WRONG_DLC, 3, K.REQUEST)),
    ("heartbeat with DLC 8", CanFrame(0x701, bytes(8)), Rejected(R.WRONG_DLC, 1, K.HEARTBEAT)),
    ("sync with DLC 2", CanFrame(0x080, bytes(2)), Rejected(R.WRONG_DLC, None, K.SYNC)),
    ("command with 12 bytes", CanFrame(0x201, bytes(12)), Rejected(R.WRONG_DLC, 1, K.COMMAND)),
    (
        "command on extended 0x201",
        CanFrame(0x201, bytes(8), is_extended=True),
        Rejected(R.EXTENDED_ID, 1, K.COMMAND),
    ),
    (
        "unknown extended id",
        CanFrame(0x1ABCDEF, bytes(8), is_extended=True),
        Rejected(R.EXTENDED_ID),
    ),
    (
        "RTR for feedback",
        CanFrame(0x181, b"", is_remote=True),
        Rejected(R.REMOTE_FRAME, 1, K.FEEDBACK),
    ),
    ("error frame", CanFrame(0x20000004, bytes(8), is_error=True), Rejected(R.ERROR_FRAME)),
    ("FD command", CanFrame(0x202, bytes(8), is_fd=True), Rejected(R.FD_FRAME, 2, K.COMMAND)),
    ("FD unknown id", CanFrame(0x333, bytes(64), is_fd=True), Rejected(R.FD_FRAME)),
    (
        "mode 3",
        CanFrame(0x201, bytes.fromhex("0000000003000000")),
        Rejected(R.OUT_OF_RANGE, 1, K.COMMAND),
    ),
    (
        "target speed 40000 rpm",
        CanFrame(0x203, (400000).to_bytes(4, "little") + bytes(4)),
        Rejected(R.OUT_OF_RANGE, 3, K.COMMAND),
    ),
    (
        "all-command mode 255",
        CanFrame(0x210, bytes.fromhex("000000000000FF00")),
        Rejected(R.OUT_OF_RANGE, None, K.COMMAND_ALL),
    ),
    (
        "status state 4",
        CanFrame(0x282, bytes.fromhex("0400000000000000")),
        Rejected(R.OUT_OF_RANGE, 2, K.STATUS),
    ),
    (
        "status error bit 7",
        CanFrame(0x281, bytes.fromhex("0180000000000000")),
        Rejected(R.OUT_OF_RANGE, 1, K.STATUS),
    ),
    (
        "response error code 6",
        CanFrame(0x581, bytes.fromhex("8001060000000000")),
        Rejected(R.OUT_OF_RANGE, 1, K.RESPONSE),
    ),
    ("heartbeat state 9", CanFrame(0x703, b"\x09"), Rejected(R.OUT_OF_RANGE, 3, K.HEARTBEAT)),
    ("data is None", CanFrame(0x201, None), Rejected(R.MALFORMED)),  # type: ignore[arg-type]
    ("can_id is a string", CanFrame("0x201", bytes(8)), Rejected(R.UNKNOWN_ID)),  # type: ignore[arg-type]
]


@pytest.mark.parametrize(("what", "frame", "expected"), CASES, ids=[c[0] for c in CASES])
def test_rejection(proto: Protocol, what: str, frame: CanFrame, expected: Rejected) -> None:
    assert proto.decode(frame) == expected


def test_every_reason_is_exercised() -> None:
    assert {c[2].reason for c in CASES} == set(RejectReason)


def test_not_a_frame_at_all(proto: Protocol) -> None:
    assert proto.decode(None) == Rejected(R.MALFORMED)  # type: ignore[arg-type]
    assert proto.decode(object()) == Rejected(R.MALFORMED)  # type: ignore[arg-type]


def test_request_values_are_passed_to_the_node_even_if_not_finite(proto: Protocol) -> None:
    # the firmware answers error code 3 (out of range) for NaN; the codec must not hide the index
    got = proto.decode(CanFrame(0x601, bytes.fromhex("230100000000C07F")))
    assert got.__class__.__name__ == "Request"
    assert got.index == 1 and got.value != got.value  # type: ignore[union-attr]


def test_sync_dlc_0_and_1_are_both_valid(proto: Protocol) -> None:
    assert proto.decode(CanFrame(0x080, b"")) == Sync(None)
    assert proto.decode(CanFrame(0x080, b"\x00")) == Sync(0)


def test_random_garbage_never_raises(proto: Protocol, acme: Protocol) -> None:
    rng = random.Random(1234)
    ids = [e.frame_id for e in proto.entries + acme.entries] + [0, 0x7FF, 0x1FFFFFFF]
    for _ in range(5000):
        frame = CanFrame(
            rng.choice(ids) if rng.random() < 0.8 else rng.getrandbits(29),
            rng.randbytes(rng.choice([0, 1, 2, 5, 7, 8, 8, 8, 12, 64])),
            is_extended=rng.random() < 0.1,
            is_remote=rng.random() < 0.05,
            is_error=rng.random() < 0.02,
            is_fd=rng.random() < 0.05,
        )
        for p in (proto, acme):
            got = p.decode(frame)
            assert got is not None
            if isinstance(got, Rejected):
                assert got.reason in RejectReason
