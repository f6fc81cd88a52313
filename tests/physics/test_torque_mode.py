"""Torque mode (``MODE_TORQUE``): the ideal current loop against the motor's laws and limits."""

from __future__ import annotations

import numpy as np
import pytest

from omnid.physics import MODE_FREE, MODE_TORQUE, RobotParams, Robots
from tests.physics.physics_rig import record

#: three motors of one type, a few percent apart
KT = (0.0302, 0.0290, 0.0315)


def _lifted(wheel: int) -> RobotParams:
    """The paper robot with wheel ``wheel`` in the air and per-wheel torque constants."""
    loads = [55.0, 55.0, 55.0]
    loads[wheel] = 0.0
    return RobotParams().replace(
        **{"robot.normal_forces_n": tuple(loads), "motor.torque_constant_nm_per_a": KT}
    )


@pytest.mark.parametrize("wheel", [0, 2])
def test_a_lifted_wheel_accelerates_at_kt_i_minus_friction_over_j(wheel: int) -> None:
    p = _lifted(wheel)
    r = Robots(p)
    r.mode[0, wheel] = MODE_TORQUE
    r.target_current_a[0, wheel] = 2.0
    tr = record(r, 0.2)
    w = tr.motor_radps[:, wheel]
    assert np.all(tr.current_a[:, wheel] == 2.0)  # the loop holds the target exactly
    g = p.drivetrain.total_ratio
    jm = p.motor_side_inertia_kg_m2
    coulomb = p.drivetrain.bearing_friction_nm / g  # |w| above the smoothing speed
    viscous = p.drivetrain.viscous_friction_nm_s_per_rad / g**2
    mid = 0.5 * (w[1:] + w[:-1])
    law = (KT[wheel] * 2.0 - coulomb - viscous * mid) / jm
    alpha = np.diff(w) / r.period_s
    # above 100 rad/s: the Coulomb term's secant, frozen over a substep, is off by < 0.1 %
    fast = mid > 100.0
    assert fast.sum() > 100
    assert np.allclose(alpha[fast], law[fast], rtol=2e-3)
    # and nothing else moved: the other wheels are free, no traction on the lifted one
    assert np.all(tr.force_n[:, wheel] == 0.0)
    assert np.max(np.abs(tr.vx_mps)) < 1e-9


def test_at_speed_the_back_emf_limits_the_current_and_u_stays_within_the_supply() -> None:
    p = _lifted(0)
    r = Robots(p)
    r.mode[0, 0] = MODE_TORQUE
    r.target_current_a[0, 0] = 5.0
    tr = record(r, 1.0)
    supply = p.motor.supply_voltage_v
    u, i, w = tr.voltage_v[:, 0], tr.current_a[:, 0], tr.motor_radps[:, 0]
    assert np.max(np.abs(u)) <= supply
    held = np.abs(u) < supply
    assert np.all(i[held] == 5.0)
    # once the voltage saturates the winding takes what is left after the back-EMF
    ku, res = p.motor.back_emf_v_s_per_rad, p.motor.resistance_ohm
    assert held[0] and not held[-1]
    assert i[-1] < 1.0  # near the no-load speed almost no current is left
    assert abs(w[-1] - (supply - res * i[-1]) / ku) < 0.01 * w[-1]


def test_the_current_limit_clamps_the_target_and_is_reported() -> None:
    r = Robots(RobotParams())
    r.mode[0] = MODE_TORQUE
    r.current_limit_a[0] = (4.0, 6.0, 8.0)
    r.target_current_a[0] = (50.0, -50.0, 3.0)
    r.tick(1)
    assert r.current_a[0].tolist() == [4.0, -6.0, 3.0]
    assert r.current_limited[0].tolist() == [True, True, False]


def test_random_torque_commands_never_pass_the_supply_or_the_current_limit() -> None:
    rng = np.random.default_rng(7)
    p = RobotParams()
    r = Robots([p] * 8)
    r.mode[:] = MODE_TORQUE
    r.current_limit_a[:] = rng.uniform(1.0, 20.0, (8, 3))
    supply, ku = p.motor.supply_voltage_v, p.motor.back_emf_v_s_per_rad
    for _ in range(150):
        r.target_current_a[:] = rng.uniform(-30.0, 30.0, (8, 3))
        r.tick(4)
        assert np.all(np.abs(r.voltage_v) <= supply)
        # |I| <= limit wherever the back-EMF alone does not exceed the supply
        below = np.abs(ku * r.motor_radps) < 0.95 * supply
        assert np.all(np.abs(r.current_a[below]) <= r.current_limit_a[below])


