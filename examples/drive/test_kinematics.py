"""Unit tests of the drive program's own kinematics (no emulator)."""

from __future__ import annotations

import math

import pytest
from kinematics import body_to_motor_rpm, counts_to_wheel_m, motor_to_body_mps


@pytest.mark.parametrize("body", [(0.5, 0.0, 0.0), (0.3, -0.2, 0.5), (0.0, 0.0, -1.0)])
def test_inverse_then_forward_is_identity(body: tuple[float, float, float]) -> None:
    assert motor_to_body_mps(body_to_motor_rpm(*body)) == pytest.approx(body, abs=1e-12)


def test_straight_ahead_uses_the_two_front_wheels_only() -> None:
    w1, w2, w3 = body_to_motor_rpm(0.5, 0.0, 0.0)
    assert w1 == pytest.approx(-w2) and w1 < 0 and w3 == pytest.approx(0.0, abs=1e-9)


def test_one_motor_turn_rolls_the_wheel_circumference_over_the_gear_ratio() -> None:
    assert counts_to_wheel_m(2000) == pytest.approx(2 * math.pi * 0.04 / 4.8)
