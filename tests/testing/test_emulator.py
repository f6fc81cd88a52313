"""The in-process emulator handle: lockstep time, ground truth, capture, control, counters,
events, wait_until, async variants, determinism and teardown."""

from __future__ import annotations

import time

import can
import pytest

from omnid.protocol import Command, FrameKind, Status
from omnid.telemetry.requests import ControlError
from omnid.testing import Emulator, EmulatorError, GroundTruth
from omnid.testing.factory import EmulatorFactory, merge_options
from tests.testing.hil_helpers import command, omnid_threads


@pytest.fixture
def emu(omnid_emulator: EmulatorFactory) -> Emulator:
    return omnid_emulator()


def drive_node(emu: Emulator, bus: can.BusABC, rpm: float, seconds: float, start: int = 0) -> int:
    """Command every node at ``rpm`` every 10 ms for ``seconds``; returns the next counter."""
    counter = start
    for _ in range(round(seconds / 0.01)):
        for node in (1, 2, 3):
            bus.send(command(node, rpm, counter % 256))
        counter += 1
        emu.advance(0.01)
    return counter


def test_advance_sends_syncs_and_returns_when_the_frames_are_on_the_bus(emu: Emulator) -> None:
    assert emu.lockstep and emu.time_s == 0.0
    with emu.capture() as cap:
        assert emu.advance(0.25) == pytest.approx(0.25)
    assert emu.time_s == pytest.approx(0.25)
    assert cap.count("sync") == 250
    assert cap.count(FrameKind.FEEDBACK) == 750  # every Sync: one feedback per node, at once
    assert cap.rate_hz("feedback", node=2) == pytest.approx(1000.0)
    assert cap.rate_hz("status", node=1, after_s=0.005, before_s=0.205) == pytest.approx(100.0)
    last = cap.frames("feedback", node=3)[-1]
    assert last.t_s == pytest.approx(0.25) and last.node == 3
    assert emu.counters()["syncs"] == 250


def test_advance_refuses_a_fraction_of_a_feedback_period(emu: Emulator) -> None:
    with pytest.raises(ValueError, match="whole number of feedback periods"):
        emu.advance(0.0015)
    assert emu.time_s == 0.0


def test_ground_truth_is_typed_and_follows_the_commands(emu: Emulator) -> None:
    with emu.open_bus() as bus:
        drive_node(emu, bus, 1000.0, 0.5)
    truth = emu.ground_truth()
    assert isinstance(truth, GroundTruth) and truth.t_s == pytest.approx(0.5)
    assert [w.state for w in truth.wheels] == ["enabled"] * 3
    motor_rpm = [w.motor_radps * 60 / (2 * 3.141592653589793) for w in truth.wheels]
    assert motor_rpm == pytest.approx([1000.0] * 3, rel=0.05)
    # all three motors forward: the robot spins counter-clockwise on the spot
    assert truth.twist.omega_radps > 1.0 and truth.pose.distance_to_m(0.0, 0.0) < 0.01


def test_capture_decodes_frames_and_finds_the_first_of_a_kind(emu: Emulator) -> None:
    with emu.open_bus() as bus, emu.capture() as cap:
        emu.advance(0.05)
        bus.send(command(2, 500.0, 0))
        emu.advance(0.03)
    sent = cap.first("command", node=2)
    assert isinstance(sent.decoded, Command) and sent.t_s == pytest.approx(0.05)
    assert sent.fields == {"node": 2, "target_motor_rpm": 500.0, "mode": 1, "counter": 0}
    enabled = cap.first("status", node=2, where=lambda f: f.state == 2)
    assert isinstance(enabled.decoded, Status) and enabled.t_s == pytest.approx(0.06)
    assert enabled.t_s > sent.t_s and enabled.last_counter == 0
    with pytest.raises(
        AssertionError, match="no status frame of node 1 matching the predicate; 8 "
    ):
        cap.first("status", node=1, where=lambda f: f.state == 2)
    with pytest.raises(AttributeError, match="no field 'speed'"):
        _ = enabled.speed


