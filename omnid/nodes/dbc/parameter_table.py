"""The parameter index table served over Request/Response.

Writable entries change a field of the node's own copy of a parameter dataclass; the new
dataclass is validated with the same rules as the config file (``validate()``), so a value
the config would refuse is refused on the bus too (error code 3).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, TypeVar

from omnid.errors import OmnidError
from omnid.protocol.frames import ErrorCode

if TYPE_CHECKING:
    from omnid.nodes.dbc.node import Node

#: Index of the error flags; writing 0 clears them and leaves FAULT.
ERROR_FLAGS_INDEX = 0x20


class ParameterWriteError(OmnidError, ValueError):
    """A write was refused; ``code`` is the Response error code."""

    def __init__(self, code: ErrorCode, message: str) -> None:
        super().__init__(message)
        self.code = code


@dataclass(frozen=True)
class ParamEntry:
    """One index: a name for logs, a reader and, when writable, a writer."""

    index: int
    name: str
    read: Callable[[Node], float]
    write: Callable[[Node, float], None] | None = None


def _controller_field(name: str) -> tuple[Callable[[Node], float], Callable[[Node, float], None]]:
    def read(node: Node) -> float:
        return node.controller_value(name)

    def write(node: Node, value: float) -> None:
        node.set_controller_field(name, value)

    return read, write


def _firmware_field(name: str) -> tuple[Callable[[Node], float], Callable[[Node, float], None]]:
    def read(node: Node) -> float:
        return float(getattr(node.firmware, name))

    def write(node: Node, value: float) -> None:
        node.set_firmware_field(name, value)

    return read, write


def _write_error_flags(node: Node, value: float) -> None:
    if value != 0.0:
        raise ParameterWriteError(ErrorCode.OUT_OF_RANGE, "only 0 may be written to 0x20")
    node.clear_errors()


def _table() -> dict[int, ParamEntry]:
    writable = [
        (0x01, "kp", _controller_field("kp")),
        (0x02, "ki", _controller_field("ki")),
        (0x03, "kd", _controller_field("kd")),
        (0x04, "current_limit_a", _controller_field("current_limit_a")),
        (0x05, "command_timeout_s", _firmware_field("command_timeout_s")),
        (0x06, "feedback_period_s", _firmware_field("feedback_period_s")),
        (0x07, "status_period_s", _firmware_field("status_period_s")),
    ]
    entries = [ParamEntry(i, n, r, w) for i, n, (r, w) in writable]
    entries += [
        ParamEntry(0x10, "motor_radps", lambda n: n.view.measured_motor_radps(n.wheel)),
        ParamEntry(0x11, "current_a", lambda n: n.view.current_a(n.wheel)),
        ParamEntry(0x12, "voltage_v", lambda n: n.view.voltage_v(n.wheel)),
        ParamEntry(0x13, "encoder_count", lambda n: float(n.encoder_count())),
        ParamEntry(0x14, "temperature_c", lambda n: n.view.temperature_c(n.wheel)),
        ParamEntry(
            ERROR_FLAGS_INDEX, "error_flags", lambda n: float(n.errors()), _write_error_flags
        ),
    ]
    return {e.index: e for e in entries}


#: index -> entry
PARAMETERS: dict[int, ParamEntry] = _table()


class _Validated(Protocol):
    def validate(self) -> None: ...


_P = TypeVar("_P", bound=_Validated)


def replaced(params: _P, name: str, value: float) -> _P:
    """``params`` with field ``name`` set to ``value``, validated like a config value.

    Raises :class:`ParameterWriteError` (out of range) when the value is not finite or the
    dataclass's ``validate()`` refuses it.
    """
    if not math.isfinite(value):
        raise ParameterWriteError(ErrorCode.OUT_OF_RANGE, f"{name} = {value}: not finite")
    new = dataclasses.replace(params, **{name: value})  # type: ignore[type-var]
    try:
        new.validate()
    except ValueError as exc:
        raise ParameterWriteError(ErrorCode.OUT_OF_RANGE, str(exc)) from exc
    return new
