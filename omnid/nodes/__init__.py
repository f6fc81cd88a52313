"""Emulated motor-controller firmware: state machine, parameters, error flags; ``NodeBank``."""

from omnid.nodes.bank_base import FaultKind
from omnid.nodes.dbc.bank import NodeBank
from omnid.nodes.dbc.node import Node
from omnid.nodes.dbc.state import (
    LATCHED_FLAGS,
    TRANSITIONS,
    ErrorFlag,
    NodeEvent,
    NodeState,
    next_state,
)
from omnid.nodes.drive_view import DriveView
from omnid.nodes.event_log import FirmwareEvent
from omnid.nodes.firmware_params import FirmwareParams
from omnid.nodes.units import wrap_int32

__all__ = [
    "LATCHED_FLAGS",
    "TRANSITIONS",
    "DriveView",
    "ErrorFlag",
    "FaultKind",
    "FirmwareEvent",
    "FirmwareParams",
    "Node",
    "NodeBank",
    "NodeEvent",
    "NodeState",
    "next_state",
    "wrap_int32",
]