def test_control_goes_through_the_omnid_control_path(emu: Emulator) -> None:
    emu.set_pose(x_m=1.0, y_m=-0.5, heading_rad=0.25)
    emu.advance(0.01)
    pose = emu.ground_truth().pose
    assert (pose.x_m, pose.y_m, pose.heading_rad) == pytest.approx((1.0, -0.5, 0.25))
    change = emu.friction(mu_max=0.1)
    assert change["change"]["friction"]["mu_max"] == 0.1
    emu.load(extra_mass_kg=0.45)
    with pytest.raises(ControlError, match="wheel"):
        emu.fault("encoder_stuck", wheel=4)
    with pytest.raises(ControlError, match="unknown control"):
        emu.control("gravity", g=1.6)
    kinds = [(e["kind"], e.get("control")) for e in emu.events() if e["kind"].startswith("control")]
    assert kinds == [
        ("control", "pose"),
        ("control", "friction"),
        ("control", "load"),
        ("control_refused", "fault"),
        ("control_refused", "gravity"),
    ]


def test_faults_reach_the_firmware_and_the_bus(emu: Emulator) -> None:
    with emu.open_bus() as bus:
        counter = drive_node(emu, bus, 1000.0, 0.2)
        emu.fault("encoder_stuck", wheel=2)
        with emu.capture() as cap:
            counter = drive_node(emu, bus, 1000.0, 0.05, counter)
        flagged = cap.first("status", node=2, where=lambda f: f.errors & (1 << 5))
        assert flagged.t_s <= 0.21 + 1e-9
        assert not cap.frames("status", node=1, where=lambda f: f.errors & (1 << 5))
        emu.clear_fault("encoder_stuck", wheel=2)
        emu.fault("controller", wheel=3)
        drive_node(emu, bus, 1000.0, 0.02, counter)
    truth = emu.ground_truth()
    assert truth.wheels[1].errors & (1 << 5) == 0
    assert truth.wheels[2].state == "fault"


def test_frame_drop_loses_frames_and_advance_resends_lost_syncs(emu: Emulator) -> None:
    emu.fault("frame_drop", rate=0.5)
    with emu.capture() as cap:
        emu.advance(0.1)
    assert emu.time_s == pytest.approx(0.1)  # lost Syncs were sent again
    counters = emu.counters()
    assert counters["syncs"] == 100 and counters["rx_fault_dropped"] > 20
    assert 75 < cap.count("feedback") < 225  # 300 sent, each lost with probability 0.5
    emu.fault("frame_drop", active=False)
    with emu.capture() as cap:
        emu.advance(0.01)
    assert cap.count("feedback") == 30


def test_wait_until_advances_simulated_time_and_reports_the_last_truth(emu: Emulator) -> None:
    truth = emu.wait_until(lambda t: t.t_s >= 0.05, timeout_s=1.0)
    assert truth.t_s == pytest.approx(0.05)
    with pytest.raises(AssertionError, match=r"moving still false after 0.1 s .*t=0.150 s pose"):
        emu.wait_until(moving, timeout_s=0.1, step_s=0.01)
    calls: list[float] = []
    emu.wait_until(lambda t: len(calls) >= 3, 1.0, step_s=0.01, each_step=lambda: calls.append(1))
    assert emu.time_s == pytest.approx(0.18)


def moving(truth: GroundTruth) -> bool:
    return truth.twist.speed_mps > 0.1


def test_events_and_counters(emu: Emulator) -> None:
    assert [e["kind"] for e in emu.events()] == ["started"]
    emu.advance(0.1)
    events = emu.events()
    boots = [e for e in events if e["kind"] == "state" and "BOOT -> DISABLED" in e["detail"]]
    assert sorted(e["node"] for e in boots) == [1, 2, 3]
    counters = emu.counters()
    assert counters["ticks"] == 100 and counters["node.tx_feedback"] == 300
    assert counters["sim_time_s"] == pytest.approx(0.1)


