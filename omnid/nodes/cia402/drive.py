"""CiA 402 device control and the modes of one drive, over the physics DriveView.

The velocity modes are here; the position modes and homing are in
:mod:`~omnid.nodes.cia402.position` (called from :meth:`Drive.tick`, ``on_sync`` and
``write_controlword``).

The state machine is a transition table (:data:`TRANSITIONS`): (state, command) -> state.
Only OPERATION ENABLED and QUICK STOP ACTIVE (while it ramps down) power the bridge; every
other state leaves the wheel free (``MODE_FREE``), as a drive with its power stage off.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

from omnid.nodes.cia402.position import PositionModes
from omnid.nodes.cia402.torque import TORQUE_MODES, TorqueControl, demand_rpm_in_torque_mode
from omnid.nodes.drive_view import DriveView
from omnid.nodes.units import RADPS_TO_RPM, RPM_TO_RADPS
from omnid.physics import MODE_FREE, MODE_SPEED
from omnid.protocol.canopen.ds402 import (
    FAULT_RESET_BIT,
    HALT_BIT,
    POSITION_MODES,
    STATE_BITS,
    Command,
    DriveState,
    OpMode,
    Status,
    command,
)

D, C = DriveState, Command
#: (state, command) -> next state (CiA 402 transitions 2-12, 16); others keep the state.
TRANSITIONS: dict[tuple[DriveState, Command], DriveState] = {
    (D.SWITCH_ON_DISABLED, C.SHUTDOWN): D.READY_TO_SWITCH_ON,  # 2
    (D.READY_TO_SWITCH_ON, C.SWITCH_ON): D.SWITCHED_ON,  # 3
    (D.READY_TO_SWITCH_ON, C.ENABLE_OPERATION): D.OPERATION_ENABLED,  # 3 + 4
    (D.SWITCHED_ON, C.ENABLE_OPERATION): D.OPERATION_ENABLED,  # 4
    (D.OPERATION_ENABLED, C.SWITCH_ON): D.SWITCHED_ON,  # 5 (disable operation)
    (D.SWITCHED_ON, C.SHUTDOWN): D.READY_TO_SWITCH_ON,  # 6
    (D.READY_TO_SWITCH_ON, C.DISABLE_VOLTAGE): D.SWITCH_ON_DISABLED,  # 7
    (D.READY_TO_SWITCH_ON, C.QUICK_STOP): D.SWITCH_ON_DISABLED,  # 7
    (D.OPERATION_ENABLED, C.SHUTDOWN): D.READY_TO_SWITCH_ON,  # 8
    (D.OPERATION_ENABLED, C.DISABLE_VOLTAGE): D.SWITCH_ON_DISABLED,  # 9
    (D.SWITCHED_ON, C.DISABLE_VOLTAGE): D.SWITCH_ON_DISABLED,  # 10
    (D.SWITCHED_ON, C.QUICK_STOP): D.SWITCH_ON_DISABLED,  # 10
    (D.OPERATION_ENABLED, C.QUICK_STOP): D.QUICK_STOP_ACTIVE,  # 11
    (D.QUICK_STOP_ACTIVE, C.DISABLE_VOLTAGE): D.SWITCH_ON_DISABLED,  # 12
}
del D, C

#: states whose statusword has "voltage enabled"
_VOLTAGE_STATES = frozenset(
    {
        DriveState.READY_TO_SWITCH_ON,
        DriveState.SWITCHED_ON,
        DriveState.OPERATION_ENABLED,
        DriveState.QUICK_STOP_ACTIVE,
    }
)
_FAULTED = frozenset({DriveState.FAULT, DriveState.FAULT_REACTION_ACTIVE})

#: (old, new, why) -> None
StateSink = Callable[[DriveState, DriveState, str], None]


class Drive:
    """One wheel's CiA 402 drive: state, controlword, ramp, statusword bits.

    Velocities are rpm at the motor shaft (ints on the bus). The object values it uses
    (0x6040, 0x6060, 0x60FF, 0x6083-0x6085, 0x605A, 0x606D-0x6070, 0x607F) are passed in
    through :meth:`configure` and the setters; the node wires them to its object store.
    """

    def __init__(self, view: DriveView, wheel: int, max_rpm: float, on_state: StateSink) -> None:
        self.view = view
        self.wheel = wheel
        self.max_rpm = max_rpm  #: firmware limit (the physics max set speed)
        self._on_state = on_state
        self.state = DriveState.NOT_READY_TO_SWITCH_ON
        self.controlword = 0
        self.mode = int(OpMode.PROFILE_VELOCITY)
        self.target_rpm = 0
        self.demand_rpm = 0.0
        self.csv_target_rpm = 0
        self.profile_accel = 10000.0
        self.profile_decel = 10000.0
        self.quick_stop_decel = 50000.0
        self.max_profile_rpm = 12000.0
        self.quick_stop_option = 2
        self.window_rpm = 20
        self.window_time_s = 0.0
        self.threshold_rpm = 10
        self.threshold_time_s = 0.0
        self._in_window_since: float | None = None
        self._below_threshold_since: float | None = None
        self.target_reached = False
        self.speed_zero = True
        self.limited = False
        self.warning = False
        self.torque = TorqueControl(view, wheel)  #: tq / cst (omnid.nodes.cia402.torque)
        self.now_s = 0.0
        self.counts: Counter[str] = Counter()  #: refusals and events (the bank sums them)
        self.position = PositionModes(view, wheel, self.counts)  #: pp, csp, ip, hm

    # state -------------------------------------------------------------------------------
    def _go(self, new: DriveState, why: str) -> None:
        old = self.state
        if new is old:
            return
        self.state = new
        if new is DriveState.OPERATION_ENABLED and old is not DriveState.QUICK_STOP_ACTIVE:
            self.demand_rpm = self.view.measured_motor_radps(self.wheel) * RADPS_TO_RPM
        if new is DriveState.OPERATION_ENABLED:
            self.position.enable()
        elif old is DriveState.OPERATION_ENABLED:
            self.position.disable(faulted=new in _FAULTED)
        self._on_state(old, new, why)
        self._bridge()

    def _bridge(self) -> None:
        """Power the bridge only in operation enabled / an active quick stop ramp."""
        w, view = self.wheel, self.view
        if self.state is DriveState.OPERATION_ENABLED and self.mode in TORQUE_MODES:
            self.torque.engage()
        elif self.state in (DriveState.OPERATION_ENABLED, DriveState.QUICK_STOP_ACTIVE):
            self.torque.release()
            view.set_mode(w, MODE_SPEED)
            view.set_target_motor_radps(w, self.demand_rpm * RPM_TO_RADPS)
        else:
            self.torque.release()
            view.set_mode(w, MODE_FREE)
            view.set_target_motor_radps(w, 0.0)
            self.demand_rpm = 0.0

    def boot(self) -> None:
        """Power-on / NMT reset node: not ready to switch on, then switch on disabled."""
        self.state = DriveState.NOT_READY_TO_SWITCH_ON
        self.controlword = 0
        self.position.boot()
        self._bridge()
        self._go(DriveState.SWITCH_ON_DISABLED, "initialised")

    def write_controlword(self, cw: int, fault_cleared: Callable[[], bool]) -> None:
        """A new controlword (SDO or RPDO): state transition, then the mode's bits 4-6."""
        old = self.controlword
        self._device_control(cw, fault_cleared)
        enabled = self.state is DriveState.OPERATION_ENABLED
        self.position.write_controlword(old, cw, self.mode, enabled)

    def _device_control(self, cw: int, fault_cleared: Callable[[], bool]) -> None:
        """State transition of a controlword, fault reset on bit 7's edge."""
        rising = cw & FAULT_RESET_BIT and not self.controlword & FAULT_RESET_BIT
        self.controlword = cw
        if self.state is DriveState.FAULT:
            if rising and fault_cleared():
                self._go(DriveState.SWITCH_ON_DISABLED, "fault reset")
            return
        cmd = command(cw)
        if self.state is DriveState.QUICK_STOP_ACTIVE and cmd is Command.ENABLE_OPERATION:
            if self.quick_stop_option >= 5:
                self._go(DriveState.OPERATION_ENABLED, "enable operation")  # 16
            return
        new = TRANSITIONS.get((self.state, cmd))
        if new is not None:
            self._go(new, cmd.value)

    def fault(self, why: str) -> None:
        """A fault: fault reaction active (the bridge opens at once), then fault."""
        if self.state in _FAULTED:
            return
        self._go(DriveState.FAULT_REACTION_ACTIVE, why)
        self._go(DriveState.FAULT, why)

    def quick_stop(self, why: str) -> None:
        """A quick stop the node commands (0x6007 option 3, a consumed EMCY): from operation
        enabled to quick stop active, which ramps as 0x605A says."""
        if self.state is DriveState.OPERATION_ENABLED:
            self._go(DriveState.QUICK_STOP_ACTIVE, why)

    def disable(self, why: str) -> None:
        """Power stage off (NMT stopped): switch on disabled unless faulted."""
        if self.state not in _FAULTED and self.state is not DriveState.NOT_READY_TO_SWITCH_ON:
            self._go(DriveState.SWITCH_ON_DISABLED, why)

    # motion ------------------------------------------------------------------------------
    def on_sync(self) -> None:
        """Cyclic synchronous velocity and position: the target takes effect at each SYNC."""
        self.csv_target_rpm = self.target_rpm
        self.torque.on_sync()
        self.position.on_sync(self.mode)

    def tick(self, t_s: float, dt_s: float) -> None:
        """One controller period: ramp the demand, set the physics, update status bits."""
        view, w = self.view, self.wheel
        state = self.state
        self.now_s = t_s
        actual = view.measured_motor_radps(w) * RADPS_TO_RPM
        self.warning = view.current_limited(w)
        if state is DriveState.OPERATION_ENABLED:
            self._move(dt_s)
        elif state is DriveState.QUICK_STOP_ACTIVE:
            option = self.quick_stop_option
            if option == 0:
                self._go(DriveState.SWITCH_ON_DISABLED, "quick stop (coast)")
            else:
                decel = self.profile_decel if option in (1, 5) else self.quick_stop_decel
                self.demand_rpm = _toward(self.demand_rpm, 0.0, decel * dt_s)
                view.set_target_motor_radps(w, self.demand_rpm * RPM_TO_RADPS)
                if self.demand_rpm == 0.0 and abs(actual) <= self.threshold_rpm and option < 5:
                    self._go(DriveState.SWITCH_ON_DISABLED, "quick stop done")
        self._status_bits(t_s, actual)

    def _move(self, dt_s: float) -> None:
        limit = min(self.max_profile_rpm, self.max_rpm)
        halted = bool(self.controlword & HALT_BIT)
        if self.mode in TORQUE_MODES:
            self.torque.move(self.mode, dt_s, halted)
            self.limited = self.torque.limited
            self.demand_rpm = demand_rpm_in_torque_mode(self.view, self.wheel)
            return
        self.torque.leave()
        if self.mode == OpMode.CYCLIC_SYNC_VELOCITY:
            target = 0.0 if halted else float(self.csv_target_rpm)
            self.limited = abs(target) > limit
            self.demand_rpm = max(-limit, min(limit, target))
        elif self.mode == OpMode.PROFILE_VELOCITY:
            target = 0.0 if halted else float(self.target_rpm)
            self.limited = abs(target) > limit
            target = max(-limit, min(limit, target))
            d = self.demand_rpm
            accelerating = abs(target) > abs(d) and (d == 0.0 or (target > 0) == (d > 0))
            rate = self.profile_accel if accelerating and not halted else self.profile_decel
            self.demand_rpm = _toward(d, target, rate * dt_s)
        elif self.mode in POSITION_MODES:
            self.demand_rpm = self.position.tick(
                self.now_s, dt_s, self.mode, halted,
                self.profile_accel, self.profile_decel, limit,
            )  # fmt: skip
            self.limited = False  # the position modes report their limit in status_bits
        else:  # no mode (0): hold zero
            self.demand_rpm = 0.0
        self.view.set_target_motor_radps(self.wheel, self.demand_rpm * RPM_TO_RADPS)

    def _status_bits(self, t_s: float, actual_rpm: float) -> None:
        halted = bool(self.controlword & HALT_BIT)
        goal = 0.0 if halted else float(self.target_rpm)
        if abs(actual_rpm - goal) <= self.window_rpm and self.demand_rpm == max(
            -self.max_profile_rpm, min(self.max_profile_rpm, goal)
        ):
            if self._in_window_since is None:
                self._in_window_since = t_s
            self.target_reached = t_s - self._in_window_since >= self.window_time_s - 1e-9
        else:
            self._in_window_since = None
            self.target_reached = False
        if abs(actual_rpm) <= self.threshold_rpm:
            if self._below_threshold_since is None:
                self._below_threshold_since = t_s
            self.speed_zero = t_s - self._below_threshold_since >= self.threshold_time_s - 1e-9
        else:
            self._below_threshold_since = None
            self.speed_zero = False

    def statusword(self) -> int:
        """0x6041 from the state and the live bits."""
        sw = STATE_BITS[self.state] | Status.REMOTE
        if self.state in _VOLTAGE_STATES:
            sw |= Status.VOLTAGE_ENABLED
        if self.warning:
            sw |= Status.WARNING
        if self.limited or self.warning:
            sw |= Status.INTERNAL_LIMIT
        if self.mode in POSITION_MODES:
            enabled = self.state is DriveState.OPERATION_ENABLED
            sw |= self.position.status_bits(self.mode, enabled, self.state in _FAULTED)
        if self.state is DriveState.OPERATION_ENABLED and self.mode in TORQUE_MODES:
            halted = bool(self.controlword & HALT_BIT)
            sw |= self.torque.status_bits(self.mode, halted, self.speed_zero)
        elif self.state is DriveState.OPERATION_ENABLED:
            if self.target_reached and self.mode == OpMode.PROFILE_VELOCITY:
                sw |= Status.TARGET_REACHED
            if self.mode == OpMode.CYCLIC_SYNC_VELOCITY or (
                self.mode == OpMode.PROFILE_VELOCITY and self.speed_zero
            ):
                sw |= Status.SPEED_ZERO
        elif self.state is DriveState.QUICK_STOP_ACTIVE and self.speed_zero:
            sw |= Status.TARGET_REACHED
        return int(sw)

    @property
    def powered(self) -> bool:
        """Whether the bridge drives the motor."""
        return self.state in (DriveState.OPERATION_ENABLED, DriveState.QUICK_STOP_ACTIVE)


def _toward(value: float, target: float, step: float) -> float:
    if value < target:
        return min(target, value + step)
    return max(target, value - step)
