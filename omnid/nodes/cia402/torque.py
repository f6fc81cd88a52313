"""Profile torque (tq, mode 4) and cyclic synchronous torque (cst, mode 10) of one drive.

Torques are per mille of the motor rated torque 0x6076 (mN m), as CiA 402 defines them. The
torque limit function clamps the target 0x6071 to +-0x6072 (max torque); its output, ramped at
the torque slope 0x6087 in tq and taken at each SYNC in cst, is the torque demand 0x6074. The
drive's current loop gets ``demand * rated torque / k_t(wheel)`` as its current target
(``MODE_TORQUE`` of the physics: the current limit, the supply and the back-EMF act there).
"""

from __future__ import annotations

from collections.abc import Callable

from omnid.nodes.cia402.store import ObjectStore
from omnid.nodes.drive_view import DriveView
from omnid.nodes.units import RADPS_TO_RPM
from omnid.physics import MODE_SPEED, MODE_TORQUE
from omnid.protocol.canopen.datatypes import Value
from omnid.protocol.canopen.ds402 import OpMode, Status

TORQUE_MODES = frozenset({int(OpMode.PROFILE_TORQUE), int(OpMode.CYCLIC_SYNC_TORQUE)})
#: tq target reached: the ramp is done and the torque actual is this close to it, per mille
#: (CiA 402 defines no torque window; 1 % of the rated torque is omnid's choice)
TORQUE_WINDOW_PERMILLE = 10.0


class TorqueControl:
    """The torque modes' state of the drive of ``wheel``: targets, limit, ramp, demand."""

    def __init__(self, view: DriveView, wheel: int) -> None:
        self.view = view
        self.wheel = wheel
        self.target = 0  #: 0x6071 as last written, per mille
        self.sync_target = 0  #: 0x6071 as taken at the last SYNC (cst)
        self.max_torque = 2000  #: 0x6072, per mille
        self.slope = 10000.0  #: 0x6087, per mille per second
        self.rated_torque_nm = 0.165  #: 0x6076 / 1000
        self.demand = 0.0  #: 0x6074, per mille
        self.limited = False  #: the target is above 0x6072 (statusword bit 11)
        self.clamped = 0  #: targets written above 0x6072 (counted, never refused)

    # objects -----------------------------------------------------------------------------
    def write_target(self, value: int) -> None:
        """0x6071 written (SDO or RPDO): any INT16 is taken; one above 0x6072 is counted."""
        self.target = value
        if abs(value) > self.max_torque:
            self.clamped += 1

    def on_sync(self) -> None:
        """cst: the target takes effect at each SYNC."""
        self.sync_target = self.target

    def actual_permille(self) -> float:
        """0x6077 from the model: k_t(wheel) times the winding current, per mille of 0x6076."""
        w = self.wheel
        torque_nm = self.view.current_a(w) * self.view.torque_constant_nm_per_a(w)
        return torque_nm * 1e3 / self.rated_torque_nm

    # motion ------------------------------------------------------------------------------
    def engage(self) -> None:
        """Operation enabled in a torque mode: the current loop takes over, from zero torque."""
        self.demand = 0.0
        self._apply()

    def release(self) -> None:
        """The torque mode ends (another mode, disabled, quick stop): no current target."""
        self.demand = 0.0
        self.limited = False
        self.view.set_target_current_a(self.wheel, 0.0)

    def leave(self) -> None:
        """Back to a velocity mode while enabled: the speed controller takes the bridge."""
        if self.view.mode(self.wheel) == MODE_TORQUE:
            self.release()
            self.view.set_mode(self.wheel, MODE_SPEED)

    def move(self, mode: int, dt_s: float, halted: bool) -> None:
        """One controller period: limit, ramp (tq) or take (cst), set the current target.

        Halt (controlword bit 8) brings the demand to zero: at the torque slope in tq, at
        once in cst.
        """
        self.limited = abs(self._raw(mode, halted)) > self.max_torque
        goal = self.goal_permille(mode, halted)
        if mode == OpMode.PROFILE_TORQUE:
            step = self.slope * dt_s
            d = self.demand
            self.demand = min(goal, d + step) if d < goal else max(goal, d - step)
        else:
            self.demand = goal
        self._apply()

    def _apply(self) -> None:
        w, view = self.wheel, self.view
        amps = self.demand * 1e-3 * self.rated_torque_nm / view.torque_constant_nm_per_a(w)
        view.set_mode(w, MODE_TORQUE)
        view.set_target_current_a(w, amps)

    def _raw(self, mode: int, halted: bool) -> int:
        """The target in effect before the limit: 0 when halted, the SYNC's in cst."""
        if halted:
            return 0
        return self.sync_target if mode == OpMode.CYCLIC_SYNC_TORQUE else self.target

    def goal_permille(self, mode: int, halted: bool) -> float:
        """The clamped target the demand heads for."""
        limit = float(self.max_torque)
        return max(-limit, min(limit, float(self._raw(mode, halted))))

    def status_bits(self, mode: int, halted: bool, speed_zero: bool) -> int:
        """Mode-specific statusword bits in operation enabled.

        tq, bit 10: halt clear, the torque actual is at the target (demand ramped to the
        clamped target, actual within :data:`TORQUE_WINDOW_PERMILLE`); halt set, the axis
        speed is zero (0x606F/0x6070). cst, bit 12: the target torque is used (not halted).
        """
        if mode == OpMode.CYCLIC_SYNC_TORQUE:
            return 0 if halted else int(Status.SPEED_ZERO)
        if halted:
            return int(Status.TARGET_REACHED) if speed_zero else 0
        goal = self.goal_permille(mode, halted)
        near = abs(self.actual_permille() - goal) <= TORQUE_WINDOW_PERMILLE
        at = not self.limited and self.demand == goal and near  # a clamped target is not reached
        return int(Status.TARGET_REACHED) if at else 0


def rated_torque_mnm(torque_constant_nm_per_a: float, rated_current_ma: int) -> int:
    """0x6076 consistent with the motor model: k_t(wheel) times 0x6075, mN m (>= 1)."""
    return max(1, round(torque_constant_nm_per_a * rated_current_ma))


def wire_torque(store: ObjectStore, torque: TorqueControl, mode: Callable[[], int]) -> None:
    """Install the torque objects' readers and writers (0x6071, 0x6072, 0x6074, 0x6076,
    0x6087; 0x6077 and 0x6078 are wired with the other actual values)."""

    def set_max(value: Value) -> None:
        torque.max_torque = int(value)

    def set_slope(value: Value) -> None:
        torque.slope = float(int(value))

    def set_rated(value: Value) -> None:
        torque.rated_torque_nm = int(value) * 1e-3

    store.on_write(0x6071, 0, lambda value: torque.write_target(int(value)))
    store.on_write(0x6072, 0, set_max)
    store.on_write(0x6076, 0, set_rated)
    store.on_write(0x6087, 0, set_slope)

    def demand() -> int:
        if mode() in TORQUE_MODES:
            return round(torque.demand)
        return round(torque.actual_permille())  # the speed loop's torque, through the bridge

    store.on_read(0x6074, 0, demand)


def demand_rpm_in_torque_mode(view: DriveView, wheel: int) -> float:
    """The velocity demand a torque mode leaves behind (quick stop and pv ramp from it)."""
    return view.measured_motor_radps(wheel) * RADPS_TO_RPM
