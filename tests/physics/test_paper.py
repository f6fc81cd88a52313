"""The paper's experiment (section 4): 17 kg, unequal loads, mu_max 0.25, command (2, 0, 0)."""

from __future__ import annotations

import math

import numpy as np

from omnid.physics import RobotParams
from tests.physics.physics_rig import Trace


def test_reaches_set_velocity_within_one_percent(paper_trace: Trace) -> None:
    end = slice(-200, None)  # last 0.2 s
    assert abs(paper_trace.vx_mps[end].mean() - 2.0) < 0.02
    assert np.all(np.abs(paper_trace.vx_mps[end] - 2.0) < 0.02)
    assert np.all(np.abs(paper_trace.vy_mps[end]) < 0.02)
    assert np.all(np.abs(paper_trace.omega_radps[end]) < 0.02)


def test_robot_visibly_curves_during_the_transient(paper_trace: Trace) -> None:
    # N1 > N2: wheel 1 pushes harder, the robot turns clockwise and drifts to -y
    heading = paper_trace.heading_rad
    assert heading[-1] < -0.1
    assert paper_trace.y_m[-1] < -0.2
    # the turning happens during the transient only: heading is constant once at speed
    assert abs(heading[-1] - heading[-500]) < 1e-3


def test_front_wheels_slip_far_more_than_wheel_three_and_unequally(paper_trace: Trace) -> None:
    start = slice(20, 500)  # 20 ms .. 0.5 s
    s = np.abs(paper_trace.slip_mps[start])
    assert np.all(s[:, 0] > 10 * s[:, 2])
    assert np.all(s[:, 1] > 10 * s[:, 2])
    assert np.mean(np.abs(s[:, 0] - s[:, 1])) > 0.05 * np.mean(s[:, 0])
    # and the traction forces sit at their limits mu_max N while they slip
    f = np.abs(paper_trace.force_n[start])
    assert np.allclose(f[:, 0], 0.25 * 60.43) and np.allclose(f[:, 1], 0.25 * 50.63)


def test_acceleration_respects_the_traction_limit(paper: RobotParams, paper_trace: Trace) -> None:
    n = paper.robot.normal_forces_n
    limit = paper.friction.mu_max * (n[0] + n[1]) * math.cos(math.radians(30)) / 17.0
    ax = np.diff(paper_trace.vx_mps) / np.diff(paper_trace.t_s)
    assert ax.max() <= 1.02 * limit
    assert ax.max() > 0.95 * limit  # the limit is actually reached
    # hence 2 m/s takes at least 2 / limit seconds
    reached = paper_trace.t_s[np.argmax(paper_trace.vx_mps >= 1.98)]
    assert reached >= 1.98 / (1.02 * limit)


def test_outputs_are_finite(paper_trace: Trace) -> None:
    for name, values in paper_trace.data.items():
        assert np.all(np.isfinite(values)), name
