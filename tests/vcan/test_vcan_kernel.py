"""The kernel bus and the tools themselves, before any daemon: the harness is proven here."""

from __future__ import annotations

import time

import pytest

from tests.vcan.vcan_harness import Client, cansend, wait_until

pytestmark = pytest.mark.vcan

#: kernel timestamps are printed with microsecond resolution
STAMP_SLACK_S = 1e-6


def test_cansend_to_candump_round_trip_with_kernel_timestamps(vcan0: str, capture) -> None:
    dump = capture(vcan0)
    before = time.time()
    for line in ("123#DEADBEEF", "1ABCDEF0#0102", "7FF#R", "080#"):
        cansend(vcan0, line)
    after = time.time()
    assert wait_until(lambda: len(dump.frames()) >= 4, 10.0)
    frames = dump.stop()

    got = [(f.can_id, f.data, f.is_extended, f.is_remote) for f in frames]
    assert got == [
        (0x123, b"\xde\xad\xbe\xef", False, False),
        (0x1ABCDEF0, b"\x01\x02", True, False),
        (0x7FF, b"", False, True),
        (0x080, b"", False, False),
    ]
    assert all(f.channel == vcan0 for f in frames)
    stamps = [f.timestamp_s for f in frames]
    # kernel receive timestamps: wall clock, taken while cansend ran, in send order
    assert before - STAMP_SLACK_S <= stamps[0] <= stamps[-1] <= after + STAMP_SLACK_S
    assert stamps == sorted(stamps)


def test_python_can_client_in_second_process_sees_only_its_interface(
    vcan0: str, vcan1: str
) -> None:
    client = Client(vcan0, "--duration", "20", "--max-frames", "1")
    before = time.time()
    cansend(vcan1, "321#AA")  # the other interface: must not arrive
    cansend(vcan0, "123#0011223344556677")
    after = time.time()
    summary = client.result()

    assert len(summary["frames"]) == 1
    stamp, can_id, is_extended, hexdata = summary["frames"][0]
    assert (can_id, is_extended, hexdata) == (0x123, False, "0011223344556677")
    # python-can's socketcan backend reports the kernel's SO_TIMESTAMP receive time
    assert before - STAMP_SLACK_S <= stamp <= after + STAMP_SLACK_S
