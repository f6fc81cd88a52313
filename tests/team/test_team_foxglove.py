"""A team in Foxglove: one server, each robot on its own topics, all in the frame ``field``.

The client is the Foxglove WebSocket protocol client of the Foxglove tests (``websockets`` and
``protobuf``, decoding with the schemas the server advertises).
"""

from __future__ import annotations

import argparse
import asyncio
import threading
from collections.abc import Callable
from pathlib import Path

import pytest

pytest.importorskip("foxglove")

from omnid.daemon.service import provider_service
from omnid.foxglove.provider import FoxgloveProvider  # noqa: E402
from tests.foxglove.foxglove_ws import FoxgloveClient, Received  # noqa: E402
from tests.team.team_harness import TeamRun, drive, team_config  # noqa: E402


def _poses(got: list[Received], robot: str) -> list[Received]:
    return [m for m in got if m.topic == f"/omnid/{robot}/pose"]


async def test_every_robot_of_a_team_in_one_foxglove_server(
    tmp_path: Path, new_channel: Callable[[], str]
) -> None:
    ch_a, ch_b = new_channel(), new_channel()
    toml = f'[team.robots.a]\nchannel = "{ch_a}"\n[team.robots.b]\nchannel = "{ch_b}"\n'
    config = team_config(tmp_path, toml, sets=['foxglove.listen="127.0.0.1:0"'])
    args = argparse.Namespace(foxglove=None, bus_arg=[])
    bridge = provider_service(FoxgloveProvider(), args, config)
    assert bridge is not None
    with TeamRun(config, services=[bridge]) as run:
        port = bridge.port  # type: ignore[attr-defined]
        topics = ["/omnid/a/pose", "/omnid/b/pose", "/omnid/a/scene", "/omnid/b/scene"]
        client = await FoxgloveClient.connect(port, {*topics, "/tf"})
        try:
            assert client.server_info["name"] == "omnid a, b"
            await client.subscribe(["/omnid/a/pose", "/omnid/b/pose"])
            served = bridge.served  # type: ignore[attr-defined]
            while not all(s.channels.pose.has_sinks() for s in served):
                await asyncio.sleep(0.01)
            # robot a spins (every wheel at 1000 rpm) for 0.5 s (a Sync is one 1 ms feedback
            # period); the Syncs on a's channel advance the whole batch, b included
            stepping = threading.Thread(target=run.step, args=(ch_a, 500, {ch_a: drive()}))
            stepping.start()
            got = await client.receive(
                lambda out: len(_poses(out, "a")) >= 20 and len(_poses(out, "b")) >= 20,
                timeout_s=60.0,
            )
            await asyncio.to_thread(stepping.join, 60)
        finally:
            await client.close()
        truth_a, truth_b = run.truth(0), run.truth(1)
    a, b = _poses(got, "a"), _poses(got, "b")
    assert {m.content["frame_id"] for m in a + b} == {"field"}
    assert [m.log_time_ns for m in a] == [m.log_time_ns for m in b]  # one clock, one instant
    # a turns on the spot: its orientation moves off identity; b never moves
    assert abs(a[-1].content["pose"]["orientation"].get("z", 0.0)) > 0.005
    assert all("position" not in m.content["pose"] or not m.content["pose"]["position"] for m in b)
    assert all(m.content["pose"]["orientation"].get("z", 0.0) == 0.0 for m in b)
    assert abs(truth_a["heading_rad"]) > 0.01 and truth_b["heading_rad"] == 0.0
