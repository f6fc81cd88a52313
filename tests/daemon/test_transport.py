"""The bus edge over python-can ``virtual``: conversion, bounded receive, send retry, re-attach."""

from __future__ import annotations

import asyncio
import errno
import logging
import os
import time
from collections.abc import Callable

import can
import pytest
from can.interfaces.virtual import VirtualBus

from omnid.daemon.faults import FaultKnobs
from omnid.daemon.params import DaemonParams
from omnid.daemon.stats import Counters
from omnid.daemon.transport import (
    BusAttachError,
    BusSpec,
    BusTransport,
    from_message,
    is_transient,
    to_message,
)
from omnid.protocol import CanFrame


class FlakyBus(VirtualBus):
    """A real virtual bus whose send fails on demand (full SocketCAN queue, downed link)."""

    def __init__(self, channel: str, busy_sends: int = 0) -> None:
        super().__init__(channel=channel)
        self.busy_sends = busy_sends  # this many sends raise "Transmit buffer full"; -1 = forever
        self.down = False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self.down:
            raise can.CanOperationError("Failed to transmit: Network is down", errno.ENETDOWN)
        if self.busy_sends:
            self.busy_sends -= 1 if self.busy_sends > 0 else 0
            raise can.CanOperationError("Transmit buffer full")
        super().send(msg, timeout)


def make(channel: str, params: DaemonParams, factory, received: list, states: list):
    return BusTransport(
        BusSpec("virtual", channel),
        params,
        Counters(),
        FaultKnobs(0),
        on_frame=received.append,
        on_state=lambda k, r: states.append(k),
        bus_factory=factory,
    )


def drain_host(host: can.BusABC, timeout_s: float = 0.2) -> list[can.Message]:
    out = []
    while (msg := host.recv(timeout_s)) is not None:
        out.append(msg)
    return out


def test_conversion_keeps_id_kind_and_bytes() -> None:
    msg = to_message(CanFrame(0x181, b"\x01\x02\x03"))
    assert (msg.arbitration_id, msg.is_extended_id, msg.dlc, bytes(msg.data)) == (
        0x181,
        False,
        3,
        b"\x01\x02\x03",
    )
    ext = can.Message(arbitration_id=0x181, data=b"\xff", is_extended_id=True)
    assert from_message(ext) == CanFrame(0x181, b"\xff", is_extended=True)
    rtr = can.Message(arbitration_id=0x601, is_remote_frame=True, dlc=8, is_extended_id=False)
    assert from_message(rtr) == CanFrame(0x601, b"", is_remote=True)
    fd = can.Message(arbitration_id=0x201, data=bytes(12), is_fd=True, is_extended_id=False)
    assert from_message(fd).is_fd and len(from_message(fd).data) == 12


def test_transient_errors_are_told_apart() -> None:
    assert is_transient(can.CanOperationError("Transmit buffer full"))
    assert is_transient(can.CanOperationError("Failed to transmit: No buffer space", errno.ENOBUFS))
    assert not is_transient(can.CanOperationError("Failed to transmit: down", errno.ENETDOWN))
    assert not is_transient(can.CanOperationError("Cannot operate on a closed bus"))


async def test_receive_in_order_and_send(channel: str, host: can.BusABC) -> None:
    got: list[CanFrame] = []
    tr = make(channel, DaemonParams(), None, got, [])
    await tr.attach()
    try:
        for i in range(5):
            host.send(can.Message(arbitration_id=0x201, data=bytes([i]), is_extended_id=False))
        for _ in range(100):
            if len(got) == 5:
                break
            await asyncio.sleep(0.01)
        assert [f.data for f in got] == [bytes([i]) for i in range(5)]
        tr.send(CanFrame(0x181, b"\xaa\xbb"))
        (echo,) = drain_host(host)
        assert (echo.arbitration_id, bytes(echo.data), echo.is_extended_id) == (
            0x181,
            b"\xaa\xbb",
            False,
        )
    finally:
        await tr.aclose()


async def test_receive_buffer_is_bounded(channel: str, host: can.BusABC) -> None:
    got: list[CanFrame] = []
    tr = make(channel, DaemonParams(rx_queue_frames=16), None, got, [])
    await tr.attach()
    try:
        for i in range(1000):
            msg = can.Message(arbitration_id=0x7FF, data=bytes([i % 256]), is_extended_id=False)
            host.send(msg)
        time.sleep(0.5)  # the loop is blocked: the reader thread fills the bound and drops the rest
        await asyncio.sleep(0.05)
        assert len(got) == 16
        assert tr.rx_overflow == 1000 - 16
        assert [f.data[0] for f in got] == list(range(16))  # the oldest are kept, in order
    finally:
        await tr.aclose()


