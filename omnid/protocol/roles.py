"""Roles: what each DBC signal means to omnid, and the ``protocol`` config section.

A role value is ``"Message.Signal"``. Per-node roles put ``{n}`` (1..3) in the message name
(``MC{n}_Feedback.Current``); the all-in-one command puts it in the signal name
(``MC_CommandAll.TargetSpeed{n}``). An empty string omits an optional role. Pure module.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass

from omnid.protocol.frames import FrameKind
from omnid.schema import ParameterError, check_fields, param


class ProtocolError(ValueError):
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


ROLES: tuple[Role, ...] = (
    Role("command_target_speed", FrameKind.COMMAND, "target_motor_rpm", "rpm", False),
    Role("command_mode", FrameKind.COMMAND, "mode", "", True),
    Role("command_counter", FrameKind.COMMAND, "counter", "", True, wraps=True),
    Role(
        "command_all_target_speed",
        FrameKind.COMMAND_ALL,
        "target_motor_rpm",
        "rpm",
        False,
        per_signal_node=True,
    ),
    Role("command_all_mode", FrameKind.COMMAND_ALL, "mode", "", True),
    Role("command_all_counter", FrameKind.COMMAND_ALL, "counter", "", True, wraps=True),
    Role("feedback_encoder_count", FrameKind.FEEDBACK, "encoder_count", "counts", True, wraps=True),
    Role("feedback_actual_speed", FrameKind.FEEDBACK, "actual_speed_rpm", "rpm", False),
    Role("feedback_current", FrameKind.FEEDBACK, "current_a", "A", False),
    Role("status_state", FrameKind.STATUS, "state", "", True),
    Role("status_errors", FrameKind.STATUS, "errors", "", True),
    Role("status_voltage", FrameKind.STATUS, "voltage_v", "V", False),
    Role("status_supply_voltage", FrameKind.STATUS, "supply_voltage_v", "V", False),
    Role("status_temperature", FrameKind.STATUS, "temperature_c", "degC", False),
    Role("status_last_counter", FrameKind.STATUS, "last_counter", "", True, wraps=True),
    Role("request_op", FrameKind.REQUEST, "op", "", True),
    Role("request_index", FrameKind.REQUEST, "index", "", True),
    Role("request_value", FrameKind.REQUEST, "value", "", False),
    Role("response_op", FrameKind.RESPONSE, "op", "", True),
    Role("response_index", FrameKind.RESPONSE, "index", "", True),
    Role("response_error_code", FrameKind.RESPONSE, "error_code", "", True),
    Role("response_value", FrameKind.RESPONSE, "value", "", False),
    Role("heartbeat_state", FrameKind.HEARTBEAT, "state", "", True),
    Role("sync_counter", FrameKind.SYNC, "counter", "", True, wraps=True),
)
ROLE_BY_NAME: dict[str, Role] = {r.name: r for r in ROLES}

#: Roles that must be mapped whenever their frame kind is (the kind's defining signals).
REQUIRED_IF_KIND: dict[FrameKind, tuple[str, ...]] = {
    FrameKind.COMMAND: ("command_target_speed",),
    FrameKind.COMMAND_ALL: ("command_all_target_speed",),
    FrameKind.REQUEST: ("request_op", "request_index", "request_value"),
    FrameKind.RESPONSE: ("response_op", "response_index", "response_value"),
    FrameKind.HEARTBEAT: ("heartbeat_state",),
}

#: Factor from a DBC unit to the role's canonical unit. A quantity signal with no unit is
#: taken to be in the canonical unit; an unknown unit is an error.
UNIT_FACTORS: dict[str, dict[str, float]] = {
    "rpm": {"rpm": 1.0, "1/min": 1.0, "min-1": 1.0, "rps": 60.0, "rad/s": 30.0 / math.pi},
    "A": {"A": 1.0, "mA": 1e-3},
    "V": {"V": 1.0, "mV": 1e-3},
    "degC": {"degC": 1.0, "°C": 1.0, "C": 1.0, "deg C": 1.0, "degreesC": 1.0},
    "counts": {"counts": 1.0, "count": 1.0, "cnt": 1.0, "ticks": 1.0, "inc": 1.0},
}

_ROLE_TEXT = re.compile(r"^[A-Za-z_][A-Za-z0-9_{}]*(\.[A-Za-z_][A-Za-z0-9_{}]*)?$")


def _role(default: str, doc: str) -> str:
    return param(default, unit="-", doc=doc)  # type: ignore[no-any-return]


@dataclass(frozen=True)
class ProtocolParams:
    """The ``protocol`` config section: which DBC, the ID offset, and the role mapping."""

    dbc: str = param("", unit="-", doc="path of the DBC file; empty = the shipped omnid.dbc")
    id_offset: int = param(
        0,
        unit="-",
        ge=-0x1FFFFFFF,
        le=0x1FFFFFFF,
        doc="added to every frame ID of the DBC (e.g. 0x10 for a second robot on one bus)",
    )
    command_target_speed: str = _role("MC{n}_Command.TargetSpeed", "per-node set speed, rpm")
    command_mode: str = _role("MC{n}_Command.Mode", "per-node mode (0 off, 1 speed, 2 brake)")
    command_counter: str = _role("MC{n}_Command.Counter", "per-node rolling command counter")
    command_all_target_speed: str = _role(
        "MC_CommandAll.TargetSpeed{n}", "set speed of node n in the all-nodes command, rpm"
    )
    command_all_mode: str = _role("MC_CommandAll.Mode", "mode in the all-nodes command")
    command_all_counter: str = _role("MC_CommandAll.Counter", "counter in the all-nodes command")
    feedback_encoder_count: str = _role("MC{n}_Feedback.EncoderCount", "encoder count")
    feedback_actual_speed: str = _role("MC{n}_Feedback.ActualSpeed", "measured motor speed, rpm")
    feedback_current: str = _role("MC{n}_Feedback.Current", "motor current, A or mA")
    status_state: str = _role("MC{n}_Status.State", "controller state")
    status_errors: str = _role("MC{n}_Status.Errors", "error bit flags")
    status_voltage: str = _role("MC{n}_Status.Voltage", "terminal voltage, V or mV")
    status_supply_voltage: str = _role("MC{n}_Status.SupplyVoltage", "supply voltage, V or mV")
    status_temperature: str = _role("MC{n}_Status.Temperature", "temperature, degC")
    status_last_counter: str = _role("MC{n}_Status.LastCounter", "last command counter")
    request_op: str = _role("MC{n}_Request.Op", "request opcode")
    request_index: str = _role("MC{n}_Request.Index", "request parameter index")
    request_value: str = _role("MC{n}_Request.Value", "request value")
    response_op: str = _role("MC{n}_Response.Op", "response opcode")
    response_index: str = _role("MC{n}_Response.Index", "response parameter index")
    response_error_code: str = _role("MC{n}_Response.ErrorCode", "response error code")
    response_value: str = _role("MC{n}_Response.Value", "response value")
    heartbeat_state: str = _role("MC{n}_Heartbeat.State", "heartbeat state")
    sync_counter: str = _role(
        "Sync.Counter", "Sync counter; a bare message name maps a Sync without counter"
    )

    def roles(self) -> dict[str, str]:
        """The role mapping: role name -> ``Message.Signal`` (omitted roles left out)."""
        return {r.name: getattr(self, r.name) for r in ROLES if getattr(self, r.name)}

    def validate(self) -> None:
        """Check field types and the syntax of every role (the DBC is checked at compile)."""
        check_fields(self, "protocol")
        for name, text in self.roles().items():
            check_role_text(name, text)


def check_role_text(name: str, text: str) -> None:
    """Raise :class:`RoleError` if ``text`` is not a well-formed value for role ``name``."""
    role = ROLE_BY_NAME.get(name)
    key = f"protocol.{name}"
    if role is None:
        raise RoleError(key, text, "a role, one of " + ", ".join(ROLE_BY_NAME))
    if not isinstance(text, str) or not _ROLE_TEXT.match(text):
        raise RoleError(key, text, '"Message.Signal" (DBC names) or "" to omit the role')
    message, _, signal = text.partition(".")
    if not signal and role.kind is not FrameKind.SYNC:
        raise RoleError(key, text, '"Message.Signal"; only sync_counter may be a bare message')
    per_node = role.kind not in (FrameKind.COMMAND_ALL, FrameKind.SYNC)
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


def role_fields() -> tuple[str, ...]:
    """Names of the role fields of :class:`ProtocolParams`."""
    return tuple(f.name for f in dataclasses.fields(ProtocolParams) if f.name in ROLE_BY_NAME)
