"""Scenarios in a lockstep daemon apply at exact simulation times; no zenoh peer changes nothing
on the CAN side."""

from __future__ import annotations

import asyncio

import can
import pytest

from omnid.physics import FrictionParams
from omnid.telemetry.scenario import parse_scenario
from tests.telemetry.telemetry_harness import Harness, running, telemetry_service

SCENARIO = """
name = "carpet then bump"
[[event]]
t_s = 0.05
control = "friction"
mu_max = 0.4

[[event]]
t_s = 0.0453
control = "fault"
kind = "encoder_noise"
wheel = 1
noise_counts = 3

[[event]]
t_s = 0.08
control = "load"
extra_mass_kg = 1.7
"""


async def test_scenario_applies_at_exact_tick_times_without_zenoh() -> None:
    scenario = parse_scenario(SCENARIO, "s.toml", FrictionParams)
    service = telemetry_service(None, scenario)
    async with running(service) as h:
        robots = h.daemon.robots
        await h.syncs(4)  # t = 0.04 s
        assert robots.params(0).friction.mu_max == 0.25
        assert float(robots.encoder_noise_counts[0, 0]) == 0.0
        await h.syncs(1)  # t = 0.05 s: the noise (t 0.0453 -> tick 0.046) and friction are in
        assert robots.params(0).friction.mu_max == 0.4
        assert float(robots.encoder_noise_counts[0, 0]) == 3.0
        await h.syncs(3)
        assert robots.params(0).robot.mass_kg == pytest.approx(18.7)
        # fixed wheel loads scale with the mass (the extra mass sits at the centre of gravity)
        assert sum(robots.params(0).robot.normal_forces_n) == pytest.approx(18.7 * 9.80, rel=1e-3)
    applied = [e for e in service.events if e["kind"] == "control"]
    assert [(e["control"], e["scheduled_t_s"]) for e in applied] == [
        ("fault", 0.0453),
        ("friction", 0.05),
        ("load", 0.08),
    ]
    assert [e["t_s"] for e in applied] == pytest.approx([0.046, 0.05, 0.08], abs=1e-9)
    assert service.counters["scenario_applied"] == 3


async def test_scenario_event_refused_at_runtime_is_counted_not_fatal() -> None:
    # wheel loads that carry no weight: refused by the robot section when applied
    scenario = parse_scenario(
        '[[event]]\nt_s = 0.01\ncontrol = "load"\nnormal_forces_n = [0, 0, 0]\n', "s.toml"
    )
    service = telemetry_service(None, scenario)
    async with running(service) as h:
        await h.syncs(2)
        assert h.daemon.robots.params(0).robot.normal_forces_n == (60.43, 50.63, 55.53)
    assert service.counters["scenario_failed"] == 1
    refused = [e for e in service.events if e["kind"] == "control_refused"]
    assert len(refused) == 1 and "robot.normal_forces_n" in refused[0]["error"]


async def _can_trace(h: Harness) -> list[tuple[int, bytes]]:
    out: list[tuple[int, bytes]] = []
    for step in range(30):
        if step % 5 == 0:
            h.command((100.0, -100.0, 0.0))
        await h.syncs(1)
    await asyncio.sleep(0.05)
    while (msg := h.host.recv(0.05)) is not None:
        out.append((msg.arbitration_id, bytes(msg.data)))
    return out


async def test_can_side_identical_with_and_without_telemetry(endpoint: str) -> None:
    async with running(None) as h:
        without = await _can_trace(h)
    async with running(telemetry_service(endpoint, state_rate_hz=1000.0)) as h:
        with_telemetry = await _can_trace(h)
    assert len(without) > 100
    assert with_telemetry == without


def test_virtual_bus_is_the_only_bus() -> None:
    # guard: the tests above must not depend on kernel CAN
    assert "virtual" in can.interfaces.VALID_INTERFACES
