"""CiA 402 device control: states, statusword bits, controlword commands, modes. Pure module."""

from __future__ import annotations

import enum


class DriveState(enum.Enum):
    """States of the CiA 402 power drive state machine."""

    NOT_READY_TO_SWITCH_ON = "not ready to switch on"
    SWITCH_ON_DISABLED = "switch on disabled"
    READY_TO_SWITCH_ON = "ready to switch on"
    SWITCHED_ON = "switched on"
    OPERATION_ENABLED = "operation enabled"
    QUICK_STOP_ACTIVE = "quick stop active"
    FAULT_REACTION_ACTIVE = "fault reaction active"
    FAULT = "fault"


#: statusword bits 0-3, 5, 6 of each state (CiA 402 table 30)
STATE_BITS: dict[DriveState, int] = {
    DriveState.NOT_READY_TO_SWITCH_ON: 0x0000,
    DriveState.SWITCH_ON_DISABLED: 0x0040,
    DriveState.READY_TO_SWITCH_ON: 0x0021,
    DriveState.SWITCHED_ON: 0x0023,
    DriveState.OPERATION_ENABLED: 0x0027,
    DriveState.QUICK_STOP_ACTIVE: 0x0007,
    DriveState.FAULT_REACTION_ACTIVE: 0x000F,
    DriveState.FAULT: 0x0008,
}


class Status(enum.IntFlag):
    """Statusword bits other than the state bits."""

    VOLTAGE_ENABLED = 1 << 4
    WARNING = 1 << 7
    REMOTE = 1 << 9
    TARGET_REACHED = 1 << 10
    INTERNAL_LIMIT = 1 << 11
    SPEED_ZERO = 1 << 12  #: pv: speed is zero; csv: the drive follows the target
    SET_POINT_ACK = 1 << 12  #: pp: set-point acknowledge; hm: homing attained; csp/ip: active
    FOLLOWING_ERROR = 1 << 13  #: pp, csp, ip: following error; hm: homing error


class Command(enum.Enum):
    """Device control commands decoded from controlword bits 0-3 and 7 (CiA 402 table 28)."""

    SHUTDOWN = "shutdown"
    SWITCH_ON = "switch on"  #: also "disable operation"
    ENABLE_OPERATION = "enable operation"  #: also "switch on + enable operation"
    DISABLE_VOLTAGE = "disable voltage"
    QUICK_STOP = "quick stop"
    NONE = "none"  #: fault reset bit set (handled on its rising edge) or no command


FAULT_RESET_BIT = 1 << 7
HALT_BIT = 1 << 8
#: controlword bits of the position modes (CiA 402 pp, hm, ip)
NEW_SET_POINT_BIT = 1 << 4  #: pp: new set-point (rising edge); hm: start homing; ip: enable
CHANGE_IMMEDIATELY_BIT = 1 << 5  #: pp: change set immediately
RELATIVE_BIT = 1 << 6  #: pp: target position relative


def command(controlword: int) -> Command:
    """The command of a controlword (bit 7 set: no device control command).

    >>> command(0x0006), command(0x000F), command(0x0002)
    (<Command.SHUTDOWN: 'shutdown'>, <Command.ENABLE_OPERATION: 'enable operation'>, \
<Command.QUICK_STOP: 'quick stop'>)
    """
    cw = controlword
    if cw & FAULT_RESET_BIT:
        return Command.NONE
    if cw & 0x02 == 0:
        return Command.DISABLE_VOLTAGE
    if cw & 0x06 == 0x02:
        return Command.QUICK_STOP
    if cw & 0x07 == 0x06:
        return Command.SHUTDOWN
    if cw & 0x0F == 0x07:
        return Command.SWITCH_ON
    return Command.ENABLE_OPERATION  # 0x0F


class OpMode(enum.IntEnum):
    """Modes of operation (0x6060) this drive implements."""

    PROFILE_POSITION = 1
    PROFILE_VELOCITY = 3
    PROFILE_TORQUE = 4
    HOMING = 6
    INTERPOLATED_POSITION = 7
    CYCLIC_SYNC_POSITION = 8
    CYCLIC_SYNC_VELOCITY = 9
    CYCLIC_SYNC_TORQUE = 10


#: modes closed by the drive's position loop
POSITION_MODES = frozenset(
    {
        OpMode.PROFILE_POSITION,
        OpMode.HOMING,
        OpMode.INTERPOLATED_POSITION,
        OpMode.CYCLIC_SYNC_POSITION,
    }
)


def mode_bit(mode: int) -> int:
    """The bit of mode ``mode`` in 0x6502 (CiA 402: bit ``mode - 1`` for modes 1..10).

    >>> hex(mode_bit(1)), hex(mode_bit(9)), mode_bit(0), mode_bit(-1)
    ('0x1', '0x100', 0, 0)
    """
    return 1 << (mode - 1) if 1 <= mode <= 16 else 0


#: quick stop option codes (0x605A) supported: 0 coast, 1/2 ramp then disable, 5/6 ramp and stay
QUICK_STOP_OPTIONS = (0, 1, 2, 5, 6)
