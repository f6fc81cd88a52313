"""A team in a child-process emulator: ``omnid_emulator(process=True, team=...)`` end to end.

The child is ``omnid run --robot NAME=CHANNEL[@ID_OFFSET] ...`` behind socketcand (no kernel
CAN here); the emulator's Syncs go on the first robot's channel, ground truth and control
requests reach each robot by name over zenoh.
"""

from __future__ import annotations

import subprocess
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import can
import pytest

from omnid.config import ConfigError
from omnid.protocol import CanFrame
from omnid.telemetry.requests import ControlError
from omnid.testing import EmulatorError
from omnid.testing.emulator import Emulator
from omnid.testing.factory import EmulatorFactory
from tests.team.team_harness import drive, to_message

FEEDBACK_IDS = (0x181, 0x182, 0x183)  #: MC1..3_Feedback at ID offset 0
COMMAND_IDS = (0x201, 0x202, 0x203)  #: MC1..3_Command at ID offset 0


def _send(bus: can.BusABC, frames: Iterable[CanFrame]) -> None:
    for frame in frames:
        bus.send(to_message(frame))


def _drive_a(emu: Emulator, bus: can.BusABC, steps: int, offset: int = 0) -> None:
    """Robot a (IDs + ``offset``) spins at 1000 rpm: its commands, then 5 ms, ``steps`` times."""
    for step in range(steps):
        _send(bus, drive(offset, 1000.0, step))
        emu.advance(0.005)


def _drain(bus: can.BusABC, quiet_s: float = 0.3) -> list[can.Message]:
    """Every frame the bus holds, until it is quiet for ``quiet_s`` (socketcand is TCP)."""
    out = []
    while (msg := bus.recv(quiet_s)) is not None:
        out.append(msg)
    return out


def _count(frames: list[can.Message], ids: Iterable[int]) -> int:
    wanted = set(ids)
    return sum(m.arbitration_id in wanted for m in frames)


def test_child_team_on_two_channels_moves_only_the_driven_robot(
    omnid_emulator: EmulatorFactory, new_channel: Callable[[], str], tmp_path: Path
) -> None:
    ch_a, ch_b = new_channel(), new_channel()
    config = tmp_path / "team.toml"  # a per-robot physics override: b's wheel loads
    config.write_text(
        "[team.robots.b]\nrobot.normal_forces_n = [40.0, 45.0, 50.0]\n", encoding="utf-8"
    )
    emu = omnid_emulator(process=True, team=(f"a={ch_a}", f"b={ch_b}"), config=config)
    assert (emu.channel, emu.robot) == (ch_a, "a")  # the Syncs go on a's channel
    assert emu.bus_kwargs["interface"] == "socketcand"
    assert emu.channels == {"a": ch_a, "b": ch_b} and emu.channel == ch_a
    bus_a = emu.open_bus()
    with can.Bus(**{**emu.bus_kwargs, "channel": emu.channels["b"]}) as bus_b, emu.capture() as cap:
        _drive_a(emu, bus_a, 10)
        heard_b = _drain(bus_b)
    a, b = emu.ground_truth(robot="a"), emu.ground_truth(robot="b")
    assert a.t_s == b.t_s == pytest.approx(0.05)
    assert [w.state for w in a.wheels] == ["enabled"] * 3
    assert a.twist.omega_radps > 0.5 and a.pose.heading_rad > 0.01
    assert all(w.motor_radps > 10.0 for w in a.wheels)
    assert [w.state for w in b.wheels] == ["disabled"] * 3
    assert b.twist.omega_radps == 0.0 and (b.pose.x_m, b.pose.y_m, b.pose.heading_rad) == (
        0.0,
        0.0,
        0.0,
    )
    assert all(w.motor_radps == 0.0 for w in b.wheels)
    # the per-robot override is b's alone (both stand or spin in place: exactly the loads)
    assert [w.normal_force_n for w in b.wheels] == [40.0, 45.0, 50.0]
    assert [w.normal_force_n for w in a.wheels] != [40.0, 45.0, 50.0]
    counters = emu.counters()
    assert counters["syncs"] == 50
    assert counters["a.node.rx_command"] == 30 and counters.get("b.node.rx_command", 0) == 0
    # a's channel: its commands and its nodes' answers; b's channel: b's feedback, no command
    assert cap.count("command") == 30
    assert cap.first("status", node=1, where=lambda f: f.state == 2).t_s <= 0.05 + 1e-9
    assert _count(heard_b, COMMAND_IDS) == 0
    assert _count(heard_b, FEEDBACK_IDS) == counters["b.node.tx_feedback"] == 150
    with pytest.raises(EmulatorError, match="omnid/zz/state"):
        emu.ground_truth(robot="zz")


