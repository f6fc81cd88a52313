"""Per-wheel motor and axle parameters: each wheel obeys its own equations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from omnid.config import ConfigError, load_config
from omnid.physics import RobotParams
from omnid.physics.params import per_wheel
from omnid.schema import ParameterError
from tests.physics.physics_rig import drive

PER_WHEEL = {
    "motor.resistance_ohm": (0.25, 0.3, 0.4),
    "motor.back_emf_v_s_per_rad": (0.028, 0.0301, 0.033),
    "motor.torque_constant_nm_per_a": (0.027, 0.0302, 0.034),
    "drivetrain.bearing_friction_nm": (0.01, 0.03, 0.05),
    "drivetrain.viscous_friction_nm_s_per_rad": (5e-5, 1e-4, 3e-4),
}
#: efficiency 1 and no tempco keep the balances below exact in the model's own terms
PLAIN = {"drivetrain.efficiency": 1.0, "motor.resistance_tempco_per_k": 0.0}


@pytest.mark.parametrize("key", sorted(PER_WHEEL))
def test_one_value_or_three_equal_values_are_the_same_robot(key: str) -> None:
    value = PER_WHEEL[key][2]
    one = drive(RobotParams().replace(**{key: value}), (1.5, 0.3, 1.0), 0.3)
    three = drive(RobotParams().replace(**{key: (value,) * 3}), (1.5, 0.3, 1.0), 0.3)
    for name, a in one.data.items():
        assert np.array_equal(a, three.data[name]), name


def test_each_winding_obeys_its_own_voltage_equation() -> None:
    p = RobotParams().replace(**PLAIN, **PER_WHEEL)
    p.validate()
    tr = drive(p, (1.5, 0.0, 1.0), 1.0)
    r = np.array(per_wheel(p.motor.resistance_ohm))
    ku = np.array(per_wheel(p.motor.back_emf_v_s_per_rad))
    settled = slice(500, None)
    u, i, w = tr.voltage_v[settled], tr.current_a[settled], tr.motor_radps[settled]
    emf = ku * w
    # u = R i + K_u w per wheel (eq. 13), to within the motor's speed change over one substep
    np.testing.assert_allclose(u, r * i + emf, atol=0.01 * float(np.max(np.abs(u))))
    # the shared value of any one wheel would not fit the others
    for k in range(3):
        others = [j for j in range(3) if j != k]
        wrong = r[k] * i[:, others] + ku[k] * w[:, others]
        assert np.max(np.abs(u[:, others] - wrong)) > 0.05


def _axle_imbalance(
    p: RobotParams, kt: np.ndarray, coul: np.ndarray, visc: np.ndarray
) -> np.ndarray:
    """Mean over the last 0.3 s of K_t i minus the axle's drag and traction, per wheel (N m)."""
    tr = drive(p, (1.0, 0.0, 0.0), 2.0)
    g = p.drivetrain.total_ratio
    rho = p.wheels.radius_m / g
    smooth = p.drivetrain.friction_smoothing_radps * g
    end = slice(-300, None)
    w, i, f = tr.motor_radps[end], tr.current_a[end], tr.force_n[end]
    assert np.all(np.abs(w[:, :2]) > 50.0)  # the two front wheels turn, the rear one does not
    drag = coul / g * w / np.maximum(np.abs(w), smooth) + visc / g**2 * w + rho * f
    return np.asarray(np.mean(kt * i - drag, axis=0))


def test_each_axle_balances_its_own_friction_at_steady_speed() -> None:
    p = RobotParams().replace(**PLAIN, **PER_WHEEL)
    kt = np.array(per_wheel(p.motor.torque_constant_nm_per_a))
    coul = np.array(per_wheel(p.drivetrain.bearing_friction_nm))
    visc = np.array(per_wheel(p.drivetrain.viscous_friction_nm_s_per_rad))
    # steady speed: on average the motor torque K_t i carries its own axle's drag and traction
    own = _axle_imbalance(p, kt, coul, visc)
    scale = float(np.max(np.abs(coul))) / p.drivetrain.total_ratio
    assert np.all(np.abs(own) < 0.02 * scale), own
    # wheel 2's values on wheel 1 leave a torque of the size of their difference
    swapped = _axle_imbalance(p, kt[[1, 1, 2]], coul[[1, 1, 2]], visc[[1, 1, 2]])
    assert abs(swapped[0]) > 0.3 * scale, swapped


@pytest.mark.parametrize(
    "value", [(0.3, 0.3), (0.3, 0.3, 0.3, 0.3), (0.3, float("nan"), 0.3), (0.3, -1.0, 0.3)]
)
def test_a_bad_per_wheel_list_is_refused_by_name(value: tuple[float, ...]) -> None:
    with pytest.raises(
        ParameterError, match=r"motor\.resistance_ohm.*list of 3 \(wheels 1, 2, 3\)"
    ):
        RobotParams().replace(**{"motor.resistance_ohm": value}).validate()


def test_a_per_wheel_key_takes_one_number_or_three(tmp_path: Path) -> None:
    path = tmp_path / "wheels.toml"
    path.write_text("[motor]\nresistance_ohm = [0.3, 0.33, 1]\n", encoding="utf-8")
    config = load_config(files=[path])
    assert config.robot_params().motor.resistance_ohm == (0.3, 0.33, 1.0)
    assert load_config(sets=["motor.resistance_ohm=0.4"]).robot_params().motor.resistance_ohm == 0.4
    with pytest.raises(ConfigError, match=r"a finite number or a list of 3 \(wheels 1, 2, 3\)"):
        load_config(sets=["motor.resistance_ohm=[0.3, 0.31]"])
