"""Batching (row k == single run), runtime parameter changes, and parameter validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnid.physics import MODE_SPEED, RobotParams, Robots, body_to_motor_radps
from omnid.schema import ParameterError

OUTPUTS = (
    "x_m",
    "y_m",
    "heading_rad",
    "vx_mps",
    "omega_radps",
    "motor_radps",
    "current_a",
    "slip_mps",
    "temperature_c",
    "encoder_count",
    "integrator_v",
)


def _variant(k: int) -> RobotParams:
    models = ("linear", "atan", "peak")
    return RobotParams().replace(
        **{
            "friction.mu_max": 0.15 + 0.001 * k,
            "friction.model": models[k % 3],
            "robot.mass_kg": 12.0 + 0.01 * k,
            "controller.kp": 0.02 + 0.0001 * k,
            "robot.load_transfer": k % 2 == 1,
            "simulation.substeps": 1 + k % 3,
        }
    )


def _start(r: Robots, index: int, p: RobotParams, noisy: bool = False) -> None:
    r.target_motor_radps[index] = body_to_motor_radps(p, 1.5, 0.3, 0.5)
    r.mode[index] = MODE_SPEED
    r.encoder_noise_counts[index] = 0.5 if noisy else 0.0


def test_row_k_of_a_batch_equals_the_single_robot_run() -> None:
    params = [_variant(k) for k in range(1000)]
    batch = Robots(params)
    for k, p in enumerate(params):
        _start(batch, k, p, noisy=k % 4 == 0)
    batch.tick(300)
    for k in (0, 1, 2, 417, 999):
        single = Robots(params[k])
        _start(single, 0, params[k], noisy=k % 4 == 0)
        for _ in range(300):
            single.tick()
        for name in OUTPUTS:
            np.testing.assert_allclose(
                getattr(batch, name)[k],
                getattr(single, name)[0],
                rtol=0,
                atol=1e-12,
                err_msg=f"robot {k}: {name}",
            )
    # the rows really differ from each other
    assert np.ptp(batch.x_m) > 0.01


def test_set_params_changes_one_robot_and_keeps_runtime_gains() -> None:
    p = RobotParams()
    r = Robots([p, p])
    for i in range(2):
        _start(r, i, p)
    r.encoder_noise_counts[:] = 0.0
    r.kp[1] = 0.08  # written at runtime, e.g. by a node
    r.set_params(1, p.replace(**{"friction.mu_max": 0.6}))
    assert r.kp[1, 0] == 0.08  # controller section unchanged: gains kept
    r.tick(500)
    assert r.vx_mps[1] > r.vx_mps[0] + 0.1  # more grip, faster acceleration
    r.set_params(0, p.replace(**{"controller.kp": 0.07}))
    assert np.all(r.kp[0] == 0.07)
    with pytest.raises(ValueError, match="rate_hz"):
        r.set_params(0, p.replace(**{"controller.rate_hz": 500.0}))


def test_set_pose_moves_the_robot_in_the_field() -> None:
    r = Robots(RobotParams())
    r.set_pose(0, 1.0, -2.0, math.pi / 2)
    r.vx_mps = 1.0
    r.tick(10)
    assert r.x_m[0] == pytest.approx(1.0, abs=1e-3)  # body x now points along field y
    assert r.y_m[0] > -2.0 + 0.005
    with pytest.raises(ValueError):
        r.set_pose(0, float("nan"), 0.0, 0.0)


@pytest.mark.parametrize(
    ("changes", "key"),
    [
        ({"robot.mass_kg": -1.0}, "robot.mass_kg"),
        ({"robot.inertia_kg_m2": float("nan")}, "robot.inertia_kg_m2"),
        ({"friction.mu_max": float("inf")}, "friction.mu_max"),
        ({"wheels.angles_deg": (30.0, 30.0, 30.0)}, "wheels.angles_deg"),
        ({"wheels.angles_deg": (0.0, 180.0, 0.0)}, "wheels.angles_deg"),
        ({"wheels.angles_deg": (0.0, 120.0)}, "wheels.angles_deg"),
        ({"robot.normal_forces_n": (50.0, 50.0, 50.0, 50.0)}, "robot.normal_forces_n"),
        ({"robot.normal_forces_n": (50.0, -1.0, 50.0)}, "robot.normal_forces_n"),
        ({"friction.model": "coulomb"}, "friction.model"),
        ({"encoder.lines_per_rev": 2.5}, "encoder.lines_per_rev"),
        ({"controller.anti_windup": "clamp"}, "controller.anti_windup"),
        (
            {"robot.compute_normal_forces": True, "robot.cog_offset_m": (1.0, 0.0)},
            "robot.cog_offset_m",
        ),
        ({"thermal.limit_c": 20.0}, "thermal.limit_c"),
    ],
)
def test_bad_parameters_name_the_key(changes: dict[str, object], key: str) -> None:
    bad = RobotParams().replace(**changes)
    with pytest.raises(ParameterError) as info:
        bad.validate()
    assert info.value.key == key
    assert key in str(info.value)
    with pytest.raises(ParameterError):
        Robots(bad)


def test_default_params_are_valid_and_the_paper_robot() -> None:
    p = RobotParams()
    p.validate()
    assert (p.robot.mass_kg, p.robot.inertia_kg_m2, p.friction.mu_max) == (17.0, 0.227, 0.25)
    assert sum(p.robot.normal_forces_n) == pytest.approx(17.0 * 9.80, abs=0.02)
    assert p.encoder.counts_per_rev == 2000


def test_bad_runtime_inputs_are_counted_not_propagated() -> None:
    r = Robots(RobotParams())
    r.mode[:] = MODE_SPEED
    r.target_motor_radps[0] = [float("nan"), 100.0, 0.0]
    r.mode[0, 2] = 7
    r.tick(50)
    assert r.rejected_inputs[0] == 100  # two wheels, 50 periods
    for name in (*OUTPUTS, "vy_mps", "voltage_v", "force_n", "measured_motor_radps"):
        assert np.all(np.isfinite(getattr(r, name))), name
    assert r.voltage_v[0, 0] == 0.0 and r.current_a[0, 2] == 0.0
    assert r.motor_radps[0, 1] > 50.0  # the good wheel runs normally
    with pytest.raises(ValueError):
        r.tick(-1)