def _scripted_run(factory: EmulatorFactory) -> tuple[list, GroundTruth]:
    emu = factory(sets=["friction.mu_max=0.15"])
    with emu.open_bus() as bus, emu.capture() as cap:
        counter = drive_node(emu, bus, 1500.0, 0.3)
        emu.fault("encoder_noise", wheel=1, noise_counts=3)
        drive_node(emu, bus, -800.0, 0.2, counter)
    truth = emu.ground_truth()
    emu.close()
    return [(f.t_s, f.frame) for f in cap], truth


def test_lockstep_runs_are_deterministic(omnid_emulator: EmulatorFactory) -> None:
    frames_a, truth_a = _scripted_run(omnid_emulator)
    frames_b, truth_b = _scripted_run(omnid_emulator)
    assert len(frames_a) > 1500
    assert frames_a == frames_b
    assert truth_a == truth_b and truth_a.twist.omega_radps != 0.0


def test_realtime_advance_sleeps_and_time_runs(omnid_emulator: EmulatorFactory) -> None:
    emu = omnid_emulator(lockstep=False, sets=["daemon.time_scale=0.5"])
    t0, wall0 = emu.time_s, time.monotonic()
    emu.advance(0.1)
    assert time.monotonic() - wall0 >= 0.2
    assert emu.time_s - t0 > 0.05
    target_s = emu.time_s + 0.05
    truth = emu.wait_until(lambda t: t.t_s > target_s, timeout_s=2.0)
    assert truth.t_s > target_s


async def test_async_variants(omnid_emulator: EmulatorFactory) -> None:
    emu = await omnid_emulator.start_async()
    assert await emu.advance_async(0.02) == pytest.approx(0.02)
    assert (await emu.ground_truth_async()).t_s == pytest.approx(0.02)
    await emu.control_async("friction", mu_max=0.2)
    await emu.fault_async("open_circuit", wheel=1)
    truth = await emu.wait_until_async(lambda t: t.t_s >= 0.03, timeout_s=1.0)
    assert truth.t_s == pytest.approx(0.03)
    assert (await emu.counters_async())["syncs"] == 30
    assert [e["control"] for e in await emu.events_async() if e["kind"] == "control"] == [
        "friction",
        "fault",
    ]
    await emu.close_async()
    assert emu.closed and not omnid_threads()


def test_close_is_bounded_idempotent_and_final(omnid_emulator: EmulatorFactory) -> None:
    emu = omnid_emulator()
    emu.advance(0.01)
    wall0 = time.monotonic()
    emu.close()
    emu.close()
    assert time.monotonic() - wall0 < 3.0
    assert not omnid_threads()
    assert emu.counters()["syncs"] == 10  # the final counters stay readable
    with pytest.raises(EmulatorError, match="closed"):
        emu.advance(0.01)


def test_unknown_profile_and_options_are_refused(omnid_emulator: EmulatorFactory) -> None:
    with pytest.raises(EmulatorError, match="CANopen"):
        omnid_emulator(profile="canopen")
    with pytest.raises(TypeError, match="unknown option 'presett'"):
        omnid_emulator(presett="paper")
    with pytest.raises(EmulatorError, match="needs a channel"):
        omnid_emulator(interface="socketcan")


def test_options_merge_in_order_and_sets_accumulate() -> None:
    opts = merge_options(
        {"interface": "socketcan", "channel": "vcan7"},
        {"preset": "paper", "sets": ["friction.mu_max=0.2"]},
        {"sets": "friction.mu_max=0.3", "lockstep": False, "channel": None},
    )
    assert (opts.interface, opts.channel, opts.lockstep) == ("socketcan", None, False)
    assert opts.sets == ("friction.mu_max=0.2", "friction.mu_max=0.3")
