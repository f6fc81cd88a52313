"""Configuration of the emulated firmware: the firmware half of the ``[controller]`` section."""

from __future__ import annotations

from dataclasses import dataclass

from omnid.schema import check_fields, param

SECTION = "controller"


@dataclass(frozen=True)
class FirmwareParams:
    """Timing, timeout and protection settings of each motor-controller node.

    Shares the ``controller`` section with the physics ``ControllerParams`` (kp, ki, kd,
    rate_hz, current_limit_a, ...); the field names are disjoint. The overtemperature trip
    point is the physics ``thermal.limit_c`` of the robot the node drives.
    """

    command_timeout_s: float = param(
        0.1,
        unit="s",
        gt=0.0,
        le=60.0,
        doc="An enabled node with no valid command for this long disables itself",
    )
    feedback_period_s: float = param(
        0.001,
        unit="s",
        ge=1e-4,
        le=1.0,
        doc="Period of the Feedback frames",
    )
    status_period_s: float = param(
        0.01,
        unit="s",
        ge=1e-4,
        le=10.0,
        doc="Period of the Status frames",
    )
    heartbeat_period_s: float = param(
        0.1,
        unit="s",
        ge=1e-3,
        le=60.0,
        doc="Period of the Heartbeat frames (after boot)",
    )
    max_target_motor_radps: float = param(
        1256.6,
        unit="rad/s",
        gt=0.0,
        le=1e4,
        doc="Largest accepted set speed at the motor shaft; larger commands are rejected "
        "(Maxon RE40 max permissible speed 12,000 rpm)",
    )

    def validate(self) -> None:
        """Check every field's range; raises ParameterError naming ``controller.<field>``."""
        check_fields(self, SECTION)
