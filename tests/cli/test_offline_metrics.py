"""Step-response metrics on synthetic traces whose answers are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnid.offline.metrics import (
    BodyCommand,
    MetricsAccumulator,
    ideal_pose,
    trace_metrics,
    wrap_angle,
)
from omnid.trace import COLUMN_INDEX, TRACE_COLUMNS

C = COLUMN_INDEX


def _trace(t: np.ndarray, **columns: np.ndarray) -> np.ndarray:
    rows = np.zeros((t.size, len(TRACE_COLUMNS)))
    rows[:, 0] = t
    for name, values in columns.items():
        rows[:, C[name]] = values
    return rows


def test_first_order_step_response() -> None:
    """vx = 2 (1 - exp(-t/tau)): rise to 90 % at tau ln 10, no overshoot, x = integral of vx."""
    tau, t = 0.3, np.linspace(0.0, 5.0, 5001)
    vx = 2.0 * (1.0 - np.exp(-t / tau))
    x = 2.0 * (t - tau * (1.0 - np.exp(-t / tau)))
    m = trace_metrics(_trace(t, vx_mps=vx, x_m=x), BodyCommand(2.0, 0.0, 0.0))
    assert m["rise_time_s"] == pytest.approx(tau * math.log(10.0), abs=1e-6)
    assert m["overshoot_pct"] == 0.0
    assert m["final_velocity_error_mps"] == pytest.approx(2.0 * math.exp(-5.0 / tau), abs=1e-9)
    assert m["final_lateral_offset_m"] == 0.0
    assert m["heading_error_rad"] == 0.0
    assert m["final_vx_mps"] == pytest.approx(vx[-1])


def test_overshoot_of_an_underdamped_response() -> None:
    zeta, wn, t = 0.2, 10.0, np.linspace(0.0, 4.0, 40001)
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    vx = 1.5 * (1 - np.exp(-zeta * wn * t) * np.sin(wd * t + phi) / math.sqrt(1 - zeta**2))
    m = trace_metrics(_trace(t, vx_mps=vx), BodyCommand(1.5, 0.0, 0.0))
    expected = 100.0 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert m["overshoot_pct"] == pytest.approx(expected, rel=1e-4)


def test_never_rising_gives_nan_rise_time() -> None:
    t = np.linspace(0.0, 1.0, 11)
    m = trace_metrics(_trace(t, vx_mps=np.full(11, 1.0)), BodyCommand(2.0, 0.0, 0.0))
    assert math.isnan(m["rise_time_s"])
    assert m["final_velocity_error_mps"] == pytest.approx(1.0)


def test_lateral_offset_and_heading_error_are_signed() -> None:
    """A robot ending 0.3 m left of the +x line with heading +0.1 rad."""
    t = np.linspace(0.0, 2.0, 201)
    rows = _trace(t, vx_mps=np.full(201, 2.0), x_m=2 * t, y_m=0.15 * t, heading_rad=0.05 * t)
    m = trace_metrics(rows, BodyCommand(2.0, 0.0, 0.0))
    assert m["final_lateral_offset_m"] == pytest.approx(0.3)
    assert m["heading_error_rad"] == pytest.approx(0.1)
    rows[:, C["y_m"]] *= -1
    assert trace_metrics(rows, BodyCommand(2.0, 0.0, 0.0))["final_lateral_offset_m"] == (
        pytest.approx(-0.3)
    )


def test_sideways_command_measures_offset_across_y() -> None:
    t = np.linspace(0.0, 1.0, 101)
    rows = _trace(t, vy_mps=np.full(101, 1.0), y_m=t, x_m=0.2 * t)
    # moving along +y, "left" is -x
    assert trace_metrics(rows, BodyCommand(0.0, 1.0, 0.0))["final_lateral_offset_m"] == (
        pytest.approx(-0.2)
    )


def test_ideal_pose_of_a_circle() -> None:
    """v = 1 m/s, omega = 1 rad/s: circle of radius 1 around (0, 1); half a turn ends at (0, 2)."""
    x, y, h = ideal_pose(BodyCommand(1.0, 0.0, 1.0), 0.0, 0.0, 0.0, math.pi)
    assert (x, y, h) == pytest.approx((0.0, 2.0, math.pi), abs=1e-12)
    x, y, _ = ideal_pose(BodyCommand(0.0, 1.0, 0.0), 1.0, 1.0, math.pi / 2, 2.0)
    assert (x, y) == pytest.approx((-1.0, 1.0), abs=1e-12)


def test_pure_rotation_progress_is_omega() -> None:
    t = np.linspace(0.0, 1.0, 1001)
    omega = np.minimum(t / 0.5, 1.0) * 3.0  # ramp to 3 rad/s in 0.5 s
    rows = _trace(t, omega_radps=omega, heading_rad=np.cumsum(omega) * 1e-3)
    m = trace_metrics(rows, BodyCommand(0.0, 0.0, 3.0))
    assert m["rise_time_s"] == pytest.approx(0.45, abs=1e-9)
    assert m["final_lateral_offset_m"] == 0.0  # distance from the ideal position


def test_peaks_and_energy() -> None:
    """Constant 10 V x 2 A on wheel 1 for 3 s is 60 J; regeneration on wheel 2 draws nothing."""
    t = np.linspace(0.0, 3.0, 301)
    rows = _trace(
        t,
        voltage1_v=np.full(301, 10.0),
        current1_a=np.full(301, 2.0),
        voltage2_v=np.full(301, 5.0),
        current2_a=np.full(301, -4.0),
        slip3_mps=np.sin(t) * -0.7,
    )
    m = trace_metrics(rows, BodyCommand(1.0, 0.0, 0.0))
    assert m["energy_drawn_j"] == pytest.approx(60.0)
    assert m["peak_current_a"] == 4.0
    assert m["peak_slip_mps"] == pytest.approx(0.7, abs=1e-4)


def test_batch_rows_are_independent() -> None:
    t = np.linspace(0.0, 1.0, 101)
    a = _trace(t, vx_mps=np.minimum(t * 4, 2.0))
    b = _trace(t, vx_mps=np.minimum(t * 2, 2.0))
    acc = MetricsAccumulator(BodyCommand(2.0, 0.0, 0.0), 2)
    for k in range(t.size):
        acc.update(np.stack([a[k], b[k]]))
    rise = acc.result()["rise_time_s"]
    assert rise == pytest.approx([0.45, 0.9])


def test_wrong_shape_and_empty_input_are_errors() -> None:
    acc = MetricsAccumulator(BodyCommand(1.0, 0.0, 0.0), 2)
    with pytest.raises(ValueError, match="no samples"):
        acc.result()
    with pytest.raises(ValueError, match="expected rows of shape"):
        acc.update(np.zeros((3, len(TRACE_COLUMNS))))


def test_wrap_angle() -> None:
    assert wrap_angle(np.array([3 * math.pi / 2, -3 * math.pi / 2, 0.1])) == pytest.approx(
        [-math.pi / 2, math.pi / 2, 0.1]
    )
