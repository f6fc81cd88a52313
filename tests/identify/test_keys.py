"""Fit keys: shared or per wheel, their bounds, and the overlay they write."""

from __future__ import annotations

import pytest

from omnid.config import load_config
from omnid.errors import UsageError
from omnid.identify.keys import apply_values, expand_keys, fit_keys
from omnid.physics import RobotParams


def test_a_wheel_key_names_one_wheel_and_star_names_all_three() -> None:
    config = load_config()
    keys = fit_keys(config.index, config.robot_params(), ["motor.resistance_ohm[*]"])
    assert [k.key for k in keys] == [f"motor.resistance_ohm[{n}]" for n in (1, 2, 3)]
    assert [(k.ref, k.lo, k.hi) for k in keys] == [(0.3, 0.003, 30.0)] * 3  # schema le = 100
    loads = fit_keys(config.index, config.robot_params(), ["robot.normal_forces_n[2]"])
    assert loads[0].ref == 50.63


def test_a_wheel_value_replaces_that_wheel_only() -> None:
    p = apply_values(
        RobotParams(), {"motor.resistance_ohm[2]": 0.5, "robot.normal_forces_n[3]": 40.0}
    )
    assert p.motor.resistance_ohm == (0.3, 0.5, 0.3)
    assert p.robot.normal_forces_n == (60.43, 50.63, 40.0)
    p.validate()


@pytest.mark.parametrize(
    ("keys", "message"),
    [
        (["robot.mass_kg[1]"], "robot.mass_kg has one value for the robot, not per wheel"),
        (
            ["motor.resistance_ohm", "motor.resistance_ohm[1]"],
            "fit the shared value or each wheel's",
        ),
        (["motor.resistance_ohm[4]"], "unknown key motor.resistance_ohm[4]"),
    ],
)
def test_keys_that_cannot_be_fitted_are_refused_by_name(keys: list[str], message: str) -> None:
    config = load_config()
    with pytest.raises(UsageError, match=message.replace("[", r"\[").replace("]", r"\]")):
        fit_keys(config.index, config.robot_params(), keys)


def test_a_base_with_per_wheel_values_is_fitted_per_wheel() -> None:
    config = load_config(sets=["motor.resistance_ohm=[0.3, 0.31, 0.32]"])
    assert config.robot_params().motor.resistance_ohm == (0.3, 0.31, 0.32)
    with pytest.raises(UsageError, match=r"fit motor\.resistance_ohm\[\*\]"):
        fit_keys(config.index, config.robot_params(), ["motor.resistance_ohm"])
    keys = fit_keys(config.index, config.robot_params(), expand_keys(["motor.resistance_ohm[*]"]))
    assert [k.ref for k in keys] == [0.3, 0.31, 0.32]
