"""Control requests (``omnid/<robot>/control/<name>``) and scenario events: parsing and checks.

A request is a name and a JSON object. Parsing checks every key and value and gives a frozen
:class:`ControlRequest`; it never touches the simulation, so a scenario file is validated
whole before the daemon starts. Applying is in :mod:`omnid.telemetry.control`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from omnid.errors import OperationError
from omnid.schema import ParameterError, check_fields, param

CONTROL_NAMES = ("friction", "load", "pose", "fault", "ball")

#: the CANopen fault catalogue (cia402 profile): the bank's ``FaultKind``s of that name
CANOPEN_FAULTS = (
    "mute",
    "heartbeat_stop",
    "restart",
    "sdo_abort",
    "sdo_delay",
    "sdo_drop",
    "sdo_toggle",
    "pdo_dropout",
    "pdo_freeze",
    "pdo_length",
    "emcy",
)
#: faults that concern one wheel (or all three with wheel = 0)
WHEEL_FAULTS = ("encoder_stuck", "encoder_noise", "open_circuit", "controller", *CANOPEN_FAULTS)
FAULT_KINDS = (*WHEEL_FAULTS, "frame_drop", "frame_delay")


class ControlError(OperationError, ValueError):
    """A control request is refused: unknown name, bad key or value, or control disabled."""


@dataclass(frozen=True)
class PoseRequest:
    """Reset the chassis pose (velocities are left to the physics' ``set_pose``)."""

    x_m: float = param(0.0, unit="m", doc="x position in the world frame")
    y_m: float = param(0.0, unit="m", doc="y position in the world frame")
    heading_rad: float = param(0.0, unit="rad", doc="heading in the world frame")


@dataclass(frozen=True)
class BallRequest:
    """Place the ball of the robot's world and roll (or throw) it; it starts without spin."""

    x_m: float = param(0.0, unit="m", doc="field x of the ball")
    y_m: float = param(0.0, unit="m", doc="field y of the ball")
    vx_mps: float = param(0.0, unit="m/s", ge=-50.0, le=50.0, doc="velocity along field x")
    vy_mps: float = param(0.0, unit="m/s", ge=-50.0, le=50.0, doc="velocity along field y")
    height_m: float = param(0.0, unit="m", ge=0.0, le=20.0, doc="air below the ball")
    vz_mps: float = param(0.0, unit="m/s", ge=-50.0, le=50.0, doc="upward velocity")


@dataclass(frozen=True)
class LoadRequest:
    """Extra mass carried (e.g. dribbling a ball) and/or explicit wheel loads.

    Only the keys given in the request change anything (see ``ControlRequest.changes``).
    """

    extra_mass_kg: float = param(
        0.0, unit="kg", ge=0.0, le=1000.0, doc="mass added at the centre of gravity"
    )
    normal_forces_n: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0), unit="N", ge=0.0, le=1e6, length=3, doc="wheel loads N1, N2, N3"
    )


@dataclass(frozen=True)
class FaultRequest:
    """Inject (``active = true``) or remove (``active = false``) one fault."""

    kind: str = param("", unit="-", choices=FAULT_KINDS, doc="which fault")
    wheel: int = param(0, unit="-", ge=0, le=3, doc="wheel 1..3; 0 means all three")
    active: bool = param(True, unit="-", doc="inject (true) or clear (false)")
    noise_counts: float = param(
        2.0, unit="counts", ge=0.0, le=1e6, doc="encoder noise standard deviation"
    )
    rate: float = param(0.0, unit="-", ge=0.0, le=1.0, doc="CAN frame drop probability")
    delay_s: float = param(
        0.0, unit="s", ge=0.0, le=10.0, doc="added CAN frame delay; sdo_delay: SDO answer delay"
    )
    abort_code: int = param(
        0x0800_0000, unit="-", ge=0, le=0xFFFF_FFFF, doc="sdo_abort: the SDO abort code"
    )
    emcy_code: int = param(0x1000, unit="-", ge=0, le=0xFFFF, doc="emcy: the EMCY error code")
    length: int = param(0, unit="bytes", ge=0, le=8, doc="pdo_length: the TPDOs' data length")


