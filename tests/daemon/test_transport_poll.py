"""The polled virtual bus (no reader thread), the batched send path and a failing tick."""

from __future__ import annotations

import asyncio
import struct
import threading
import time

import can
import pytest

from omnid.daemon.core import Daemon
from omnid.daemon.params import DaemonParams
from omnid.protocol import CanFrame
from tests.daemon.daemon_harness import FEEDBACK_IDS, RunningDaemon, make_setup
from tests.daemon.test_transport import FlakyBus, drain_host, make


def _frames(host: can.BusABC, n: int) -> None:
    for i in range(n):
        host.send(
            can.Message(arbitration_id=0x7FF, data=struct.pack("<H", i), is_extended_id=False)
        )


def _index(frame: CanFrame) -> int:
    return int(struct.unpack("<H", frame.data)[0])


async def test_polled_bus_has_no_thread_and_delivers_in_order_on_poll(
    channel: str, host: can.BusABC
) -> None:
    got: list[CanFrame] = []
    tr = make(channel, DaemonParams(), None, got, [])
    tr.poll_rx = True
    await tr.attach()
    try:
        assert tr.polling
        assert not [t for t in threading.enumerate() if t.name == "omnid-can-rx"]
        _frames(host, 5)
        await asyncio.sleep(0.02)
        assert got == []  # nothing is read behind the owner's back
        tr.poll()
        assert [_index(f) for f in got] == [0, 1, 2, 3, 4]
        assert tr.counters.get("rx_frames") == 5
        tr.poll()  # nothing new: nothing happens
        assert len(got) == 5
    finally:
        await tr.aclose()
    assert not tr.polling


async def test_poll_is_bounded_per_call_and_overall(channel: str, host: can.BusABC) -> None:
    got: list[CanFrame] = []
    tr = make(channel, DaemonParams(rx_queue_frames=16, rx_batch_frames=8), None, got, [])
    tr.poll_rx = True
    await tr.attach()
    try:
        _frames(host, 1000)
        tr.poll()  # 8 handled now, 16 left waiting, the 976 oldest dropped and counted
        assert [_index(f) for f in got] == list(range(976, 984))
        assert tr.rx_overflow == 976
        tr.poll()
        tr.poll()
        tr.poll()
        assert [_index(f) for f in got] == list(range(976, 1000))
        assert tr.counters.get("rx_frames") == 24 and tr.rx_overflow == 976
    finally:
        await tr.aclose()


async def test_without_poll_rx_a_virtual_bus_keeps_its_reader_thread(
    channel: str, host: can.BusABC
) -> None:
    got: list[CanFrame] = []
    tr = make(channel, DaemonParams(), None, got, [])
    await tr.attach()
    try:
        assert not tr.polling
        _frames(host, 3)
        for _ in range(100):
            if len(got) == 3:
                break
            await asyncio.sleep(0.01)
        assert [_index(f) for f in got] == [0, 1, 2]
    finally:
        await tr.aclose()


async def test_send_many_in_order_and_busy_frames_go_to_the_backlog(
    channel: str, host: can.BusABC
) -> None:
    bus = FlakyBus(channel, busy_sends=0)
    tr = make(channel, DaemonParams(), lambda: bus, [], [])
    await tr.attach()
    try:
        tr.send_many([CanFrame(0x181, bytes([i])) for i in range(3)])
        assert [bytes(m.data) for m in drain_host(host, 0.05)] == [b"\x00", b"\x01", b"\x02"]
        assert tr.counters.get("tx_frames") == 3
        bus.busy_sends = 2  # the second frame meets a full buffer twice
        tr.send_many([CanFrame(0x182, bytes([i])) for i in range(4)])
        await asyncio.sleep(0.05)
        assert [bytes(m.data) for m in drain_host(host, 0.05)] == [bytes([i]) for i in range(4)]
        c = tr.counters
        assert (c.get("tx_frames"), c.get("tx_busy"), c.get("tx_retries")) == (7, 2, 1)
    finally:
        await tr.aclose()


async def test_send_many_on_a_downed_bus_detaches_and_counts(
    channel: str, host: can.BusABC
) -> None:
    bus = FlakyBus(channel)
    states: list[str] = []
    tr = make(channel, DaemonParams(reattach_initial_s=10.0), lambda: bus, [], states)
    await tr.attach()
    try:
        bus.down = True
        tr.send_many([CanFrame(0x181, b"\x00"), CanFrame(0x182, b"\x00"), CanFrame(0x183, b"")])
        assert states == ["bus_down"] and not tr.attached
        assert tr.counters.get("tx_dropped_detached") == 2
        assert tr.counters.get("tx_frames") == 0
    finally:
        await tr.aclose()


def test_realtime_daemon_reads_virtual_without_a_thread_and_commands_work(
    channel: str, host: can.BusABC
) -> None:
    with RunningDaemon(make_setup(channel)) as d:
        assert d.daemon is not None and d.daemon.transports[0].polling
        assert not [t for t in threading.enumerate() if t.name == "omnid-can-rx"]
        host.send(
            can.Message(
                arbitration_id=0x201, data=struct.pack("<iBBxx", 10000, 1, 0), is_extended_id=False
            )
        )  # 1000 rpm, speed control
        time.sleep(0.3)
        counters = d.stop()
    assert counters["node.rx_command"] == 1
    speeds = [
        struct.unpack_from("<h", m.data, 4)[0]
        for m in drain_host(host, 0.05)
        if m.arbitration_id == FEEDBACK_IDS[0]
    ]
    assert speeds and max(speeds) > 500  # node 1 ran towards 1000 rpm (until its timeout)


def test_lockstep_daemon_keeps_the_reader_thread(channel: str, host: can.BusABC) -> None:
    with RunningDaemon(make_setup(channel, ["daemon.lockstep=true"])) as d:
        assert d.daemon is not None and not d.daemon.transports[0].polling
        assert [t for t in threading.enumerate() if t.name == "omnid-can-rx"]
        d.stop()


def test_a_failing_tick_ends_the_run_with_its_error(channel: str) -> None:
    class Boom(RuntimeError):
        pass

    async def main() -> None:
        daemon = Daemon(make_setup(channel))
        calls = [0]
        on_tick = daemon.slots[0].bank.on_tick

        def failing(t_s: float) -> list[CanFrame]:
            calls[0] += 1
            if calls[0] == 50:
                raise Boom("tick 50")
            return on_tick(t_s)

        daemon.slots[0].bank.on_tick = failing  # type: ignore[method-assign]
        await asyncio.wait_for(daemon.run(asyncio.Event()), 5.0)

    loop = asyncio.new_event_loop()
    try:
        with pytest.raises(BaseExceptionGroup) as info:
            loop.run_until_complete(main())
    finally:
        loop.close()
    assert (
        info.group_contains(Boom)
        if hasattr(info, "group_contains")
        else any(isinstance(e, Boom) for e in info.value.exceptions)
    )
