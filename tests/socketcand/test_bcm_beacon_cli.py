"""BCM mode (subscriptions, send jobs), the discovery beacon, and `omnid run --socketcand` /
`omnid drive` as processes."""

from __future__ import annotations

import asyncio
import os
import re
import signal
import socket
import subprocess
import sys
import time

import can
import pytest
from can.interfaces.socketcand import socketcand as pycan

from omnid.daemon.busio import BusSpec
from omnid.daemon.service import ServiceStartError
from omnid.socketcand import lines, params
from omnid.socketcand.params import SocketcandParams
from omnid.socketcand.service import SocketcandService
from tests.socketcand.socketcand_harness import RawClient, collect, served


def test_bcm_subscription_delivers_only_that_id_throttled(channel: str) -> None:
    with served(channel) as s, RawClient(s.port) as raw:
        raw.handshake(channel, mode=b"< bcmmode >")
        raw.send(b"< subscribe 0 100000 181 >")  # at most one per 100 ms
        t0 = time.monotonic()
        got = [raw.element(skip_frames=False) for _ in range(5)]
        elapsed = time.monotonic() - t0
    frames = [lines.parse_frame(g) for g in got]
    assert all(f.can_id == 0x181 and len(f.data) == 8 for f, _ in frames)
    assert got[0].count(b" ") > 10  # BCM lines space the data bytes
    assert elapsed > 0.3 and all(
        b - a >= 0.099 for (_, a), (_, b) in zip(frames, frames[1:], strict=False)
    )


def test_bcm_send_job_repeats_until_deleted(channel: str) -> None:
    with served(channel) as s, RawClient(s.port) as raw, s.client() as watcher:
        raw.handshake(channel, mode=b"< bcmmode >")
        raw.send(b"< add 0 20000 123 2 be ef >")  # every 20 ms
        time.sleep(0.3)
        raw.send(b"< update 123 1 1 >< echo >")
        raw.expect(b"< echo >")
        time.sleep(0.2)
        raw.send(b"< delete 123 >< delete 123 >")
        raw.expect(b"< error no send job for 123 >")
        msgs = [m for m in collect(watcher, 0.3) if m.arbitration_id == 0x123]
        raw.send(b"< add 0 100 124 0 >")
        raw.expect(b"< error interval below 1 ms >")
    datas = [bytes(m.data) for m in msgs]
    assert 18 <= len(datas) <= 30 and datas[0] == b"\xbe\xef" and datas[-1] == b"\x01"
    gaps = [b.timestamp - a.timestamp for a, b in zip(msgs, msgs[1:], strict=False)]
    assert sorted(gaps)[len(gaps) // 2] == pytest.approx(0.02, abs=0.005)


def test_beacon_found_by_python_can(channel: str, monkeypatch: pytest.MonkeyPatch) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        udp_port = probe.getsockname()[1]
    monkeypatch.setattr(params, "BEACON_PORT", udp_port)
    monkeypatch.setattr(pycan, "DEFAULT_SOCKETCAND_DISCOVERY_PORT", udp_port)
    with served(channel, beacon=True, beacon_interval_s=0.2) as s:
        found = pycan.detect_beacon(2000)
    assert found == [
        {"interface": "socketcand", "host": "127.0.0.1", "port": s.port, "channel": channel}
    ]


def test_omnid_run_socketcand_and_omnid_drive_as_processes(channel: str) -> None:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    run = [sys.executable, "-m", "omnid", "run", "--interface", "virtual", "--channel", channel,
           "--socketcand", "127.0.0.1:0", "--no-telemetry", "--preset", "none"]  # fmt: skip
    with subprocess.Popen(run, stderr=subprocess.PIPE, text=True, env=env) as daemon:
        try:
            assert daemon.stderr is not None
            port = 0
            for line in daemon.stderr:
                if m := re.search(
                    r"serving channel \S+ on 127\.0\.0\.1:(\d+), no authentication", line
                ):
                    port = int(m.group(1))
                    break
            drive = [sys.executable, "-m", "omnid", "drive", "--socketcand", f"127.0.0.1:{port}",
                     "--channel", channel, "--duration-s", "1.5", "--ids", "181"]  # fmt: skip
            out = subprocess.run(drive, capture_output=True, text=True, timeout=60, env=env)
        finally:
            daemon.send_signal(signal.SIGINT)
            rest = daemon.communicate(timeout=20)[1]
    assert out.returncode == 0, out.stderr
    speeds = [float(x) for x in re.findall(r"ActualSpeed: (-?[\d.]+) rpm", out.stdout)]
    assert len(speeds) > 500 and abs(sum(speeds[-100:]) / 100 - 1000) < 50
    assert daemon.returncode == 0
    assert re.search(r"frames_from_clients=(2[5-9]|3[0-2])\b", rest), rest[-2000:]


def test_python_can_client_sees_frames_of_a_plain_virtual_bus_user(channel: str) -> None:
    with served(channel) as s, s.client() as client:
        with can.Bus(interface="virtual", channel=channel) as host:
            host.send(can.Message(arbitration_id=0x080, data=b"", is_extended_id=False))
        got = [m for m in collect(client, 0.5) if m.arbitration_id == 0x080]
    assert len(got) == 1 and bytes(got[0].data) == b""


def test_taken_port_is_a_service_start_error(channel: str) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        params = SocketcandParams(listen=f"127.0.0.1:{port}")
        service = SocketcandService(params, BusSpec("virtual", channel))
        with pytest.raises(ServiceStartError, match="cannot listen on '127.0.0.1:"):
            asyncio.run(service.start(None))  # type: ignore[arg-type]
        service.server.close()
