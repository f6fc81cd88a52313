"""The daemon's send on a python-can ``virtual`` bus: what VirtualBus.send delivers, without its
deepcopy; on and off (``daemon.fast_path``) the transport puts the same frames on the channel."""

from __future__ import annotations

import asyncio
import itertools
from typing import Any

import can
import pytest
from can.interfaces.virtual import VirtualBus

from omnid.daemon.busio import VirtualQueueFull, VirtualSender, to_message
from omnid.daemon.params import DaemonParams
from omnid.protocol import CanFrame
from tests.daemon.test_transport import make

FRAMES = (
    CanFrame(0x181, bytes(range(8))),
    CanFrame(0x12345, b"\x01\x02", is_extended=True),
    CanFrame(0x701, b""),
    CanFrame(0x601, b"", is_remote=True),
    CanFrame(0x20000080, bytes(8), is_error=True, is_extended=True),
    CanFrame(0x301, bytes(range(12)), is_fd=True),
)
_names = itertools.count()

FIELDS = (
    "arbitration_id",
    "is_extended_id",
    "is_remote_frame",
    "is_error_frame",
    "dlc",
    "data",
    "is_fd",
    "is_rx",
    "channel",
    "bitrate_switch",
    "error_state_indicator",
)


def _fields(msg: can.Message) -> tuple[Any, ...]:
    return tuple(getattr(msg, f) for f in FIELDS)


def _drain(bus: can.BusABC) -> list[can.Message]:
    out = []
    while (msg := bus.recv(0.0)) is not None:
        out.append(msg)
    return out


@pytest.mark.parametrize("own", [False, True])
def test_each_receiver_gets_what_virtualbus_send_gives_it(own: bool) -> None:
    channel = f"omnid-vsend-{next(_names)}"
    sender = VirtualBus(channel=channel, receive_own_messages=own)
    a, b = VirtualBus(channel=channel), VirtualBus(channel=channel)
    try:
        for frame in FRAMES:
            sender.send(to_message(frame))
        expected = [_drain(x) for x in (a, b, sender)]
        assert VirtualSender(sender).send(FRAMES) == len(FRAMES)
        got = [_drain(x) for x in (a, b, sender)]
        assert [len(x) for x in got] == [6, 6, 6 if own else 0]
        for want, have in zip(expected, got, strict=True):
            assert [_fields(m) for m in have] == [_fields(m) for m in want]
            assert all(m.timestamp > 0 for m in have)
        assert got[0][0].data is not got[1][0].data  # each receiver its own bytes
        assert got[0][0].data is not got[0][1].data
    finally:
        for x in (sender, a, b):
            x.shutdown()


def test_preserved_timestamps_are_zero_as_a_frame_has_none() -> None:
    channel = f"omnid-vsend-{next(_names)}"
    sender, a = VirtualBus(channel=channel, preserve_timestamps=True), VirtualBus(channel=channel)
    try:
        VirtualSender(sender).send(FRAMES[:1])
        sender.send(to_message(FRAMES[0]))
        assert [m.timestamp for m in _drain(a)] == [0.0, 0.0]
    finally:
        sender.shutdown()
        a.shutdown()


def test_a_full_receiver_is_an_error_after_the_others_got_the_frame() -> None:
    channel = f"omnid-vsend-{next(_names)}"
    sender, roomy = VirtualBus(channel=channel), VirtualBus(channel=channel)
    tight = VirtualBus(channel=channel, rx_queue_size=2)
    try:
        with pytest.raises(VirtualQueueFull, match="one or more recipients") as err:
            VirtualSender(sender).send(FRAMES[:4])
        assert err.value.sent == 2  # frames 0 and 1 went; frame 2 found the tight queue full
        assert [m.arbitration_id for m in _drain(roomy)] == [0x181, 0x12345, 0x701]
        assert len(_drain(tight)) == 2
    finally:
        for x in (sender, roomy, tight):
            x.shutdown()
    with pytest.raises(can.CanOperationError):
        VirtualSender(sender).send(FRAMES[:1])  # a closed bus, as python-can says


async def _through_transport(fast: bool) -> list[tuple[Any, ...]]:
    """What a host receives of frames the transport sends (send_many, then send)."""
    channel = f"omnid-vsend-{next(_names)}"
    host = VirtualBus(channel=channel)
    tr = make(channel, DaemonParams(fast_path=fast), lambda: VirtualBus(channel=channel), [], [])
    await tr.attach()
    try:
        assert (tr._virtual is not None) is fast
        tr.send_many(list(FRAMES[:4]))
        tr.send(FRAMES[4])
        tr.send_many(list(FRAMES[5:]))
        await asyncio.sleep(0)
        assert tr.counters.get("tx_frames") == len(FRAMES)
        return [_fields(m)[:-3] for m in _drain(host)]  # all but channel and the FD flags
    finally:
        await tr.aclose()
        host.shutdown()


async def test_the_transport_sends_the_same_frames_on_either_path() -> None:
    fast, python_can = await _through_transport(True), await _through_transport(False)
    assert len(fast) == len(FRAMES) and fast == python_can