def test_a_torque_beyond_traction_slips_and_the_traction_saturates_at_mu_n() -> None:
    p = RobotParams()
    n0 = p.robot.normal_forces_n[0]
    cap = p.friction.mu_max * n0
    rho = p.wheels.radius_m / p.drivetrain.total_ratio
    carried = rho * cap / p.drivetrain.efficiency / p.motor.torque_constant_nm_per_a  # A
    r = Robots(p)
    r.mode[0] = (MODE_TORQUE, MODE_FREE, MODE_FREE)
    r.current_limit_a[0, 0] = 30.0
    r.target_current_a[0, 0] = 2.5 * carried
    tr = record(r, 0.08)  # before the back-EMF reaches the supply (~0.09 s)
    assert np.all(np.abs(tr.voltage_v[:, 0]) < p.motor.supply_voltage_v)
    slip, force = tr.slip_mps[:, 0], tr.force_n[:, 0]
    assert np.max(np.abs(force)) <= cap * (1 + 1e-12)
    late = slice(20, None)
    assert np.all(np.diff(slip[late]) > 0.0)  # the slip keeps growing
    assert slip[-1] > 20 * p.friction.slip_velocity_mps
    assert np.allclose(force[late], cap)  # traction sits at mu N
    # the wheel spins up with what traction does not take
    jm = p.motor_side_inertia_kg_m2
    t_excess = p.motor.torque_constant_nm_per_a * 2.5 * carried * (1 - 1 / 2.5)
    alpha = np.diff(tr.motor_radps[late, 0]) / r.period_s
    assert np.allclose(alpha, t_excess / jm, rtol=0.05)


def test_a_torque_within_traction_does_not_slip() -> None:
    p = RobotParams()
    r = Robots(p)
    r.mode[0] = (MODE_TORQUE, MODE_FREE, MODE_FREE)
    r.target_current_a[0, 0] = 2.0
    tr = record(r, 0.3)
    assert np.max(np.abs(tr.slip_mps[:, 0])) < p.friction.slip_velocity_mps
    assert np.max(np.abs(tr.force_n[:, 0])) < p.friction.mu_max * p.robot.normal_forces_n[0]


def _kinetic_energy(p: RobotParams, r: Robots) -> float:
    return float(
        0.5 * p.robot.mass_kg * (r.vx_mps[0] ** 2 + r.vy_mps[0] ** 2)
        + 0.5 * p.robot.inertia_kg_m2 * r.omega_radps[0] ** 2
        + 0.5 * p.motor_side_inertia_kg_m2 * np.sum(r.motor_radps[0] ** 2)
    )


@pytest.mark.parametrize("opened", [False, True])
def test_an_unpowered_torque_mode_wheel_never_gains_energy(opened: bool) -> None:
    """Zero current target (or an open winding): the robot coasts down, as free-wheeling."""
    p = RobotParams()
    r = Robots(p)
    r.vx_mps, r.vy_mps, r.omega_radps = 1.5, -0.7, 2.0
    r.motor_radps[0] = [300.0, -100.0, 50.0]
    r.mode[:] = MODE_TORQUE
    r.target_current_a[:] = 0.0 if not opened else 5.0
    r.open_circuit[:] = opened
    ke = [_kinetic_energy(p, r)]
    for _ in range(1000):
        r.tick()
        ke.append(_kinetic_energy(p, r))
        assert np.all(r.current_a[0] == 0.0)
    assert np.all(np.diff(ke) <= 1e-12 * np.array(ke[:-1]))
    assert ke[-1] < 0.99 * ke[0]


def test_a_non_finite_current_target_is_rejected_and_gives_no_current() -> None:
    r = Robots(RobotParams())
    r.mode[0] = MODE_TORQUE
    r.target_current_a[0] = (np.nan, np.inf, 1.0)
    r.tick(10)
    assert r.current_a[0].tolist() == [0.0, 0.0, 1.0]
    assert int(r.rejected_inputs[0]) == 20


def test_torque_mode_agrees_with_the_solve_ivp_reference() -> None:
    from omnid.physics.reference import run_reference

    p = RobotParams()
    ref, run = Robots(p), Robots(p)
    for r in (ref, run):
        r.mode[:] = MODE_TORQUE
        r.target_current_a[0] = (3.0, -1.0, 6.0)
    y = run_reference(ref, 200)
    tr = record(run, 0.2)
    assert np.allclose(tr.motor_radps, y[:, 6:9], atol=0.005 * np.max(np.abs(y[:, 6:9])))
    assert np.allclose(tr.vx_mps, y[:, 3], atol=0.005 * max(np.max(np.abs(y[:, 3])), 1e-3))
    assert np.allclose(tr.omega_radps, y[:, 5], atol=0.005 * np.max(np.abs(y[:, 5])))
