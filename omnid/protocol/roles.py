"""Roles: what each DBC signal means to omnid, and the ``protocol`` config section.

A role value is ``"Message.Signal"``. Per-node roles put ``{n}`` (1..3) in the message name
(``MC{n}_Feedback.Current``); the all-in-one command puts it in the signal name
(``MC_CommandAll.TargetSpeed{n}``). An empty string omits an optional role. Pure module.

Each role is described once, as a field of :class:`ProtocolParams`: its default is the omnid.dbc
message of its kind (:data:`~omnid.protocol.frames.MESSAGE_KINDS`) plus a signal name, and its
value type comes from the typed frame; :data:`ROLES` is derived from those fields.
"""

from __future__ import annotations

import dataclasses
import math
import re
import typing
from dataclasses import dataclass

from omnid.errors import OmnidError
from omnid.profiles import PROFILES
from omnid.protocol.frames import MESSAGE_KINDS, FrameKind
from omnid.schema import ParameterError, check_fields, param


class ProtocolError(OmnidError, ValueError):
    """The DBC or the role mapping cannot be compiled, or a frame kind is not in the protocol."""


class RoleError(ParameterError, ProtocolError):
    """A role of the mapping does not fit the DBC; ``key`` is the config key of the role."""


@dataclass(frozen=True, slots=True)
class Role:
    """Meaning of one role: its frame kind and typed-frame field, value type and unit."""

    name: str  #: config key in section ``protocol`` and key of a mapping dict
    kind: FrameKind
    attr: str  #: field of the typed frame
    unit: str  #: canonical unit of the typed-frame field ("" for dimensionless)
    is_int: bool  #: typed value is an int (signal must have scale 1, offset 0)
    wraps: bool = False  #: encode wraps modulo the signal width instead of saturating
    per_signal_node: bool = False  #: ``{n}`` sits in the signal name (CommandAll speeds)
    required: bool = False  #: must be mapped whenever its kind is (a defining signal)


@dataclass(frozen=True, slots=True)
class _RoleSpec:
    """What a :class:`ProtocolParams` field says about its role (the rest is derived)."""

    kind: FrameKind
    attr: str
    unit: str
    wraps: bool
    required: bool


#: Factor from a DBC unit to the role's canonical unit. A quantity signal with no unit is
#: taken to be in the canonical unit; an unknown unit is an error.
UNIT_FACTORS: dict[str, dict[str, float]] = {
    "rpm": {"rpm": 1.0, "1/min": 1.0, "min-1": 1.0, "rps": 60.0, "rad/s": 30.0 / math.pi},
    "A": {"A": 1.0, "mA": 1e-3},
    "V": {"V": 1.0, "mV": 1e-3},
    "degC": {"degC": 1.0, "°C": 1.0, "C": 1.0, "deg C": 1.0, "degreesC": 1.0},
    "counts": {"counts": 1.0, "count": 1.0, "cnt": 1.0, "ticks": 1.0, "inc": 1.0},
    "ms": {"ms": 1.0, "s": 1000.0, "us": 1e-3},
}

#: Metadata key of a :class:`ProtocolParams` field holding its :class:`_RoleSpec`.
_ROLE_KEY = "role"
# short kind names for the role fields below (deleted after ROLES is built)
C, CA, FB, ST = FrameKind.COMMAND, FrameKind.COMMAND_ALL, FrameKind.FEEDBACK, FrameKind.STATUS
RQ, RS, HB, SY = FrameKind.REQUEST, FrameKind.RESPONSE, FrameKind.HEARTBEAT, FrameKind.SYNC
KC, KS, KH = FrameKind.KICK, FrameKind.KICKER_STATUS, FrameKind.KICKER_HEARTBEAT

_ROLE_TEXT = re.compile(r"^[A-Za-z_][A-Za-z0-9_{}]*(\.[A-Za-z_][A-Za-z0-9_{}]*)?$")


