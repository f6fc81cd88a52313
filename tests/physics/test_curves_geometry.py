"""Friction curves, kinematics, wheel loads and load transfer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnid.physics import (
    FRICTION_MODELS,
    RobotParams,
    body_to_motor_radps,
    friction_coefficient,
    motor_to_body,
    static_normal_forces_n,
)
from tests.physics.physics_rig import drive

V = np.linspace(-3.0, 3.0, 6001)


@pytest.mark.parametrize("model", FRICTION_MODELS)
def test_friction_curves_are_odd_bounded_and_dissipative(model: str) -> None:
    mu = friction_coefficient(model, 0.25, 0.1, 0.7, V)
    np.testing.assert_allclose(mu, -mu[::-1], atol=1e-15)
    assert np.max(np.abs(mu)) <= 0.25 * (1 + 1e-12)
    assert np.max(np.abs(mu)) > 0.24  # reaches close to mu_max within 3 m/s
    assert np.all(mu * V >= 0.0)  # opposes slip: F v_s >= 0
    assert np.all(np.isfinite(mu))


def test_curve_shapes() -> None:
    lin = friction_coefficient("linear", 0.25, 0.1, 0.7, [0.05, 0.1, 0.5, 3.0])
    np.testing.assert_allclose(lin, [0.125, 0.25, 0.25, 0.25])
    atan = friction_coefficient("atan", 0.25, 0.1, 0.7, [0.1, 100.0])
    np.testing.assert_allclose(atan, [0.25 * 2 / math.pi * math.atan(1.0), 0.25], rtol=1e-3)
    peak = friction_coefficient("peak", 0.25, 0.1, 0.7, V[V > 0])
    vp = V[V > 0][np.argmax(peak)]
    assert vp == pytest.approx(0.1, abs=1e-3) and peak.max() == pytest.approx(0.25)
    assert peak[-1] < 0.25 and peak[-1] > 0.7 * 0.25  # slides towards the slide level
    with pytest.raises(ValueError, match="friction model"):
        friction_coefficient("coulomb", 0.25, 0.1, 0.7, V)


def test_inverse_kinematics_of_the_paper_geometry() -> None:
    p = RobotParams()
    g_over_r = 4.8 / 0.04
    m = body_to_motor_radps(p, 2.0, 0.0, 0.0)
    # wheel 1 at +60 deg drives along (-sin 60, cos 60): -1.732 m/s for +x; wheel 3 idle
    np.testing.assert_allclose(
        m, g_over_r * np.array([-math.sqrt(3), math.sqrt(3), 0.0]), atol=1e-9
    )
    spin = body_to_motor_radps(p, 0.0, 0.0, 1.0)
    np.testing.assert_allclose(spin, np.full(3, g_over_r * 0.185))
    body = np.array([[0.3, -1.2, 2.5], [1.0, 0.0, -0.4]])
    back = motor_to_body(p, body_to_motor_radps(p, body[:, 0], body[:, 1], body[:, 2]))
    np.testing.assert_allclose(back, body, atol=1e-12)


def test_computed_loads_balance_weight_and_moment() -> None:
    p = RobotParams().replace(**{"robot.compute_normal_forces": True})
    np.testing.assert_allclose(static_normal_forces_n(p), np.full(3, 17 * 9.8 / 3))
    off = p.replace(**{"robot.cog_offset_m": (0.03, 0.01)})
    n = static_normal_forces_n(off)
    a = np.radians(off.wheels.angles_deg)
    pos = 0.185 * np.column_stack([np.cos(a), np.sin(a)])
    assert n.sum() == pytest.approx(17 * 9.8)
    np.testing.assert_allclose(n @ pos, 17 * 9.8 * np.array([0.03, 0.01]), atol=1e-9)
    assert np.argmax(n) == 0  # shifted forward-left: wheel 1 (front left) carries most


def test_load_transfer_unloads_the_front_when_accelerating() -> None:
    p = RobotParams().replace(**{"robot.compute_normal_forces": True, "robot.load_transfer": True})
    tr = drive(p, (2.0, 0.0, 0.0), 0.5)
    n = tr.normal_force_n[100:400]
    assert np.allclose(n.sum(axis=1), 17 * 9.8)  # vertical balance holds
    assert np.all(n[:, 2] > 17 * 9.8 / 3 + 1.0)  # rear wheel 3 loaded
    # moment: sum N_i x_i = -h m a_x (front wheels at x = r cos 60, rear at -r)
    ax = np.gradient(tr.vx_mps, 1e-3)[100:400]
    x = 0.185 * np.cos(np.radians([60.0, -60.0, 180.0]))
    np.testing.assert_allclose(n @ x, -0.15 * 17 * ax, rtol=0.05)
