"""The position modes of one drive (CiA 402 pp, csp, ip; hm's motion) and its position loop.

Positions are encoder increments at the motor shaft (0x6064 = encoder count + the homing
shift), velocities rpm on the bus. Each controller period the mode produces the position
demand (0x6062 = 0x60FC) and its velocity; a proportional position controller on the encoder
position adds ``gain * (demand - actual)`` to that feed-forward velocity and hands the sum to
the speed loop in the physics as its set speed. The wheel moves by the physics; nothing is
copied from the target.

- **pp** (1): set-points by the handshake of controlword bit 4 (new set-point, rising edge),
  bit 5 (change set immediately), bit 6 (relative); statusword bit 12 (set-point acknowledge)
  and bit 10 (target reached: within 0x6067 for 0x6068 ms). With bit 5 clear a set-point
  received during a move waits in a buffer of one and starts when the move's demand has
  arrived; while the buffer is full bit 12 stays set and a further set-point is not taken.
  Profile velocity 0x6081, acceleration 0x6083, deceleration 0x6084; halt (bit 8) brakes
  with 0x6084 and the move resumes when it is cleared.
- **csp** (8) / **ip** (7): at each SYNC the target (0x607A, or 0x60C1:1 while controlword
  bit 4 enables ip) becomes the end of a straight line from the present demand, passed in one
  communication cycle 0x1006; its slope is the velocity feed-forward.
- Software position limits 0x607D (min < max; else off) clamp every new target (statusword
  bit 11, counted as ``position_limited``), in the 0x6064 coordinates.
- Following error: |demand - actual| > 0x6065 for longer than 0x6066 ms sets statusword bit 13
  and calls :attr:`PositionModes.on_following_error` (the node sends EMCY 0x8611 and faults).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable

from omnid.nodes.cia402.homing import Homing, HomingState
from omnid.nodes.cia402.trajectory import Trapezoid
from omnid.nodes.drive_view import DriveView
from omnid.protocol.canopen.ds402 import (
    CHANGE_IMMEDIATELY_BIT,
    HALT_BIT,
    NEW_SET_POINT_BIT,
    RELATIVE_BIT,
    OpMode,
    Status,
)

#: 0x6065 / 0x6067 value that switches the window off
WINDOW_OFF = 0xFFFF_FFFF
INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1


class PositionModes:
    """Position demand, set-points, homing and the position loop of wheel ``wheel``."""

    def __init__(self, view: DriveView, wheel: int, counts: Counter[str]) -> None:
        self.view = view
        self.wheel = wheel
        self.counts = counts
        self.cpr = int(view.robots.params(view.index).encoder.counts_per_rev)
        self.inc_per_rpm_s = self.cpr / 60.0  #: increments/s of 1 rpm
        self.gen = Trapezoid()
        self.homing = Homing()
        self.offset = 0  #: 0x6064 - encoder count (set by homing)
        # object values (the node's writers set them)
        self.target_position = 0  #: 0x607A
        self.ip_position = 0  #: 0x60C1:1
        self.profile_rpm = 1000.0  #: 0x6081
        self.window = 20  #: 0x6067
        self.window_time_s = 0.0  #: 0x6068
        self.following_window = 2000  #: 0x6065
        self.following_timeout_s = 0.05  #: 0x6066
        self.min_limit, self.max_limit = INT32_MIN, INT32_MAX  #: 0x607D:1, :2
        self.gain_per_s = 300.0  #: 0x2010 position controller gain, 1/s
        self.cycle_s: Callable[[], float] = lambda: 1e-3  #: 0x1006 in s
        self.on_following_error: Callable[[], None] = lambda: None
        # pp
        self.target: float | None = None  #: the set-point in process (absolute)
        self.buffered: float | None = None
        self.ack = False
        self.limited = False
        self.reached = False
        self._in_window_since: float | None = None
        # csp / ip
        self.controlword = 0
        self.p_from = self.p_to = self.t_sync = 0.0
        # following error
        self.following_error = False
        self._beyond_since: float | None = None
        self.now_s = 0.0
        self._mode: int | None = None

    # positions ---------------------------------------------------------------------------
    def count(self) -> int:
        """The encoder count of the physics (unwrapped)."""
        return self.view.encoder_count(self.wheel)

    def actual(self) -> int:
        """Position actual value (unwrapped; 0x6064 is its int32 wrap)."""
        return self.count() + self.offset

    def set_home(self, count: int, home_offset: int) -> None:
        """Encoder count ``count`` is the home position: it reads ``home_offset`` from now on."""
        delta = home_offset - count - self.offset
        self.offset += delta
        self.gen.shift(delta)
        self.p_from += delta
        self.p_to += delta
        for name in ("target", "buffered"):
            value = getattr(self, name)
            if value is not None:
                setattr(self, name, value + delta)

    def in_window(self, target: float) -> bool:
        """Whether the actual position is within the position window 0x6067 of ``target``."""
        return self.window == WINDOW_OFF or abs(self.actual() - target) <= self.window

    def _limit(self, value: float) -> float:
        """``value`` clamped to the software position limits (when min < max)."""
        low, high = self.min_limit, self.max_limit
        self.limited = low < high and not low <= value <= high
        if self.limited:
            self.counts["position_limited"] += 1
            return float(min(max(value, low), high))
        return float(value)

    # state -------------------------------------------------------------------------------
    def boot(self) -> None:
        """Power-on / reset node: no home position, nothing in process."""
        self.offset = 0
        self.homing.state = HomingState.NOT_STARTED
        self.following_error = False
        self._mode = None

    def enable(self) -> None:
        """The drive entered operation enabled: start from the actual position at rest."""
        self._mode = None
        self.following_error = False
        self._beyond_since = None

    def disable(self, faulted: bool) -> None:
        """The drive left operation enabled: a homing run is interrupted (a fault: error)."""
        self.homing.interrupt(error=faulted)

    def _enter(self, mode: int) -> None:
        """A position mode starts (or the drive was enabled in one)."""
        self._mode = mode
        vel = self.view.measured_motor_radps(self.wheel) * self.cpr / math.tau
        self.gen.reset(self.actual(), vel)
        self.target = self.buffered = None
        self.ack = self.limited = self.reached = False
        self._in_window_since = None
        self.p_from = self.p_to = self.gen.pos
        self.t_sync = self.now_s
        self.homing.interrupt()  # a mode change ends a homing run

    def write_controlword(self, old: int, new: int, mode: int, enabled: bool) -> None:
        """Controlword bits 4-6 (pp set-point, hm start, ip enable) after device control."""
        self.controlword = new
        rising = bool(new & NEW_SET_POINT_BIT and not old & NEW_SET_POINT_BIT)
        falling = bool(old & NEW_SET_POINT_BIT and not new & NEW_SET_POINT_BIT)
        if not new & NEW_SET_POINT_BIT:
            self.ack = False
        if not enabled:
            return
        if mode != self._mode:
            self._enter(mode)
        if mode == OpMode.PROFILE_POSITION:
            if rising:
                self._set_point(new)
            self._target_reached(self.now_s, mode, bool(new & HALT_BIT))
        elif mode == OpMode.HOMING:
            if rising:
                self.homing.start(self)
            elif falling:
                self.homing.interrupt()

    def _set_point(self, cw: int) -> None:
        """A new set-point (pp): taken now, buffered, or (buffer full) not taken."""
        immediate = bool(cw & CHANGE_IMMEDIATELY_BIT)
        gen = self.gen
        in_process = self.target is not None and not (gen.pos == self.target and gen.at_rest)
        if not immediate and in_process and self.buffered is not None:
            self.counts["set_point_ignored"] += 1
            return
        base = self.target if self.target is not None else gen.pos
        value = base + self.target_position if cw & RELATIVE_BIT else float(self.target_position)
        value = self._limit(value)
        if immediate or not in_process:
            self.target, self.buffered = value, None
        else:
            self.buffered = value
        self.ack = True
        self.reached = False
        self._in_window_since = None

    def on_sync(self, mode: int) -> None:
        """SYNC: csp takes 0x607A, ip (enabled) 0x60C1:1, as the end of the next cycle's line."""
        if mode == OpMode.CYCLIC_SYNC_POSITION:
            goal = float(self.target_position)
        elif mode == OpMode.INTERPOLATED_POSITION and self.controlword & NEW_SET_POINT_BIT:
            goal = float(self.ip_position)
        else:
            return
        if self._mode != mode:
            return  # not yet running in this mode (the next tick starts it at the actual)
        self.p_from, self.p_to, self.t_sync = self.gen.pos, self._limit(goal), self.now_s

    # the controller period ---------------------------------------------------------------
    def tick(
        self,
        t_s: float,
        dt: float,
        mode: int,
        halted: bool,
        accel_rpm_s: float,
        decel_rpm_s: float,
        limit_rpm: float,
    ) -> float:
        """One period in position mode ``mode``: the speed loop's set speed, rpm."""
        self.now_s = t_s
        if mode != self._mode:
            self._enter(mode)
        k = self.inc_per_rpm_s
        gen = self.gen
        if mode == OpMode.PROFILE_POSITION:
            if halted or self.target is None:
                gen.brake(decel_rpm_s * k, dt)
            else:
                v_max = min(self.profile_rpm, limit_rpm) * k
                gen.step(self.target, v_max, accel_rpm_s * k, decel_rpm_s * k, dt)
                if gen.pos == self.target and gen.at_rest and self.buffered is not None:
                    self.target, self.buffered = self.buffered, None
        elif mode == OpMode.HOMING:
            self.homing.tick(self, halted, dt)
        else:
            self._interpolate(t_s, dt, halted, decel_rpm_s * k)
        actual = self.actual()
        error = gen.pos - actual
        rpm = (gen.step_vel + self.gain_per_s * error) / k
        self._follow(t_s, error)
        self._target_reached(t_s, mode, halted)
        return max(-limit_rpm, min(limit_rpm, rpm))

    def _interpolate(self, t_s: float, dt: float, halted: bool, decel: float) -> None:
        gen = self.gen
        ip_off = self._mode == OpMode.INTERPOLATED_POSITION and not (
            self.controlword & NEW_SET_POINT_BIT
        )
        if halted or ip_off:
            gen.brake(decel, dt)
            self.p_from = self.p_to = gen.pos
            return
        period = max(self.cycle_s(), dt)
        frac = min(1.0, (t_s - self.t_sync) / period)
        pos = self.p_from + (self.p_to - self.p_from) * frac
        gen.step_vel = gen.vel = (pos - gen.pos) / dt
        gen.pos = pos

    def _follow(self, t_s: float, error: float) -> None:
        if self.following_window == WINDOW_OFF or self.following_error:
            return
        if abs(error) <= self.following_window:
            self._beyond_since = None
            return
        if self._beyond_since is None:
            self._beyond_since = t_s
        if t_s - self._beyond_since >= self.following_timeout_s - 1e-9:
            self.following_error = True
            self.counts["following_errors"] += 1
            self.homing.interrupt(error=True)
            self.on_following_error()

    def _target_reached(self, t_s: float, mode: int, halted: bool) -> None:
        if mode != OpMode.PROFILE_POSITION:
            return
        gen, target = self.gen, self.target
        if halted or target is None:  # standing: the demand stopped and the wheel with it
            self.reached = gen.at_rest and self.in_window(gen.pos)
            return
        if self.buffered is None and gen.pos == target and gen.at_rest and self.in_window(target):
            if self._in_window_since is None:
                self._in_window_since = t_s
            self.reached = t_s - self._in_window_since >= self.window_time_s - 1e-9
        else:
            self._in_window_since = None
            self.reached = False

    def status_bits(self, mode: int, enabled: bool, faulted: bool) -> int:
        """Statusword bits 10-13 of position mode ``mode`` (in fault: bit 13 only)."""
        if mode == OpMode.HOMING:
            bits = self.homing.bits(self.gen.at_rest)
            if enabled:
                return bits
            return bits & int(Status.FOLLOWING_ERROR) if faulted else 0
        sw = int(Status.FOLLOWING_ERROR) if self.following_error and (enabled or faulted) else 0
        if not enabled:
            return sw
        if self.limited:
            sw |= int(Status.INTERNAL_LIMIT)
        if mode == OpMode.PROFILE_POSITION:
            if self.reached:
                sw |= int(Status.TARGET_REACHED)
            if self.ack or self.buffered is not None:
                sw |= int(Status.SET_POINT_ACK)
        elif mode == OpMode.CYCLIC_SYNC_POSITION or self.controlword & NEW_SET_POINT_BIT:
            sw |= int(Status.SET_POINT_ACK)  # csp: follows the target; ip: ip mode active
        return sw
