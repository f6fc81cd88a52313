"""``RobotParams``: the physics sections of one robot, with cross-section checks."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from omnid.physics.params import (
    ChassisParams,
    ControllerParams,
    DrivetrainParams,
    EncoderParams,
    FrictionParams,
    MotorParams,
    SimulationParams,
    ThermalParams,
    WheelParams,
)
from omnid.schema import ParameterError

#: config section name -> dataclass, in the order of RobotParams' attributes
PHYSICS_SECTIONS: tuple[tuple[str, type], ...] = (
    ("robot", ChassisParams),
    ("wheels", WheelParams),
    ("friction", FrictionParams),
    ("motor", MotorParams),
    ("drivetrain", DrivetrainParams),
    ("encoder", EncoderParams),
    ("controller", ControllerParams),
    ("thermal", ThermalParams),
    ("simulation", SimulationParams),
)


@dataclass(frozen=True)
class RobotParams:
    """All physics parameters of one robot; one attribute per config section."""

    robot: ChassisParams = field(default_factory=ChassisParams)
    wheels: WheelParams = field(default_factory=WheelParams)
    friction: FrictionParams = field(default_factory=FrictionParams)
    motor: MotorParams = field(default_factory=MotorParams)
    drivetrain: DrivetrainParams = field(default_factory=DrivetrainParams)
    encoder: EncoderParams = field(default_factory=EncoderParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    thermal: ThermalParams = field(default_factory=ThermalParams)
    simulation: SimulationParams = field(default_factory=SimulationParams)

    @property
    def motor_side_inertia_kg_m2(self) -> float:
        """Rotor, gearbox and wheel inertia reflected to the motor shaft."""
        g = self.drivetrain.total_ratio
        return (
            self.motor.rotor_inertia_kg_m2
            + self.drivetrain.gear_inertia_kg_m2
            + self.drivetrain.wheel_inertia_kg_m2 / g**2
        )

    def replace(self, **changes: object) -> RobotParams:
        """A copy with ``section.key`` changes: ``replace(**{"friction.mu_max": 1.0})``."""
        sections: dict[str, dict[str, object]] = {}
        for key, value in changes.items():
            section, _, name = key.partition(".")
            if section not in dict(PHYSICS_SECTIONS) or not name:
                raise KeyError(f"not a physics key: {key!r}")
            sections.setdefault(section, {})[name] = value
        parts = {s: dataclasses.replace(getattr(self, s), **kv) for s, kv in sections.items()}
        return dataclasses.replace(self, **parts)

    def validate(self) -> None:
        """Validate every section, then the checks that span sections."""
        for name, cls in PHYSICS_SECTIONS:
            part: Any = getattr(self, name)
            if type(part) is not cls:
                raise ParameterError(name, part, f"a {cls.__name__}")
            section: Any = part
            section.validate()
        self._check_loads()

    def _check_loads(self) -> None:
        from omnid.physics.geometry import static_normal_forces_n

        if not self.robot.compute_normal_forces:
            return
        loads = static_normal_forces_n(self)
        if not np.all(np.isfinite(loads)) or np.any(loads < 0.0):
            raise ParameterError(
                "robot.cog_offset_m",
                self.robot.cog_offset_m,
                "a point inside the triangle of the wheel contacts (all computed loads >= 0)",
            )
