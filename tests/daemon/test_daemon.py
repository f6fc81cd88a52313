"""The real daemon over python-can ``virtual`` with a host bus on the same channel."""

from __future__ import annotations

import random
import re
import socket
import struct
import threading
import time
from pathlib import Path
from typing import Any

import can
import pytest

from omnid.sdnotify import SdNotifier
from tests.daemon.daemon_harness import (
    FEEDBACK_IDS,
    RunningDaemon,
    collect,
    collect_until_quiet,
    command,
    feedback,
    make_setup,
    request,
    sync,
)


def by_id(msgs: list[can.Message], can_id: int) -> list[can.Message]:
    return [m for m in msgs if m.arbitration_id == can_id]


@pytest.mark.parametrize("time_scale", [0.25])  # slow motion: tolerant of a loaded CI box
def test_feedback_rate_within_5_percent(channel: str, host: can.BusABC, time_scale: float) -> None:
    with RunningDaemon(make_setup(channel, [f"daemon.time_scale={time_scale}"])) as d:
        collect(host, 0.3)  # boot and warm-up
        t0 = time.monotonic()
        msgs = collect(host, 2.0)
        elapsed = time.monotonic() - t0
        counters = d.stop()
    expected = 1000.0 * time_scale  # feedback period 1 ms of simulated time
    for can_id in FEEDBACK_IDS:
        rate = len(by_id(msgs, can_id)) / elapsed
        assert rate == pytest.approx(expected, rel=0.05), (hex(can_id), rate, counters)
    assert counters["ticks"] > 2000 * time_scale and counters["jitter_p50_us"] > 0.0


