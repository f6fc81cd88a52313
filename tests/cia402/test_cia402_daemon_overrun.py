"""``omnid run --profile cia402`` reports its receive-queue overflows: EMCY 0x8110 on every node,
then 0x0000 once no frame was lost for ``cia402.can_overrun_clear_s`` (CiA 301 EMCY)."""

from __future__ import annotations

import time

import can

from omnid.testing import Emulator

OVERRUN = bytes.fromhex("10 81 11 00 00 00 00 00")
CLEARED = bytes.fromhex("00 00 00 00 00 00 00 00")


def _emcys_until(bus: can.BusABC, want: set[tuple[int, bytes]], timeout_s: float) -> set:
    seen: set[tuple[int, bytes]] = set()
    deadline = time.monotonic() + timeout_s
    while not want <= seen and time.monotonic() < deadline:
        msg = bus.recv(0.05)
        if msg is not None and 0x081 <= msg.arbitration_id <= 0x083:
            seen.add((msg.arbitration_id, bytes(msg.data)))
    return seen


def test_a_receive_overflow_is_an_emcy_8110_that_clears(omnid_emulator) -> None:  # type: ignore[no-untyped-def]
    emu: Emulator = omnid_emulator(
        profile="cia402",
        interface="virtual",  # the flood needs the in-process bus (the VM tier runs others)
        process=False,
        lockstep=False,
        sets=[
            "daemon.rx_queue_frames=16",
            "daemon.rx_batch_frames=1",
            "cia402.can_overrun_clear_s=0.3",
        ],
    )
    with can.Bus(**emu.bus_kwargs) as bus:
        flood = can.Message(arbitration_id=0x7E5, data=b"\x00", is_extended_id=False)
        for _ in range(2000):  # far more than 17 frames a tick can take
            bus.send(flood)
        raised = {(n, OVERRUN) for n in (0x081, 0x082, 0x083)}
        assert raised <= _emcys_until(bus, raised, 5.0)
        cleared = {(n, CLEARED) for n in (0x081, 0x082, 0x083)}
        assert cleared <= _emcys_until(bus, cleared, 5.0)
    counters = emu.counters()
    assert counters["rx_overflow"] > 0
    assert counters["node.rx_overruns"] >= 1
