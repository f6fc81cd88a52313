"""The controller firmware: voltage and current limits, encoder quantisation, faults, heat."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnid.physics import MODE_SPEED, RobotParams, Robots
from tests.physics.physics_rig import Trace, drive, record


def test_voltage_never_exceeds_supply_and_current_limit_holds(paper_trace: Trace) -> None:
    aggressive = RobotParams().replace(**{"controller.kp": 5.0, "controller.ki": 500.0})
    hard = drive(aggressive, (3.0, -1.0, 2.0), 1.0)
    for tr, p in ((paper_trace, RobotParams()), (hard, aggressive)):
        assert np.max(np.abs(tr.voltage_v)) <= p.motor.supply_voltage_v
        assert np.max(np.abs(tr.current_a)) <= p.controller.current_limit_a * (1 + 1e-12)
        assert np.max(np.abs(tr.current_a)) > 0.99 * p.controller.current_limit_a  # it binds


def test_encoder_counts_are_the_quantised_motor_angle(paper_trace: Trace) -> None:
    cpr = 2000
    expected = np.floor(paper_trace.motor_angle_rad * cpr / (2 * math.pi))
    assert np.array_equal(paper_trace.encoder_count, expected)
    # the firmware's speed is a whole number of counts per period
    counts = paper_trace.measured_motor_radps * cpr * 1e-3 / (2 * math.pi)
    assert np.allclose(counts, np.round(counts), atol=1e-6)
    # measured in period k: counts at the end of period k-1 minus those at the end of k-2
    assert np.array_equal(np.diff(paper_trace.encoder_count[:-1], axis=0), np.round(counts[2:]))


def test_open_circuit_carries_no_current() -> None:
    r = Robots(RobotParams())
    r.mode[:] = MODE_SPEED
    r.target_motor_radps[0] = [100.0, 100.0, 100.0]
    r.open_circuit[0, 1] = True
    tr = record(r, 0.3)
    assert np.all(tr.current_a[:, 1] == 0.0)
    assert np.max(np.abs(tr.current_a[:, 0])) > 1.0


def test_stuck_encoder_freezes_counts_and_winds_up_to_the_current_limit() -> None:
    r = Robots(RobotParams())
    r.mode[:] = MODE_SPEED
    r.target_motor_radps[0] = [50.0, 0.0, 0.0]
    r.encoder_stuck[0, 0] = True
    tr = record(r, 1.0)
    assert np.all(tr.encoder_count[:, 0] == 0) and np.all(tr.measured_motor_radps[:, 0] == 0)
    assert tr.motor_radps[-1, 0] > 200.0  # runs away: the firmware never sees it move
    assert np.max(np.abs(tr.current_a[:, 0])) <= 10.0 + 1e-9


def _noisy(seed: int) -> np.ndarray:
    r = Robots(RobotParams().replace(**{"simulation.seed": seed}))
    r.encoder_noise_counts[0] = [2.0, 0.0, 2.0]
    return record(r, 0.5).measured_motor_radps


def test_encoder_noise_is_seeded_and_has_the_given_spread() -> None:
    a, b, c = _noisy(1), _noisy(1), _noisy(2)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.all(a[:, 1] == 0.0)  # no noise, robot at rest
    # speed noise = difference of two readings: std sqrt(2) * 2 counts
    std_counts = np.std(a[:, 0]) * 2000 * 1e-3 / (2 * math.pi)
    assert abs(std_counts - 2.0 * math.sqrt(2.0)) < 0.3


def test_winding_temperature_follows_the_i2r_energy_balance() -> None:
    p = RobotParams().replace(**{"motor.resistance_tempco_per_k": 0.0})
    tr = drive(p, (2.0, 0.0, 0.0), 2.0)
    heat_j = np.sum(tr.current_a**2 * p.motor.resistance_ohm, axis=0) * 1e-3
    rise = tr.temperature_c[-1] - p.thermal.ambient_c
    assert np.all(rise > 0.0)
    # over 2 s (tau = 40 s) cooling is small: the rise is the heat over the capacity
    np.testing.assert_allclose(rise, heat_j / p.thermal.capacity_j_per_k, rtol=0.05)


@pytest.mark.parametrize("reference_c", [25.0, 20.0])
def test_stall_current_uses_the_resistance_at_the_reference_temperature(
    reference_c: float,
) -> None:
    # one substep per period: the current reported is the one at rest, I = U / R(T)
    p = RobotParams().replace(
        **{"motor.reference_temperature_c": reference_c, "simulation.substeps": 1}
    )
    r = Robots(p)
    winding_c = 100.0
    r.temperature_c[:] = winding_c
    r.target_motor_radps[:] = 40.0  # kp * 40 rad/s = 2 V, below the current limit
    r.mode[:] = MODE_SPEED
    r.tick(1)
    m = p.motor
    r_winding = m.resistance_ohm * (1.0 + m.resistance_tempco_per_k * (winding_c - reference_c))
    np.testing.assert_allclose(r.voltage_v, 2.0, rtol=1e-12)
    np.testing.assert_allclose(r.current_a, 2.0 / r_winding, rtol=1e-12)
