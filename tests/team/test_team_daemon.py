"""A team in one daemon: one batch, a bank per robot, a transport per channel (lockstep)."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import pytest

from omnid.config import ConfigError
from omnid.daemon.runner import setup_from_config
from omnid.physics.robots import runs_parallel
from omnid.protocol import CanFrame
from tests.team.team_harness import TeamRun, cia402_pair_config, drive, team_config


def _team_toml(channels: dict[str, str], extra: dict[str, str] | None = None) -> str:
    lines = []
    for name, channel in channels.items():
        lines += [
            f"[team.robots.{name}]",
            f'channel = "{channel}"',
            *(extra or {}).get(name, "").splitlines(),
        ]
    return "\n".join(lines) + "\n"


def test_team_two_robots_command_to_a_never_moves_b(
    tmp_path: Path, new_channel: Callable[[], str]
) -> None:
    ch_a, ch_b = new_channel(), new_channel()
    config = team_config(tmp_path, _team_toml({"a": ch_a, "b": ch_b}))
    with TeamRun(config) as run:
        run.step(ch_a, 50, {ch_a: drive()})
        a, b = run.truth(0), run.truth(1)
        counters = run.call(run.daemon.snapshot)  # type: ignore[union-attr]
        fb_a = {m.arbitration_id for m in run.received(ch_a)}
        fb_b = {m.arbitration_id for m in run.received(ch_b)}
    assert min(abs(v) for v in a["motor_radps"]) > 50.0  # 1000 rpm = 105 rad/s, spinning up
    assert abs(a["heading_rad"]) > 0.01
    assert b["motor_radps"] == [0.0, 0.0, 0.0]
    assert (b["x_m"], b["y_m"], b["heading_rad"]) == (0.0, 0.0, 0.0)
    # every robot answers on its own channel: feedback 0x181..0x183 on both
    assert {0x181, 0x182, 0x183} <= fb_a and {0x181, 0x182, 0x183} <= fb_b
    assert counters["a.node.rx_command"] == 150 and counters.get("b.node.rx_command", 0) == 0


def test_team_five_robots_each_on_its_channel(
    tmp_path: Path, new_channel: Callable[[], str]
) -> None:
    names = ["r1", "r2", "r3", "r4", "r5"]
    channels = {n: new_channel() for n in names}
    config = team_config(tmp_path, _team_toml(channels))
    with TeamRun(config) as run:
        # drive r3 only; the Sync on r1's channel advances the whole batch
        run.step(channels["r1"], 100, {channels["r3"]: drive(rpm=-800.0)})
        truths = [run.truth(i) for i in range(5)]
        heard = {n: {m.arbitration_id for m in run.received(ch)} for n, ch in channels.items()}
        start = run.call(run.daemon.start_line)  # type: ignore[union-attr]
    assert truths[2]["heading_rad"] < -0.01  # negative set speed: turns the other way
    for i in (0, 1, 3, 4):
        assert truths[i]["motor_radps"] == [0.0, 0.0, 0.0]
        assert truths[i]["heading_rad"] == 0.0
    for n in names:
        assert {0x181, 0x281, 0x701} <= heard[n], n  # feedback, status, heartbeat per channel
    assert start.startswith(f"omnid run: team of 5 robot(s): r1 on virtual:{channels['r1']}: ")


def test_team_per_robot_mass_shows_in_ground_truth(
    tmp_path: Path, new_channel: Callable[[], str]
) -> None:
    ch = {"light": new_channel(), "heavy": new_channel()}
    toml = _team_toml(ch, {"heavy": "robot.mass_kg = 12.0\nfriction.mu_max = 0.9"})
    assert "mu_max = 0.9" in toml
    config = team_config(tmp_path, toml)
    with TeamRun(config) as run:
        commands = {ch["light"]: drive(rpm=1500.0), ch["heavy"]: drive(rpm=1500.0)}
        run.step(ch["light"], 100, commands)
        light, heavy = run.truth(0), run.truth(1)
        params = run.call(lambda: run.daemon.robots.params(1))  # type: ignore[union-attr]
    assert heavy["mass_kg"] == 12.0 and light["mass_kg"] != 12.0
    assert params.friction.mu_max == 0.9
    # the same commands, another robot: the two trajectories part
    assert light["omega_radps"] > 0.0 and heavy["omega_radps"] > 0.0
    assert abs(heavy["omega_radps"] - light["omega_radps"]) > 0.01 * light["omega_radps"]


def test_team_two_robots_on_one_channel_with_id_offsets(
    tmp_path: Path, new_channel: Callable[[], str]
) -> None:
    bus = new_channel()
    toml = (
        f'[team.robots.a]\nchannel = "{bus}"\n'
        f'[team.robots.b]\nchannel = "{bus}"\nid_offset = 0x20\n'
    )
    config = team_config(tmp_path, toml)
    with TeamRun(config) as run:
        run.step(bus, 40, {bus: drive(offset=0x20)})
        a, b = run.truth(0), run.truth(1)
        heard = {m.arbitration_id for m in run.received(bus)}
        counters = run.call(run.daemon.snapshot)  # type: ignore[union-attr]
    assert a["motor_radps"] == [0.0, 0.0, 0.0] and a["heading_rad"] == 0.0
    assert abs(b["heading_rad"]) > 0.02
    assert {0x181, 0x182, 0x183, 0x1A1, 0x1A2, 0x1A3} <= heard  # both robots' feedback
    # b's commands went to b's bank only: a neither took nor rejected them
    assert counters["b.node.rx_command"] == 120
    assert counters.get("a.node.rx_command", 0) == 0
    assert counters.get("a.node.rejected_unknown_id", 0) == 0


def test_team_ids_colliding_on_one_channel_are_a_config_error(
    tmp_path: Path, new_channel: Callable[[], str]
) -> None:
    bus = new_channel()
    toml = f'[team.robots.a]\nchannel = "{bus}"\n[team.robots.b]\nchannel = "{bus}"\n'
    with pytest.raises(ConfigError, match=r"robot b and robot a on channel .* 0x"):
        setup_from_config(team_config(tmp_path, toml))


def test_team_cia402_robots_share_a_channel_by_node_ids(
    tmp_path: Path, new_channel: Callable[[], str]
) -> None:
    bus = new_channel()
    config = cia402_pair_config(tmp_path, bus)
    with TeamRun(config) as run:
        boot = [m for m in run.received(bus) if 0x701 <= m.arbitration_id <= 0x77F]
        # CiA 301 SDO expedited upload of 0x1000:00 (device type) from node 5: robot b's
        run.send(bus, CanFrame(0x605, bytes([0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0])))
        deadline = time.monotonic() + 5
        answers: list[Any] = []
        while not answers and time.monotonic() < deadline:
            answers = [m for m in run.received(bus) if 0x580 <= m.arbitration_id <= 0x5FF]
            time.sleep(0.01)
    # CiA 301 boot-up: one heartbeat 0x00 from each of the six nodes
    assert sorted(m.arbitration_id for m in boot) == [0x701, 0x702, 0x703, 0x704, 0x705, 0x706]
    assert all(bytes(m.data) == b"\x00" for m in boot)
    # one answer, from node 5 only: 0x43 (4 bytes), index 0x1000, sub 0, CiA 402 device type
    assert [m.arbitration_id for m in answers] == [0x585]
    assert bytes(answers[0].data[:4]) == bytes([0x43, 0x00, 0x10, 0x00])
    assert int.from_bytes(answers[0].data[4:6], "little") == 402
    same = f'[team.robots.a]\nchannel = "{bus}"\n[team.robots.b]\nchannel = "{bus}"\n'
    with pytest.raises(ConfigError, match="cia402.node_ids"):
        setup_from_config(team_config(tmp_path, same, ['protocol.profile="cia402"']))


def test_team_of_none_is_the_single_robot(tmp_path: Path, new_channel: Callable[[], str]) -> None:
    ch = new_channel()
    setup = setup_from_config(team_config(tmp_path, "", [f'bus.channel="{ch}"']))
    (only,) = setup.robots
    assert only.name is None and only.channel == ch and not setup.named


def test_team_realtime_ticks_every_robot_on_its_channel(
    tmp_path: Path, new_channel: Callable[[], str]
) -> None:
    ch_a, ch_b = new_channel(), new_channel()
    toml = _team_toml({"a": ch_a, "b": ch_b})
    config = team_config(tmp_path, toml, ["daemon.time_scale=0.5"], lockstep=False)
    with TeamRun(config) as run:
        for k in range(20):  # command a (the command timeout is 100 ms simulated)
            for frame in drive(counter=k):
                run.send(ch_a, frame)
            time.sleep(0.02)
        counters = run.call(run.daemon.snapshot)  # type: ignore[union-attr]
        a, b = run.truth(0), run.truth(1)
        heard = {ch: [m.arbitration_id for m in run.received(ch)] for ch in (ch_a, ch_b)}
    assert abs(a["omega_radps"]) > 0.0 and b["omega_radps"] == 0.0
    for ch in (ch_a, ch_b):  # feedback every 1 ms simulated, on both channels
        assert heard[ch].count(0x181) > 50, ch
    assert counters["a.node.tx_feedback"] > 150 and counters["b.node.tx_feedback"] > 150
    assert counters["jitter_p99_us"] == max(
        counters["a.jitter_p99_us"], counters["b.jitter_p99_us"]
    )


class _KernelProbe:
    """A service noting, on the control loop, whether a catch-up tick would take threads."""

    name = "kernel-probe"

    def __init__(self) -> None:
        self.seen: set[tuple[int, bool]] = set()
        self.robots: Any = None

    async def start(self, ctx: Any) -> None:
        self.robots = ctx.robots

    def after_tick(self, t_s: float) -> None:
        n = self.robots.n
        self.seen.add((numba.get_num_threads(), runs_parallel(n, 6)))

    async def close(self) -> None:
        pass


def test_team_ticks_serially_on_the_control_loop(
    tmp_path: Path, new_channel: Callable[[], str]
) -> None:
    channels = {f"r{i}": new_channel() for i in range(1, 9)}
    config = team_config(tmp_path, _team_toml(channels))
    probe = _KernelProbe()
    with TeamRun(config, [probe]) as run:
        run.step(channels["r1"], 3)
    # eight robots, a 6-tick catch-up: 48 robot-periods would take numba's threads elsewhere
    assert runs_parallel(8, 6) == (numba.get_num_threads() > 1)
    assert probe.seen == {(1, False)}