@dataclass(frozen=True)
class ControlRequest:
    """A checked request: ``name`` and the changes it carries.

    ``changes`` holds the given keys only (friction: friction-section fields) and ``spec`` the
    request dataclass with defaults filled in (``None`` for friction).
    """

    name: str
    changes: Mapping[str, Any]
    spec: PoseRequest | LoadRequest | FaultRequest | BallRequest | None = None

    def describe(self) -> dict[str, Any]:
        """JSON-friendly form, used in events and replies."""
        out: dict[str, Any] = {"control": self.name}
        if isinstance(self.spec, FaultRequest):
            out.update(kind=self.spec.kind, wheel=self.spec.wheel, active=self.spec.active)
            extra = FAULT_PARAMETER.get(self.spec.kind)
            if extra is not None:
                out[extra] = getattr(self.spec, extra)
        elif isinstance(self.spec, (PoseRequest, BallRequest)):
            out.update(dataclasses.asdict(self.spec))
        else:
            out.update(self.changes)
        return out


#: the numeric parameter that goes with a fault kind
FAULT_PARAMETER = {
    "encoder_noise": "noise_counts",
    "frame_drop": "rate",
    "frame_delay": "delay_s",
    "sdo_abort": "abort_code",
    "sdo_delay": "delay_s",
    "pdo_length": "length",
    "emcy": "emcy_code",
}


def _check_keys(section: str, cls: type, payload: Mapping[str, Any]) -> None:
    allowed = [f.name for f in dataclasses.fields(cls)]
    for key in payload:
        if key not in allowed:
            raise ControlError(f"{section}: unknown key {key!r}; allowed: {', '.join(allowed)}")


def _build(section: str, cls: type, payload: Mapping[str, Any]) -> Any:
    _check_keys(section, cls, payload)
    values = {k: (tuple(v) if isinstance(v, list) else v) for k, v in payload.items()}
    obj = cls(**values)
    try:
        check_fields(obj, section)
    except ParameterError as exc:
        raise ControlError(str(exc)) from exc
    return obj


def parse_request(
    name: str, payload: Mapping[str, Any], friction_cls: type | None = None
) -> ControlRequest:
    """Check a request; raises :class:`ControlError` with the key, value and what is allowed.

    ``friction_cls`` is the dataclass of the ``friction`` config section; a friction request
    may set any of its fields.
    """
    if not isinstance(payload, Mapping):
        raise ControlError(f"control.{name}: the payload must be a JSON object")
    section = f"control.{name}"
    if name == "pose":
        spec = _build(section, PoseRequest, payload)
        return ControlRequest(name, dict(payload), spec)
    if name == "ball":
        return ControlRequest(name, dict(payload), _build(section, BallRequest, payload))
    if name == "load":
        if not payload:
            raise ControlError("control.load: give extra_mass_kg and/or normal_forces_n")
        return ControlRequest(name, dict(payload), _build(section, LoadRequest, payload))
    if name == "fault":
        return _parse_fault(payload)
    if name == "friction":
        if friction_cls is None:
            raise ControlError("control.friction: no friction model available")
        if not payload:
            raise ControlError("control.friction: give at least one friction field")
        _check_keys("friction", friction_cls, payload)
        values = {k: (tuple(v) if isinstance(v, list) else v) for k, v in payload.items()}
        try:  # the values on their own (applying checks them against the current ones too)
            friction_cls(**values).validate()
        except ParameterError as exc:
            raise ControlError(str(exc)) from exc
        return ControlRequest(name, dict(payload))
    raise ControlError(f"unknown control {name!r}; one of {', '.join(CONTROL_NAMES)}")


def _parse_fault(payload: Mapping[str, Any]) -> ControlRequest:
    spec: FaultRequest = _build("control.fault", FaultRequest, payload)
    if spec.kind not in WHEEL_FAULTS and "wheel" in payload:
        raise ControlError(f"control.fault.wheel: {spec.kind} concerns the CAN bus, not a wheel")
    if spec.kind == "frame_drop" and spec.active and "rate" not in payload:
        raise ControlError("control.fault.rate: frame_drop needs a rate in [0, 1]")
    if spec.kind == "frame_delay" and spec.active and "delay_s" not in payload:
        raise ControlError("control.fault.delay_s: frame_delay needs delay_s >= 0")
    extra = FAULT_PARAMETER.get(spec.kind)
    for key in ("abort_code", "emcy_code", "length", "delay_s", "rate", "noise_counts"):
        if key in payload and key != extra:
            raise ControlError(f"control.fault.{key}: {spec.kind} takes no {key}")
    return ControlRequest("fault", dict(payload), spec)
