"""Symmetry, energy, kinematics and convergence laws of the model."""

from __future__ import annotations

import numpy as np

from omnid.physics import (
    MODE_BRAKE,
    MODE_FREE,
    MODE_SPEED,
    RobotParams,
    Robots,
    body_to_motor_radps,
)
from tests.physics.physics_rig import Trace, drive, record

EQUAL = RobotParams().replace(**{"robot.compute_normal_forces": True})


def test_equal_loads_drive_straight(paper_trace: Trace) -> None:
    tr = drive(EQUAL, (2.0, 0.0, 0.0), 3.0)
    # the paper robot turns by ~0.3 rad and drifts ~1 m; with equal loads nothing of it
    # is left beyond encoder rounding (floor(-x) != -floor(x) only at exact counts)
    assert np.max(np.abs(tr.heading_rad)) < 1e-4 * np.max(np.abs(paper_trace.heading_rad))
    assert np.max(np.abs(tr.y_m)) < 1e-4 * np.max(np.abs(paper_trace.y_m))
    assert abs(tr.vx_mps[-1] - 2.0) < 0.02


def test_swapping_the_front_loads_mirrors_the_curve(paper: RobotParams, paper_trace: Trace) -> None:
    n1, n2, n3 = paper.robot.normal_forces_n
    swapped = drive(paper.replace(**{"robot.normal_forces_n": (n2, n1, n3)}), (2.0, 0.0, 0.0), 3.0)
    # mirrored up to encoder rounding: the first count after 0 is floor(+a) vs -ceil(a)
    scale = np.max(np.abs(paper_trace.y_m))
    assert np.max(np.abs(swapped.y_m + paper_trace.y_m)) < 2e-3 * scale
    assert np.max(np.abs(swapped.x_m - paper_trace.x_m)) < 2e-3 * scale
    heading = np.max(np.abs(paper_trace.heading_rad))
    assert np.max(np.abs(swapped.heading_rad + paper_trace.heading_rad)) < 2e-3 * heading
    assert np.allclose(swapped.slip_mps[:, 0], -paper_trace.slip_mps[:, 1], atol=0.01)


def test_very_high_friction_follows_the_kinematics() -> None:
    p = RobotParams().replace(**{"friction.mu_max": 5.0, "friction.slip_velocity_mps": 0.01})
    tr = drive(p, (2.0, 0.0, 0.0), 1.0)
    assert np.max(np.abs(tr.slip_mps)) < 0.01  # < 0.5 % of the speed
    kin = body_to_motor_radps(p, tr.vx_mps, tr.vy_mps, tr.omega_radps)
    assert np.max(np.abs(tr.motor_radps - kin)) < 0.005 * np.max(np.abs(kin))
    # grip: no curve either, even with the paper's unequal loads
    assert np.max(np.abs(tr.heading_rad)) < 1e-3


def _kinetic_energy(p: RobotParams, tr: Trace) -> np.ndarray:
    jm = p.motor_side_inertia_kg_m2
    return (
        0.5 * p.robot.mass_kg * (tr.vx_mps**2 + tr.vy_mps**2)
        + 0.5 * p.robot.inertia_kg_m2 * tr.omega_radps**2
        + 0.5 * jm * np.sum(tr.motor_radps**2, axis=1)
    )


def _coasting(p: RobotParams, mode: int) -> Trace:
    r = Robots(p)
    r.vx_mps, r.vy_mps, r.omega_radps = 1.5, -0.7, 2.0
    r.motor_radps[0] = [300.0, -100.0, 50.0]
    r.mode[:] = mode
    return record(r, 2.0)


def test_unpowered_motors_never_gain_kinetic_energy(paper: RobotParams) -> None:
    for p in (paper, paper.replace(**{"friction.model": "peak", "wheels.roller_friction": 0.05})):
        for mode in (MODE_FREE, MODE_BRAKE):
            ke = _kinetic_energy(p, _coasting(p, mode))
            assert np.all(np.diff(ke) <= 1e-12 * ke[:-1]), (p.friction.model, mode)
            assert ke[-1] < 0.99 * ke[0]  # and it does dissipate


def test_pure_rotation_command_gives_pure_rotation() -> None:
    tr = drive(EQUAL, (0.0, 0.0, 3.0), 2.0)
    assert np.max(np.hypot(tr.vx_mps, tr.vy_mps)) < 1e-6
    assert np.max(np.hypot(tr.x_m, tr.y_m)) < 1e-6
    assert abs(tr.omega_radps[-1] - 3.0) < 0.03
    assert np.max(np.abs(tr.slip_mps[-200:])) < 0.01


def _trajectory(p: RobotParams, substeps: int) -> np.ndarray:
    tr = drive(p.replace(**{"simulation.substeps": substeps}), (2.0, 0.0, 0.0), 3.0)
    return np.column_stack([tr.x_m, tr.y_m, tr.heading_rad, tr.vx_mps, tr.vy_mps])


def test_halving_the_substep_changes_the_trajectory_by_less_than_half_a_percent(
    paper: RobotParams,
) -> None:
    for p in (paper, paper.replace(**{"friction.slip_velocity_mps": 0.01})):
        coarse = _trajectory(p, p.simulation.substeps)
        fine = _trajectory(p, 2 * p.simulation.substeps)
        path = np.max(np.hypot(fine[:, 0], fine[:, 1]))
        assert np.max(np.hypot(*(coarse[:, :2] - fine[:, :2]).T)) < 0.005 * path
        assert np.max(np.abs(coarse[:, 3:] - fine[:, 3:])) < 0.005 * 2.0
        assert np.max(np.abs(coarse[:, 2] - fine[:, 2])) < 0.005 * np.max(np.abs(fine[:, 2]))


def test_kernel_agrees_with_the_solve_ivp_reference(paper: RobotParams) -> None:
    from omnid.physics.reference import run_reference

    ref = Robots(paper)
    ref.target_motor_radps[0] = body_to_motor_radps(paper, 2.0, 0.0, 0.0)
    ref.mode[:] = MODE_SPEED
    y = run_reference(ref, 300)
    tr = drive(paper, (2.0, 0.0, 0.0), 0.3)
    assert np.allclose(tr.vx_mps, y[:, 3], atol=0.005 * 2.0)
    assert np.allclose(tr.omega_radps, y[:, 5], atol=0.005)
    # the firmware sees quantised counts, so one count (3 rad/s) here and there differs
    assert np.allclose(tr.motor_radps, y[:, 6:9], atol=0.01 * 208.0)