async def test_full_buffer_is_retried_in_order(channel: str, host: can.BusABC) -> None:
    bus = FlakyBus(channel, busy_sends=3)
    tr = make(channel, DaemonParams(tx_retries=8), lambda: bus, [], [])
    await tr.attach()
    try:
        t0 = time.perf_counter()
        for i in range(4):
            tr.send(CanFrame(0x181, bytes([i])))
        assert time.perf_counter() - t0 < 0.005  # never blocks the loop
        await asyncio.sleep(0.1)
        assert [bytes(m.data) for m in drain_host(host)] == [bytes([i]) for i in range(4)]
        c = tr.counters
        assert (c.get("tx_busy"), c.get("tx_retries"), c.get("tx_frames")) == (3, 2, 4)
        assert c.get("tx_dropped_retries") == 0
    finally:
        await tr.aclose()


async def test_frame_dropped_after_retry_bound(channel: str, host: can.BusABC) -> None:
    bus = FlakyBus(channel, busy_sends=-1)
    params = DaemonParams(tx_retries=3, tx_backoff_initial_s=1e-4, tx_backoff_max_s=1e-3)
    tr = make(channel, params, lambda: bus, [], [])
    await tr.attach()
    try:
        tr.send(CanFrame(0x181, b"\x01"))
        tr.send(CanFrame(0x182, b"\x02"))
        await asyncio.sleep(0.05)
        assert tr.counters.get("tx_dropped_retries") == 2
        bus.busy_sends = 0
        tr.send(CanFrame(0x183, b"\x03"))
        await asyncio.sleep(0.02)
        assert [m.arbitration_id for m in drain_host(host)] == [0x183]
    finally:
        await tr.aclose()


async def test_backlog_is_bounded(channel: str, host: can.BusABC) -> None:
    bus = FlakyBus(channel, busy_sends=-1)
    tr = make(
        channel,
        DaemonParams(tx_queue_frames=16, tx_backoff_initial_s=0.5, tx_backoff_max_s=0.5),
        lambda: bus,
        [],
        [],
    )
    await tr.attach()
    try:
        for i in range(100):
            tr.send(CanFrame(0x181, bytes([i])))
        assert tr.counters.get("tx_dropped_backlog_full") == 100 - 16
    finally:
        await tr.aclose()


async def test_bus_down_logs_once_and_reattaches(
    channel: str, host: can.BusABC, caplog: pytest.LogCaptureFixture
) -> None:
    buses: list[FlakyBus] = []
    failures = [2]

    def factory() -> can.BusABC:
        if buses and failures[0] > 0:
            failures[0] -= 1
            raise OSError(errno.ENODEV, "No such device")
        buses.append(FlakyBus(channel))
        return buses[-1]

    states: list[str] = []
    params = DaemonParams(reattach_initial_s=0.01, reattach_max_s=0.02)
    tr = make(channel, params, factory, [], states)
    await tr.attach()
    try:
        caplog.set_level(logging.WARNING, logger="omnid.daemon.transport")
        buses[0].down = True
        for _ in range(5):
            tr.send(CanFrame(0x181, b"\x00"))  # first fails and detaches; the rest are dropped
        assert not tr.attached and states == ["bus_down"]
        for _ in range(100):
            if tr.attached:
                break
            await asyncio.sleep(0.01)
        assert tr.attached and len(buses) == 2
        tr.send(CanFrame(0x182, b"\x01"))
        assert [m.arbitration_id for m in drain_host(host)] == [0x182]
        assert states == ["bus_down", "bus_up"]
        assert tr.counters.get("reattach_failures") == 2
        assert tr.counters.get("tx_dropped_detached") == 4
        warnings = [r for r in caplog.records if "went away" in r.getMessage()]
        assert len(warnings) == 1
    finally:
        await tr.aclose()


def failing_factory(code: int) -> Callable[[], can.BusABC]:
    """A bus factory failing as python-can's socketcan does (a plain ``OSError``)."""

    def open_bus() -> can.BusABC:
        raise OSError(code, os.strerror(code))

    return open_bus


async def attach_error(code: int) -> str:
    spec = BusSpec("socketcan", "vcan-missing0")
    tr = BusTransport(
        spec,
        DaemonParams(),
        Counters(),
        FaultKnobs(),
        lambda f: None,
        lambda k, r: None,
        failing_factory(code),
    )
    with pytest.raises(BusAttachError) as info:
        await tr.attach()
    return str(info.value)


async def test_missing_socketcan_interface_names_the_fix() -> None:
    text = await attach_error(errno.ENODEV)
    assert "'vcan-missing0' ([Errno 19] No such device)" in text
    assert "sudo scripts/setup-vcan vcan-missing0" in text and "--interface virtual" in text
    assert "no SocketCAN support" not in text


async def test_kernel_without_socketcan_names_the_alternatives() -> None:
    text = await attach_error(errno.EAFNOSUPPORT)
    assert "this kernel has no SocketCAN support ([Errno 97]" in text
    assert "omnid run --interface virtual --channel vcan-missing0" in text
    assert "omnid simulate" in text and "scripts/vm-test" in text
    assert "setup-vcan" not in text  # cannot work without kernel CAN