def _role(
    kind: FrameKind,
    attr: str,
    signal: str,
    doc: str,
    *,
    unit: str = "",
    wraps: bool = False,
    required: bool = False,
) -> str:
    """A role field: default ``Message.Signal`` of omnid.dbc, its doc, and what the role means."""
    message = MESSAGE_KINDS[kind].message
    default = f"{message}.{signal}" if signal else message
    meta = {
        **param(default, unit="-", doc=doc).metadata,
        _ROLE_KEY: _RoleSpec(kind, attr, unit, wraps, required),
    }
    return dataclasses.field(default=default, metadata=meta)


@dataclass(frozen=True)
class ProtocolParams:
    """The ``protocol`` config section: which DBC, the ID offset, and the role mapping."""

    profile: str = param(
        "dbc",
        unit="-",
        choices=PROFILES,
        doc="drive profile: dbc (the DBC and roles below) or cia402 (CANopen CiA 402 drives, "
        "section [cia402])",
    )
    dbc: str = param("", unit="-", doc="path of the DBC file; empty = the shipped omnid.dbc")
    id_offset: int = param(
        0,
        unit="-",
        ge=-0x1FFFFFFF,
        le=0x1FFFFFFF,
        doc="added to every frame ID of the DBC (e.g. 0x10 for a second robot on one bus)",
    )
    command_target_speed: str = _role(
        C, "target_motor_rpm", "TargetSpeed", "per-node set speed, rpm", unit="rpm", required=True
    )
    command_mode: str = _role(C, "mode", "Mode", "per-node mode (0 off, 1 speed, 2 brake)")
    command_counter: str = _role(
        C, "counter", "Counter", "per-node rolling command counter", wraps=True
    )
    command_all_target_speed: str = _role(
        CA,
        "target_motor_rpm",
        "TargetSpeed{n}",
        "set speed of node n in the all-nodes command, rpm",
        unit="rpm",
        required=True,
    )
    command_all_mode: str = _role(CA, "mode", "Mode", "mode in the all-nodes command")
    command_all_counter: str = _role(
        CA, "counter", "Counter", "counter in the all-nodes command", wraps=True
    )
    feedback_encoder_count: str = _role(
        FB, "encoder_count", "EncoderCount", "encoder count", unit="counts", wraps=True
    )
    feedback_actual_speed: str = _role(
        FB, "actual_speed_rpm", "ActualSpeed", "measured motor speed, rpm", unit="rpm"
    )
    feedback_current: str = _role(FB, "current_a", "Current", "motor current, A or mA", unit="A")
    status_state: str = _role(ST, "state", "State", "controller state")
    status_errors: str = _role(ST, "errors", "Errors", "error bit flags")
    status_voltage: str = _role(ST, "voltage_v", "Voltage", "terminal voltage, V or mV", unit="V")
    status_supply_voltage: str = _role(
        ST, "supply_voltage_v", "SupplyVoltage", "supply voltage, V or mV", unit="V"
    )
    status_temperature: str = _role(
        ST, "temperature_c", "Temperature", "temperature, degC", unit="degC"
    )
    status_last_counter: str = _role(
        ST, "last_counter", "LastCounter", "last command counter", wraps=True
    )
    request_op: str = _role(RQ, "op", "Op", "request opcode", required=True)
    request_index: str = _role(RQ, "index", "Index", "request parameter index", required=True)
    request_value: str = _role(RQ, "value", "Value", "request value", required=True)
    response_op: str = _role(RS, "op", "Op", "response opcode", required=True)
    response_index: str = _role(RS, "index", "Index", "response parameter index", required=True)
    response_error_code: str = _role(RS, "error_code", "ErrorCode", "response error code")
    response_value: str = _role(RS, "value", "Value", "response value", required=True)
    heartbeat_state: str = _role(HB, "state", "State", "heartbeat state", required=True)
    sync_counter: str = _role(
        SY,
        "counter",
        "Counter",
        "Sync counter; a bare message name maps a Sync without counter",
        wraps=True,
    )
    kick_pulse: str = _role(
        KC, "pulse_ms", "PulseDuration", "kicker: pulse length, ms", unit="ms", required=True
    )
    kick_mode: str = _role(KC, "mode", "Mode", "kicker: 0 none, 1 flat, 2 chip", required=True)
    kick_charge: str = _role(KC, "charge", "Charge", "kicker: charger on (1) or off (0)")
    kick_clear_errors: str = _role(KC, "clear_errors", "ClearErrors", "kicker: 1 clears flags")
    kick_counter: str = _role(KC, "counter", "Counter", "kicker: rolling counter", wraps=True)
    kicker_status_voltage: str = _role(
        KS, "voltage_v", "CapVoltage", "kicker: capacitor voltage, V", unit="V", required=True
    )
    kicker_status_charging: str = _role(KS, "charging", "Charging", "kicker: charger running")
    kicker_status_ready: str = _role(KS, "ready", "Ready", "kicker: charged enough to kick")
    kicker_status_ball: str = _role(
        KS, "ball_detected", "BallDetected", "kicker: light barrier (ball on the plate)"
    )
    kicker_status_kick_count: str = _role(
        KS, "kick_count", "KickCount", "kicker: kicks fired", wraps=True
    )
    kicker_status_errors: str = _role(KS, "errors", "Errors", "kicker: error bit flags")
    kicker_status_last_counter: str = _role(
        KS, "last_counter", "LastCounter", "kicker: last command counter", wraps=True
    )
    kicker_heartbeat_state: str = _role(
        KH, "state", "State", "kicker: heartbeat state", required=True
    )

    def roles(self) -> dict[str, str]:
        """The role mapping: role name -> ``Message.Signal`` (omitted roles left out)."""
        return {r.name: getattr(self, r.name) for r in ROLES if getattr(self, r.name)}

    def validate(self) -> None:
        """Check field types and the syntax of every role (the DBC is checked at compile)."""
        check_fields(self, "protocol")
        for name, text in self.roles().items():
            check_role_text(name, text)