def test_child_team_on_one_channel_by_id_offset_and_control_by_name(
    omnid_emulator: EmulatorFactory, new_channel: Callable[[], str]
) -> None:
    ch = new_channel()
    emu = omnid_emulator(process=True, team=(f"a={ch}", f"b={ch}@0x20"))
    bus = emu.open_bus()
    listener = emu.open_bus()
    _drive_a(emu, bus, 10)
    heard = _drain(listener)
    a, b = emu.ground_truth(robot="a"), emu.ground_truth(robot="b")
    assert [w.state for w in a.wheels] == ["enabled"] * 3 and a.twist.omega_radps > 0.5
    assert [w.state for w in b.wheels] == ["disabled"] * 3 and b.twist.omega_radps == 0.0
    # one bus, two robots: a answers at 0x181.., b (IDs + 0x20) at 0x1a1..; a's commands
    # (0x201..) are a's only, b's command IDs (0x221..) never appear
    assert _count(heard, FEEDBACK_IDS) == 150
    assert _count(heard, [i + 0x20 for i in FEEDBACK_IDS]) == 150
    assert _count(heard, COMMAND_IDS) == 30
    assert _count(heard, [i + 0x20 for i in COMMAND_IDS]) == 0
    counters = emu.counters()
    assert counters["a.node.rx_command"] == 30 and counters.get("b.node.rx_command", 0) == 0

    # faults by robot name: a's wheel 3 encoder sticks, b's wheel 1
    emu.control("fault", robot="a", kind="encoder_stuck", wheel=3)
    emu.control("fault", robot="b", kind="encoder_stuck", wheel=1)
    with pytest.raises(ControlError, match="wheel"):
        emu.control("fault", robot="b", kind="encoder_stuck", wheel=7)
    before = emu.ground_truth(robot="a")
    _send(bus, drive(0, 1000.0, 10))
    emu.advance(0.01)
    a, b = emu.ground_truth(robot="a"), emu.ground_truth(robot="b")
    assert ["encoder_fault" in w.flags for w in a.wheels] == [False, False, True]
    assert ["encoder_fault" in w.flags for w in b.wheels] == [True, False, False]
    assert a.wheels[0].encoder_count != before.wheels[0].encoder_count  # a's wheel 1 counts
    assert a.wheels[2].encoder_count == before.wheels[2].encoder_count  # a's wheel 3 stuck
    # a pose put on b moves b only (the child's ground truth is the record of the last tick:
    # a control shows after the next one)
    emu.set_pose(1.5, -0.5, 0.25, robot="b")
    emu.advance(0.001)
    a_pose, b_pose = emu.ground_truth(robot="a").pose, emu.ground_truth(robot="b").pose
    assert (b_pose.x_m, b_pose.y_m, b_pose.heading_rad) == (1.5, -0.5, 0.25)
    assert a_pose.distance_to_m(0.0, 0.0) < 0.01  # a still spins near the origin
    # a's event history holds its own control only (not b's fault, nor b's refused one)
    controls = [e for e in emu.events() if e["kind"].startswith("control")]
    assert [(e["kind"], e.get("control")) for e in controls] == [("control", "fault")]


def test_child_team_whose_first_robot_has_an_id_offset_advances(
    omnid_emulator: EmulatorFactory, new_channel: Callable[[], str]
) -> None:
    ch_a, ch_b = new_channel(), new_channel()
    emu = omnid_emulator(process=True, team=(f"a={ch_a}@0x20", f"b={ch_b}"), wait_timeout_s=1.0)
    _drive_a(emu, emu.open_bus(), 2, offset=0x20)
    assert emu.ground_truth(robot="a").wheels[0].state == "enabled"


@pytest.mark.parametrize("team", [("a", "b"), ("a=x", "b")])
def test_child_team_of_bare_names_is_refused_before_any_child_starts(
    omnid_emulator: EmulatorFactory, monkeypatch: pytest.MonkeyPatch, team: tuple[str, ...]
) -> None:
    def no_child(*args: Any, **kwargs: Any) -> None:
        raise AssertionError(f"a child was started: {args}")

    monkeypatch.setattr(subprocess, "Popen", no_child)
    with pytest.raises(EmulatorError, match=r"team robot '[ab]': .*NAME=CHANNEL\[@ID_OFFSET\]"):
        omnid_emulator(process=True, team=team)
    assert omnid_emulator.started == []


@pytest.mark.parametrize(
    ("team", "message"),
    [
        (("A=ch1", "b=ch2"), r'robot name "A": lower-case letters'),
        (("a=ch1", "b=ch1@-1"), r"b=ch1@-1.*an integer >= 0"),
    ],
)
def test_child_team_bad_items_are_config_errors_before_any_child_starts(
    omnid_emulator: EmulatorFactory,
    monkeypatch: pytest.MonkeyPatch,
    team: tuple[str, ...],
    message: str,
) -> None:
    def no_child(*args: Any, **kwargs: Any) -> None:
        raise AssertionError(f"a child was started: {args}")

    monkeypatch.setattr(subprocess, "Popen", no_child)
    with pytest.raises(ConfigError, match=message):
        omnid_emulator(process=True, team=team)
    assert omnid_emulator.started == []


def test_child_team_colliding_ids_are_refused_with_the_childs_reason(
    omnid_emulator: EmulatorFactory,
) -> None:
    message = r"robot b and robot a on channel ch1 both use frame ID\(s\) 0x080"
    with pytest.raises(EmulatorError, match=rf"(?s)did not start:.*{message}"):
        omnid_emulator(process=True, team=("a=ch1", "b=ch1"))
