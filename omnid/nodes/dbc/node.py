"""One emulated motor-controller node: state machine, error flags, parameters and schedule.

A node never builds CAN bytes: it answers in typed values and :class:`~omnid.nodes.NodeBank`
encodes them with the protocol. Time is simulation time in seconds, passed in by the caller.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from omnid.nodes.dbc.parameter_table import (
    ERROR_FLAGS_INDEX,
    PARAMETERS,
    ParameterWriteError,
    replaced,
)
from omnid.nodes.dbc.state import LATCHED_FLAGS, ErrorFlag, NodeEvent, NodeState, next_state
from omnid.nodes.drive_view import DriveView
from omnid.nodes.firmware_params import FirmwareParams
from omnid.nodes.units import RADPS_TO_RPM, RPM_TO_RADPS, wrap_int32
from omnid.physics import MODE_BRAKE, MODE_FREE, MODE_SPEED
from omnid.protocol.fastpath import frame_builder
from omnid.protocol.frames import ErrorCode, Feedback, Mode, Op

if TYPE_CHECKING:
    from omnid.physics.params import ControllerParams

#: Tolerance of deadline comparisons, s (simulation times are sums of float periods).
EPS_S = 1e-9
#: Modulus of the rolling command counter of the default protocol (uint8).
DEFAULT_COUNTER_MODULUS = 256

#: (t_s, node, kind, detail) -> None
EventSink = Callable[[float, int, str, str], None]

#: Command mode on the wire -> bridge mode of the physics (two numberings, kept apart).
BRIDGE_MODE: dict[int, int] = {
    int(Mode.DISABLE): MODE_FREE,
    int(Mode.SPEED): MODE_SPEED,
    int(Mode.BRAKE): MODE_BRAKE,
}
_new_feedback = frame_builder(Feedback)  # positional, skips the frozen __init__ (every tick)


class Deadline:
    """Due at ``start_s + k * period_s`` (k = 1, 2, ...); missed deadlines are not made up."""

    __slots__ = ("period_s", "start_s", "next_s")

    def __init__(self, period_s: float, start_s: float) -> None:
        self.period_s = period_s
        self.start_s = start_s
        self.next_s = start_s + period_s

    def due(self, t_s: float) -> bool:
        """True once per deadline reached by ``t_s``; then the next deadline after ``t_s``."""
        if t_s + EPS_S < self.next_s:
            return False
        k = math.floor((t_s - self.start_s) / self.period_s + 1e-6) + 1
        self.next_s = self.start_s + k * self.period_s
        return True


class Node:
    """Firmware of node ``number`` (1..3), driving wheel ``number - 1`` through ``view``."""

    def __init__(
        self,
        number: int,
        view: DriveView,
        firmware: FirmwareParams,
        controller: ControllerParams,
        emit: EventSink,
    ) -> None:
        self.number = number
        self.wheel = number - 1
        self.view = view
        self.firmware = firmware
        self.controller = controller
        self._emit = emit
        self._state = NodeState.BOOT
        self.latched = ErrorFlag(0)
        self.timed_out = False
        self.controller_fault = False
        self.last_counter: int | None = None
        self.last_command_s = 0.0
        self.mode = int(Mode.DISABLE)
        self.target_radps = 0.0
        self.now_s = 0.0
        self._encoder_offset = 0
        self.feedback_due = Deadline(firmware.feedback_period_s, 0.0)
        self.status_due = Deadline(firmware.status_period_s, 0.0)
        self.heartbeat_due = Deadline(firmware.heartbeat_period_s, 0.0)

    @property
    def state(self) -> NodeState:
        """Current state; changed only by events through the transition table."""
        return self._state

    # lifecycle ----------------------------------------------------------------------------
    def boot(self, t_s: float) -> None:
        """Load the configured gains, free-wheel, zero the encoder, start the schedule."""
        self.now_s = t_s
        w, view = self.wheel, self.view
        for name in ("kp", "ki", "kd"):
            view.set_gain(w, name, float(getattr(self.controller, name)))
        view.set_current_limit_a(w, float(self.controller.current_limit_a))
        self._apply_drive()
        self._encoder_offset = view.encoder_count(w)
        self.feedback_due = Deadline(self.firmware.feedback_period_s, t_s)
        self.status_due = Deadline(self.firmware.status_period_s, t_s)
        self.heartbeat_due = Deadline(self.firmware.heartbeat_period_s, t_s)
        self._event(t_s, NodeEvent.BOOTED, "boot heartbeat sent")

    def _event(self, t_s: float, event: NodeEvent, why: str) -> None:
        new = next_state(self._state, event)
        if new is not self._state:
            old, self._state = self._state, new
            self._apply_drive()
            self._emit(t_s, self.number, "state", f"{old.name} -> {new.name}: {why}")

    def _apply_drive(self) -> None:
        """Write the set point the state allows: only ENABLED drives; else free-wheel."""
        w, view = self.wheel, self.view
        if self.state is NodeState.ENABLED:
            view.set_mode(w, BRIDGE_MODE[self.mode])
            view.set_target_motor_radps(w, self.target_radps if self.mode == Mode.SPEED else 0.0)
        else:
            view.set_mode(w, MODE_FREE)
            view.set_target_motor_radps(w, 0.0)

    # commands -----------------------------------------------------------------------------
    def command(
        self,
        t_s: float,
        target_rpm: float,
        mode: int,
        counter: int | None,
        counter_modulus: int = DEFAULT_COUNTER_MODULUS,
    ) -> str | None:
        """Apply a set point; returns None, ``"counter_gap"`` or the reason it was refused."""
        self.now_s = t_s
        if mode not in BRIDGE_MODE:
            self.flag_bad(t_s, f"command mode {mode} unknown")
            return "command_bad_mode"
        radps = float(target_rpm) * RPM_TO_RADPS
        if not math.isfinite(radps) or abs(radps) > self.firmware.max_target_motor_radps:
            self.flag_bad(t_s, f"command speed {target_rpm} rpm out of range")
            return "command_speed_out_of_range"
        gap = False
        if counter is not None:
            last = self.last_counter
            gap = last is not None and counter != (last + 1) % counter_modulus
            if gap:
                self._latch(t_s, ErrorFlag.COUNTER_GAP, f"counter {counter} after {last}")
            self.last_counter = counter
        self.last_command_s = t_s
        self.timed_out = False
        self.mode, self.target_radps = int(mode), radps
        event = NodeEvent.DISABLE if mode == Mode.DISABLE else NodeEvent.ENABLE
        self._event(t_s, event, f"command mode {mode}")
        self._apply_drive()
        return "counter_gap" if gap else None

    # flags and faults ---------------------------------------------------------------------
    def _latch(self, t_s: float, flag: ErrorFlag, detail: str) -> None:
        if not self.latched & flag:
            self.latched |= flag
            self._emit(t_s, self.number, "flag", f"{flag.name} latched: {detail}")

    def flag_bad(self, t_s: float, detail: str) -> None:
        """Latch the bad-frame flag (a frame addressed to this node was refused)."""
        self._latch(t_s, ErrorFlag.BAD_FRAME, detail)

    def overtemperature(self) -> bool:
        """Whether the winding is at or above the firmware's trip temperature."""
        return self.view.temperature_c(self.wheel) >= self.view.temperature_limit_c()

    def fault_cause(self) -> str | None:
        """Why the node must be in FAULT now, or None."""
        if self.controller_fault:
            return "controller fault (injected)"
        if self.overtemperature():
            temp = self.view.temperature_c(self.wheel)
            return f"overtemperature {temp:.1f} degC >= {self.view.temperature_limit_c():g}"
        return None

    def check(self, t_s: float, temperature_c: float, limit_c: float) -> str | None:
        """Per-tick supervision: command timeout and fault causes; returns what happened.

        The caller passes the winding temperature and trip point read once for all nodes.
        """
        self.now_s = t_s
        state = self._state
        if (
            state is NodeState.ENABLED
            and t_s - self.last_command_s > self.firmware.command_timeout_s + EPS_S
        ):
            self.timed_out = True
            self._event(t_s, NodeEvent.TIMEOUT, "command timeout")
            return "timeouts"
        if state is not NodeState.FAULT and (self.controller_fault or temperature_c >= limit_c):
            cause = self.fault_cause() or f"overtemperature {temperature_c:.1f} degC"
            self._event(t_s, NodeEvent.FAULT, cause)
            self._emit(t_s, self.number, "fault", cause)
            return "faults"
        return None

    def errors(self) -> int:
        """The Status ``Errors`` byte: latched flags plus the live conditions."""
        w, view = self.wheel, self.view
        flags = self.latched
        if self.timed_out:
            flags |= ErrorFlag.COMMAND_TIMEOUT
        if view.current_limited(w):
            flags |= ErrorFlag.CURRENT_LIMIT
        if view.voltage_saturated(w):
            flags |= ErrorFlag.VOLTAGE_SATURATED
        if self.overtemperature():
            flags |= ErrorFlag.OVERTEMPERATURE
        if view.encoder_stuck(w):
            flags |= ErrorFlag.ENCODER_FAULT
        return int(flags)

    def clear_errors(self) -> None:
        """Host clear (0 written to 0x20): drop latched flags; leave FAULT if no cause is left."""
        t_s = self.now_s
        self.latched &= ~LATCHED_FLAGS
        self._emit(t_s, self.number, "clear", "error flags cleared")
        if self.state is NodeState.FAULT:
            cause = self.fault_cause()
            if cause is None:
                self._event(t_s, NodeEvent.CLEAR, "error flags cleared")
            else:
                self._emit(t_s, self.number, "fault", f"stays in FAULT: {cause}")

    # measurements -------------------------------------------------------------------------
    def encoder_count(self) -> int:
        """The firmware's int32 encoder register (zero at boot, wraps)."""
        return wrap_int32(self.view.encoder_count(self.wheel) - self._encoder_offset)

    def feedback(self, counts: int, measured_radps: float, current_a: float) -> Feedback:
        """The Feedback frame from the wheel's physics encoder count, measured speed, current."""
        return _new_feedback(
            self.number,
            wrap_int32(counts - self._encoder_offset),
            measured_radps * RADPS_TO_RPM,
            current_a,
        )

    # parameters ---------------------------------------------------------------------------
    def controller_value(self, name: str) -> float:
        """Current value of a controller setting as the physics uses it."""
        if name == "current_limit_a":
            return self.view.current_limit_a(self.wheel)
        return self.view.gain(self.wheel, name)

    def set_controller_field(self, name: str, value: float) -> None:
        """Validate and apply a gain or the current limit."""
        self.controller = replaced(self.controller, name, value)
        if name == "current_limit_a":
            self.view.set_current_limit_a(self.wheel, value)
        else:
            self.view.set_gain(self.wheel, name, value)

    def set_firmware_field(self, name: str, value: float) -> None:
        """Validate and apply a firmware setting; a new period restarts its schedule now.

        Times are kept in whole microseconds (the firmware timer), so a float32 0.002 is 2 ms.
        """
        if name.endswith("_s") and math.isfinite(value):
            value = round(value * 1e6) / 1e6
        new = replaced(self.firmware, name, value)
        rate_hz = self.controller.rate_hz
        if name == "feedback_period_s" and value * rate_hz < 1.0 - 1e-9:
            raise ParameterWriteError(
                ErrorCode.OUT_OF_RANGE, f"feedback period below the controller period 1/{rate_hz}"
            )
        self.firmware = new
        if name == "feedback_period_s":
            self.feedback_due = Deadline(value, self.now_s)
        elif name == "status_period_s":
            self.status_due = Deadline(value, self.now_s)

    def request(self, t_s: float, op: int, index: int, value: float) -> tuple[int, int, float]:
        """Serve a parameter request: (response op, error code, value)."""
        self.now_s = t_s
        entry = PARAMETERS.get(index)
        if op not in (Op.READ, Op.WRITE):
            return self._refuse(t_s, ErrorCode.UNKNOWN_OP, f"request op 0x{op:02x}")
        if entry is None:
            return self._refuse(t_s, ErrorCode.UNKNOWN_INDEX, f"request index 0x{index:02x}")
        if op == Op.READ:
            return int(Op.READ_OK), int(ErrorCode.OK), float(entry.read(self))
        if entry.write is None:
            return self._refuse(t_s, ErrorCode.READ_ONLY, f"write to read-only {entry.name}")
        try:
            entry.write(self, value)
        except ParameterWriteError as exc:
            return self._refuse(t_s, exc.code, f"write {entry.name}: {exc}")
        stored = value if index == ERROR_FLAGS_INDEX else float(entry.read(self))
        self._emit(t_s, self.number, "param", f"{entry.name} = {stored:g}")
        return int(Op.WRITE_OK), int(ErrorCode.OK), stored

    def _refuse(self, t_s: float, code: ErrorCode, detail: str) -> tuple[int, int, float]:
        self.flag_bad(t_s, detail)
        return int(Op.ERROR), int(code), 0.0
