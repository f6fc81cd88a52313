"""socketcand with a team: each robot's channel is a socketcand bus by name."""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import can

from omnid.daemon.service import provider_service
from omnid.socketcand.provider import SocketcandProvider
from omnid.socketcand.service import SocketcandService
from tests.team.team_harness import TeamRun, drive, team_config


def _client(service: SocketcandService, channel: str) -> can.BusABC:
    port = service.address[1]
    return can.Bus(interface="socketcand", host="127.0.0.1", port=port, channel=channel)


def _frames(bus: can.BusABC, duration_s: float) -> list[can.Message]:
    out, end = [], time.monotonic() + duration_s
    while (left := end - time.monotonic()) > 0:
        if (msg := bus.recv(left)) is not None:
            out.append(msg)
    return out


def test_team_socketcand_serves_each_robot_channel_by_name(
    tmp_path: Path, new_channel: Callable[[], str]
) -> None:
    ch_a, ch_b = new_channel(), new_channel()
    toml = f'[team.robots.a]\nchannel = "{ch_a}"\n[team.robots.b]\nchannel = "{ch_b}"\n'
    config = team_config(tmp_path, toml)
    args = argparse.Namespace(socketcand="127.0.0.1:0", bus_arg=[])
    service = provider_service(SocketcandProvider(), args, config)
    assert service is not None and service.server.channels == (ch_a, ch_b)
    with TeamRun(config, [service]) as run:
        assert service.server.wait_ready(10.0)
        client_b = _client(service, ch_b)
        try:
            for step in range(5):  # robot b driven over socketcand; Syncs on a's channel
                for frame in drive(counter=step):
                    msg = can.Message(
                        arbitration_id=frame.can_id, data=frame.data, is_extended_id=False
                    )
                    client_b.send(msg)
                deadline = time.monotonic() + 10
                while run.call(lambda: run.daemon.counters.get("rx_frames")) < 3 * (step + 1):  # type: ignore[union-attr]
                    assert time.monotonic() < deadline
                    time.sleep(0.002)
                run.step(ch_a, 5)
            seen_b = _frames(client_b, 0.3)
        finally:
            client_b.shutdown()
        a, b = run.truth(0), run.truth(1)
    assert abs(b["omega_radps"]) > 0.0 and a["omega_radps"] == 0.0
    ids = {m.arbitration_id for m in seen_b}
    assert {0x181, 0x182, 0x183} <= ids  # b's feedback reached its socketcand client
    assert service.server.counters()["frames_from_clients"] == 15
