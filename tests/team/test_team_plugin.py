"""The pytest plugin with a team: omnid_emulator(team=...) and each robot's ground truth."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import can
import pytest

from omnid.protocol import Command, load_default_protocol
from omnid.testing import EmulatorError


def _wait(predicate: Callable[[], bool], timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, "condition not met in time"
        time.sleep(0.002)


def test_team_plugin_reads_each_robots_ground_truth(omnid_emulator: Any, tmp_path: Path) -> None:
    config = tmp_path / "team.toml"
    config.write_text(
        "[team.robots.a]\nrobot.normal_forces_n = [40.0, 45.0, 50.0]\n", encoding="utf-8"
    )
    emu = omnid_emulator(team=("a", "b"), config=config)
    assert set(emu.channels) == {"a", "b"} and emu.channels["a"] != emu.channels["b"]
    proto = load_default_protocol()
    bus_b = can.Bus(interface="virtual", channel=emu.channels["b"])
    try:
        for step in range(10):  # robot b spins; the Syncs go on robot a's channel
            for node in (1, 2, 3):
                frame = proto.encode(Command(node, 1500.0, 1, step))
                bus_b.send(
                    can.Message(arbitration_id=frame.can_id, data=frame.data, is_extended_id=False)
                )
            _wait(lambda s=step: emu.counters().get("b.node.rx_command", 0) >= 3 * (s + 1))
            emu.advance(0.005)
    finally:
        bus_b.shutdown()
    a, b = emu.ground_truth(robot="a"), emu.ground_truth(robot="b")
    assert abs(b.twist.omega_radps) > 0.01 and b.wheels[0].state == "enabled"
    assert a.twist.omega_radps == 0.0 and a.wheels[0].state != "enabled"
    # per-robot config: a's wheel loads are its own (a stands still: exactly them)
    assert [w.normal_force_n for w in a.wheels] == [40.0, 45.0, 50.0]
    assert [w.normal_force_n for w in b.wheels] != [40.0, 45.0, 50.0]
    emu.set_pose(1.0, -2.0, robot="a")
    assert (emu.ground_truth(robot="a").pose.x_m, emu.ground_truth(robot="a").pose.y_m) == (
        1.0,
        -2.0,
    )
    assert emu.ground_truth(robot="b").pose.x_m != 1.0
    assert emu.ground_truth().pose.x_m == 1.0  # no robot: the first
    with pytest.raises(EmulatorError, match="no robot 'zz' in the team"):
        emu.ground_truth(robot="zz")


def test_team_plugin_single_robot_refuses_another_name(omnid_emulator: Any) -> None:
    emu = omnid_emulator()
    assert emu.ground_truth(robot="robot1").t_s == emu.ground_truth().t_s
    with pytest.raises(EmulatorError, match="runs one robot"):
        emu.ground_truth(robot="b")


def test_team_plugin_fault_load_and_friction_address_one_robot(omnid_emulator: Any) -> None:
    emu = omnid_emulator(team=("a", "b"))
    assert emu.friction(robot="b", mu_max=0.2)["change"]["friction"]["mu_max"] == 0.2
    emu.load(robot="b", normal_forces_n=[30.0, 31.0, 32.0])
    emu.fault("encoder_stuck", wheel=2, robot="b")
    emu.advance(0.002)
    a, b = emu.ground_truth(robot="a"), emu.ground_truth(robot="b")
    assert [w.errors for w in a.wheels] == [0, 0, 0]
    assert [bool(w.errors & (1 << 5)) for w in b.wheels] == [False, True, False]
    assert [w.normal_force_n for w in b.wheels] == [30.0, 31.0, 32.0]
    assert [w.normal_force_n for w in a.wheels] != [30.0, 31.0, 32.0]
    assert not [e for e in emu.events() if e["kind"] == "control"]  # a's history: none of b's
    emu.clear_fault("encoder_stuck", wheel=2, robot="b")
    emu.advance(0.002)
    assert not emu.ground_truth(robot="b").wheels[1].errors & (1 << 5)