def _derive_roles() -> tuple[Role, ...]:
    """The roles of the :class:`ProtocolParams` fields; value type from the typed frame."""
    roles = []
    for f in dataclasses.fields(ProtocolParams):
        spec = f.metadata.get(_ROLE_KEY)
        if spec is None:
            continue
        hint = typing.get_type_hints(MESSAGE_KINDS[spec.kind].frame_class)[spec.attr]
        is_int = hint is int or int in typing.get_args(hint)  # int or int | None
        per_signal_node = typing.get_origin(hint) is tuple  # one value per node
        args = (spec.kind, spec.attr, spec.unit, is_int, spec.wraps, per_signal_node)
        roles.append(Role(f.name, *args, required=spec.required))
    return tuple(roles)


ROLES: tuple[Role, ...] = _derive_roles()
ROLE_BY_NAME: dict[str, Role] = {r.name: r for r in ROLES}
del C, CA, FB, ST, RQ, RS, HB, SY, KC, KS, KH


def check_role_text(name: str, text: str) -> None:
    """Raise :class:`RoleError` if ``text`` is not a well-formed value for role ``name``."""
    role = ROLE_BY_NAME.get(name)
    key = f"protocol.{name}"
    if role is None:
        raise RoleError(key, text, "a role, one of " + ", ".join(ROLE_BY_NAME))
    if not isinstance(text, str) or not _ROLE_TEXT.match(text):
        raise RoleError(key, text, '"Message.Signal" (DBC names) or "" to omit the role')
    message, _, signal = text.partition(".")
    kind = MESSAGE_KINDS[role.kind]
    if not signal and not kind.allow_empty:
        bare = ", ".join(r.name for r in ROLES if MESSAGE_KINDS[r.kind].allow_empty)
        raise RoleError(key, text, f'"Message.Signal"; only {bare} may be a bare message')
    per_node = kind.per_node
    if per_node and "{n}" not in message:
        raise RoleError(key, text, "a per-node role: put {n} (1..3) in the message name")
    if not per_node and "{n}" in message:
        raise RoleError(key, text, "a message shared by all nodes: no {n} in the message name")
    if "{n}" in signal and not (per_node or role.per_signal_node):
        raise RoleError(key, text, "a shared signal: no {n} in the signal name")
    if role.per_signal_node and "{n}" not in signal:
        raise RoleError(key, text, "one signal per node: put {n} (1..3) in the signal name")


def default_roles() -> dict[str, str]:
    """The role mapping of the shipped omnid.dbc."""
    return ProtocolParams().roles()