def test_encoder_counts_follow_commanded_speed(channel: str, host: can.BusABC) -> None:
    setup = make_setup(channel, ["daemon.lockstep=true"])
    counts_per_rev = setup.robots[0].robot.encoder.counts_per_rev
    with RunningDaemon(setup):
        collect_until_quiet(host, 0.2)  # boot heartbeats
        for i in range(1000):  # 1 s of simulated time, a command every 20 ms
            if i % 20 == 0:
                host.send(command(1, 1000.0, 1, i // 20))
            host.send(sync())
        msgs = collect_until_quiet(host)
    fb = [feedback(m) for m in by_id(msgs, 0x181)]
    assert len(fb) == 1000  # one per Sync: a feedback period each
    (c0, _, _), (c1, _, _) = fb[500], fb[999]
    counts_per_s = (c1 - c0) / 0.499
    assert counts_per_s == pytest.approx(1000.0 / 60.0 * counts_per_rev, rel=0.03)
    assert all(abs(speed - 1000) < 50 for _, speed, _ in fb[500:])


def status_of(msgs: list[can.Message], node: int) -> tuple[int, int]:
    """(State, Errors) of the last MCn_Status."""
    last = by_id(msgs, 0x280 + node)[-1]
    return last.data[0], last.data[1]


def step(host: can.BusABC, frames: list[can.Message], syncs: int) -> list[can.Message]:
    for f in frames:
        host.send(f)
    for _ in range(syncs):
        host.send(sync())
    return collect_until_quiet(host, 0.2)


def test_status_flags_timeout_and_bad_frame(channel: str, host: can.BusABC) -> None:
    with RunningDaemon(make_setup(channel, ["daemon.lockstep=true"])):
        boot = collect_until_quiet(host, 0.2)
        assert sorted((m.arbitration_id, bytes(m.data)) for m in boot) == [
            (0x701, b"\x00"),
            (0x702, b"\x00"),
            (0x703, b"\x00"),
        ]
        msgs = step(host, [command(1, 500.0, 1, 1)], 50)
        assert status_of(msgs, 1) == (2, 0) and status_of(msgs, 2) == (1, 0)
        msgs = step(host, [], 100)  # no command for 100 ms more: timeout
        assert status_of(msgs, 1) == (1, 0x02)
        bad = can.Message(arbitration_id=0x202, data=b"\x01\x02\x03", is_extended_id=False)
        msgs = step(host, [bad], 20)
        assert status_of(msgs, 2) == (1, 0x08)
        msgs = step(host, [], 100)
        assert status_of(msgs, 2) == (1, 0x08)  # latched
        msgs = step(host, [request(2, 0x23, 0x20, 0.0)], 20)
        (resp,) = by_id(msgs, 0x582)
        assert bytes(resp.data) == b"\x60\x20\x00\x00\x00\x00\x00\x00"
        assert status_of(msgs, 2) == (1, 0)


def lockstep_run(channel: str) -> list[tuple[int, bool, bytes]]:
    host = can.Bus(interface="virtual", channel=channel)
    try:
        with RunningDaemon(make_setup(channel, ["daemon.lockstep=true"])):
            log = collect_until_quiet(host, 0.2)
            inputs = [command(1, 800.0, 1, 1), command(2, -400.0, 1, 1), command(3, 200.0, 2, 1)]
            inputs += [sync(i) for i in range(150)]
            inputs += [request(1, 0x40, 0x01), request(3, 0x40, 0x13)]
            inputs += [command(1, 800.0, 1, 3)]  # counter gap 1 -> 3
            inputs += [sync(i) for i in range(150)]
            for m in inputs:
                host.send(m)
            log += collect_until_quiet(host)
    finally:
        host.shutdown()
    return [(m.arbitration_id, m.is_extended_id, bytes(m.data)) for m in log]


def test_two_lockstep_runs_give_identical_frame_logs(channel: str) -> None:
    first = lockstep_run(channel)
    second = lockstep_run(channel + "-again")
    assert len(first) > 900
    assert first == second
    counts = [struct.unpack_from("<i", d)[0] for i, _, d in first if i == 0x181]
    assert counts[-1] > counts[10] > 0  # the robot really moved


def test_graceful_shutdown_closes_everything(channel: str, host: can.BusABC) -> None:
    d = RunningDaemon(make_setup(channel))
    with d:
        collect(host, 0.2)
    assert d.stopped_in_s < 1.0
    assert d.counters["ticks"] > 0 and d.counters["tx_frames"] > 0
    assert not d.daemon.transports[0].attached  # type: ignore[union-attr]


def random_frame(rng: random.Random) -> can.Message:
    ids = [0x080, 0x201, 0x202, 0x203, 0x204, 0x210, 0x601, 0x602, 0x603, 0x181, 0x581, 0x701]
    kind = rng.random()
    dlc = rng.randrange(0, 9)
    data = bytes(rng.randrange(256) for _ in range(dlc))
    can_id = rng.choice(ids) if rng.random() < 0.6 else rng.randrange(0x800)
    if kind < 0.05:
        return can.Message(arbitration_id=rng.randrange(1 << 29), data=data, is_extended_id=True)
    if kind < 0.10:
        return can.Message(
            arbitration_id=can_id, is_remote_frame=True, dlc=dlc, is_extended_id=False
        )
    if kind < 0.15:
        return can.Message(
            arbitration_id=can_id, is_error_frame=True, data=data, is_extended_id=False
        )
    if kind < 0.20:
        return can.Message(arbitration_id=can_id, is_fd=True, data=bytes(12), is_extended_id=False)
    return can.Message(arbitration_id=can_id, data=data, is_extended_id=False)


def test_alive_and_answering_after_10000_random_frames(channel: str, host: can.BusABC) -> None:
    rng = random.Random(20240601)
    setup = make_setup(channel, ["daemon.time_scale=0.1"])  # one feedback period = 10 ms wall
    with RunningDaemon(setup) as d:
        for i in range(10_000):
            host.send(random_frame(rng))
            if i % 500 == 0:
                time.sleep(0.01)  # let the daemon keep up, as a real bus would pace it
        time.sleep(0.3)
        collect(host, 0.05)
        period_wall_s = setup.robots[0].firmware.feedback_period_s / 0.1
        t0 = time.monotonic()
        host.send(request(1, 0x40, 0x13))  # read the encoder count
        answer = None
        while time.monotonic() - t0 < 1.0 and answer is None:
            msg = host.recv(0.1)
            if msg is not None and msg.arbitration_id == 0x581:
                answer = msg
        latency = time.monotonic() - t0
        later = collect(host, 0.2)
        counters = d.stop()
    assert answer is not None and answer.data[0] == 0x43 and answer.data[1] == 0x13
    # the contract is one period; the margin absorbs scheduling on a loaded 2-core machine
    assert latency < 3 * period_wall_s, latency
    assert by_id(later, 0x181), "feedback stopped"
    assert counters["rx_frames"] + counters["rx_overflow"] >= 10_001
    assert counters["node.rx"] >= 5_000  # most frames handled, refusals counted by reason
    assert counters.get("rx_handler_errors", 0) == 0


class Stall:
    """A service that blocks the loop once for ``stall_s`` (an overrun on purpose)."""

    name = "stall"

    def __init__(self, at_s: float, stall_s: float) -> None:
        self.at_s, self.stall_s, self.done = at_s, stall_s, False

    async def start(self, ctx: Any) -> None:
        self.ctx = ctx

    def after_tick(self, t_s: float) -> None:
        if not self.done and t_s >= self.at_s:
            self.done = True
            time.sleep(self.stall_s)

    async def close(self) -> None:
        pass


def test_overrun_is_counted_and_skipped(channel: str, host: can.BusABC) -> None:
    stall = Stall(0.2, 0.03)
    with RunningDaemon(make_setup(channel, services=[stall])):
        msgs = collect(host, 0.6)
    counters = stall.ctx.counters()
    assert stall.done and counters["overruns"] >= 1
    assert counters["missed_ticks"] >= 25  # 30 ms at 1 kHz, less what ran
    assert counters["slipped_ticks"] >= counters["missed_ticks"] - 5 * counters["overruns"]
    times = [m.timestamp for m in by_id(msgs, 0x181)]
    gaps = sorted(b - a for a, b in zip(times, times[1:], strict=False))
    assert gaps[-1] > 0.02 and gaps[len(gaps) // 2] == pytest.approx(0.001, abs=3e-4)


def test_sd_notify_ready_status_watchdog_stopping(
    channel: str, host: can.BusABC, tmp_path: Path
) -> None:
    path = str(tmp_path / "notify")
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(path)
    sock.settimeout(0.5)
    got: list[str] = []

    def read() -> None:  # concurrently: a unix datagram queue holds only ~10 messages
        while True:
            try:
                got.append(sock.recv(4096).decode())
            except (TimeoutError, OSError):
                return

    reader = threading.Thread(target=read)
    reader.start()
    notifier = SdNotifier.from_env({"NOTIFY_SOCKET": path, "WATCHDOG_USEC": "200000"})
    setup = make_setup(channel, ["daemon.status_interval_s=0.2"], notifier=notifier)
    try:
        with RunningDaemon(setup):
            collect(host, 1.0)
        reader.join(5)
    finally:
        sock.close()
        notifier.close()
    assert got[0] == "READY=1"
    assert got[-1] == "STOPPING=1"
    assert sum(m == "WATCHDOG=1" for m in got) >= 5  # every 0.1 s from the control loop
    statuses = [m for m in got if m.startswith("STATUS=")]
    assert len(statuses) >= 3
    assert re.match(
        r"STATUS=t [\d.]+ s, tick \d+/s, rx 0/s, tx \d+/s, jitter p99 \d+ us", statuses[-1]
    ), statuses[-1]
