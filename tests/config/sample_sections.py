"""Test sections standing in for the real ones, so the loader is tested on known dataclasses."""

from __future__ import annotations

from dataclasses import dataclass

from omnid.schema import ParameterError, check_fields, param


@dataclass(frozen=True)
class FrictionT:
    model: str = param("linear", doc="friction curve", choices=("linear", "atan"))
    mu_max: float = param(0.25, unit="1", doc="peak friction coefficient", gt=0, le=5)

    def validate(self) -> None:
        check_fields(self, "friction")


@dataclass(frozen=True)
class WheelsT:
    radius_m: float = param(0.04, unit="m", doc="wheel radius", gt=0)
    angles_deg: tuple[float, float, float] = param(
        (60.0, -60.0, 180.0), unit="deg", doc="wheel angles", length=3
    )
    count: int = param(3, unit="-", doc="number of wheels", ge=1)

    def validate(self) -> None:
        check_fields(self, "wheels")
        if len(set(self.angles_deg)) < 3:
            raise ParameterError("wheels.angles_deg", self.angles_deg, "three distinct angles")


@dataclass(frozen=True)
class ControllerA:
    kp: float = param(1.0, unit="V/(rad/s)", doc="proportional gain", ge=0)


@dataclass(frozen=True)
class ControllerB:
    timeout_s: float = param(0.1, unit="s", doc="command timeout", gt=0)
    enabled: bool = param(True, doc="controller on")
    name: str = param("node", doc="a free string")


TEST_SECTIONS: list[tuple[str, type]] = [
    ("friction", FrictionT),
    ("wheels", WheelsT),
    ("controller", ControllerA),
    ("controller", ControllerB),
]
