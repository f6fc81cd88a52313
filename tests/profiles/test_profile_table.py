"""A third profile is one module plus one row of the table, and runs wherever a robot runs:
in the daemon, in a team and in the test plugin. An auxiliary node group rides beside a drive."""

from __future__ import annotations

import itertools
import os
import struct
from collections.abc import Callable
from pathlib import Path
from typing import Any

import can
import pytest

from omnid.config import ConfigError, load_config
from omnid.daemon.composition import RobotSetup, check_channels
from omnid.daemon.from_config import robot_setups, setup_from_config
from tests.daemon.daemon_harness import RunningDaemon, collect, collect_until_quiet, sync
from tests.profiles.beacon import Beacon
from tests.profiles.silent import HEARTBEAT_BASE

_ids = itertools.count()


@pytest.fixture
def channel() -> str:
    return f"profiles-{os.getpid()}-{next(_ids)}"


@pytest.fixture
def host(channel: str) -> Any:
    bus = can.Bus(interface="virtual", channel=channel)
    yield bus
    bus.shutdown()


def _config(channel: str, *sets: str, files: list[Path] | None = None) -> Any:
    base = ['bus.interface="virtual"', f'bus.channel="{channel}"', "daemon.lockstep=true"]
    return load_config(preset=None, files=files or [], env={}, sets=[*base, *sets])


def _ids_of(msgs: list[can.Message]) -> list[int]:
    return [m.arbitration_id for m in msgs]


def test_an_unregistered_profile_is_refused_naming_the_table() -> None:
    with pytest.raises(ConfigError, match=r"protocol.profile.*'dbc', 'cia402'"):
        load_config(preset=None, files=[], env={}, sets=['protocol.profile="silent"'])


def test_a_registered_profile_is_a_valid_choice_and_runs_in_the_daemon(
    silent_profile: str, channel: str, host: can.BusABC
) -> None:
    config = _config(channel, f'protocol.profile="{silent_profile}"')
    with RunningDaemon(setup_from_config(config)) as d:
        boot = collect_until_quiet(host, 0.2)
        assert _ids_of(boot) == [HEARTBEAT_BASE + n for n in (1, 2, 3)]
        assert [bytes(m.data) for m in boot] == [b"\x01"] * 3  # DISABLED
        host.send(can.Message(arbitration_id=0x201, data=bytes(8), is_extended_id=False))
        for _ in range(5):  # each Sync: one heartbeat period (0.1 s): three heartbeats
            host.send(sync())
        out = collect_until_quiet(host, 0.3)
        assert d.daemon is not None
        start = d.daemon.start_line()
        counters = d.stop()
    assert _ids_of(out) == [HEARTBEAT_BASE + n for n in (1, 2, 3)] * 5
    assert counters["syncs"] == 5 and counters["ticks"] == 500
    assert counters["node.rx_ignored"] == 6  # the command and the five Syncs
    assert "silent nodes 0x721,0x722,0x723" in start


def test_a_team_of_silent_robots_shares_a_channel_by_offset(
    silent_profile: str, channel: str, host: can.BusABC, tmp_path: Path
) -> None:
    team = tmp_path / "team.toml"
    team.write_text(
        f'[team.robots.a]\nchannel = "{channel}"\n'
        f'[team.robots.b]\nchannel = "{channel}"\nid_offset = 0x10\n',
        encoding="utf-8",
    )
    config = _config(channel, f'protocol.profile="{silent_profile}"', files=[team])
    setup = setup_from_config(config)
    assert [r.name for r in setup.robots] == ["a", "b"]
    with RunningDaemon(setup) as d:
        boot = collect_until_quiet(host, 0.2)
        host.send(sync())
        out = collect_until_quiet(host, 0.3)
        counters = d.stop()
    a = [HEARTBEAT_BASE + n for n in (1, 2, 3)]
    b = [HEARTBEAT_BASE + 0x10 + n for n in (1, 2, 3)]
    assert sorted(_ids_of(boot)) == sorted(a + b)
    assert _ids_of(out) == a + b  # each robot's feedback leads; a's first
    assert counters["a.node.rx_ignored"] == 1 and counters["b.node.rx_ignored"] == 1

    same = tmp_path / "same.toml"
    same.write_text(
        f'[team.robots.a]\nchannel = "{channel}"\n[team.robots.b]\nchannel = "{channel}"\n',
        encoding="utf-8",
    )
    with pytest.raises(ConfigError, match="0x721"):
        robot_setups(_config(channel, f'protocol.profile="{silent_profile}"', files=[same]))


def test_the_plugin_runs_a_registered_profile(
    silent_profile: str, omnid_emulator: Callable[..., Any]
) -> None:
    emu = omnid_emulator(profile=silent_profile)
    assert emu.feedback_period_s == pytest.approx(0.1)  # a Sync: one heartbeat period
    with emu.open_bus() as bus:
        emu.advance(0.3)
        ids = _ids_of(collect(bus, 0.2))
    assert ids.count(HEARTBEAT_BASE + 1) == 3
    assert emu.time_s == pytest.approx(0.3)
    truth = emu.ground_truth()
    assert truth.pose.x_m == 0.0 and [w.state for w in truth.wheels] == ["disabled"] * 3


def test_an_auxiliary_group_owns_its_ids_beside_the_drive(channel: str, host: can.BusABC) -> None:
    (robot,) = robot_setups(_config(channel))
    beacon = RobotSetup(
        robot.name, robot.channel, robot.robot, robot.firmware, robot.drive, (Beacon(),)
    )
    setup = setup_from_config(_config(channel), robots=(beacon,))
    with RunningDaemon(setup) as d:
        collect_until_quiet(host, 0.2)
        host.send(can.Message(arbitration_id=0x7A0, data=b"\x01\x02\x03", is_extended_id=False))
        answer = collect_until_quiet(host, 0.2)
        host.send(can.Message(arbitration_id=0x555, data=b"", is_extended_id=False))  # no owner
        for _ in range(10):  # 10 ms of simulated time: the beacon's period
            host.send(sync())
        ticks = collect_until_quiet(host, 0.3)
        counters = d.stop()
    assert [(m.arbitration_id, bytes(m.data)) for m in answer] == [(0x7A1, b"\x03\x02\x01")]
    beacons = [m for m in ticks if m.arbitration_id == 0x7A1]
    assert [struct.unpack("<I", m.data)[0] for m in beacons] == [1]
    feedback = [i for i, m in enumerate(ticks) if m.arbitration_id == 0x181]
    assert len(feedback) == 10 and ticks.index(beacons[0]) > feedback[-1]  # drive's first
    assert counters["beacon.rx_request"] == 1
    # an ID no group owns reaches every group; the DBC drive owns its Sync; 0x7A0 is the beacon's
    assert counters["beacon.rx_foreign"] == 1
    assert counters["node.foreign"] == 1 and counters["node.rx_sync"] == 10


def test_auxiliary_ids_count_in_the_channel_check() -> None:
    (robot,) = robot_setups(load_config(preset=None, files=[], env={}, sets=[]))
    a = RobotSetup("a", "ch", robot.robot, robot.firmware, robot.drive, (Beacon(offset=0x40),))
    b = RobotSetup("b", "ch", robot.robot, robot.firmware, robot.drive, (Beacon(offset=0x40),))
    with pytest.raises(ValueError, match="robot b and robot a on channel ch both use"):
        check_channels([a, b])
