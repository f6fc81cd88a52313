"""Homing mode (CiA 402 hm, mode 6) of one drive: the methods a wheel's motor encoder supports.

- 35 and 37: the current position is the home position (no motion).
- 33 / 34: move negative / positive at the zero search speed 0x6099:2 to the next index pulse,
  which the encoder gives once per motor revolution where its count is a multiple of the
  counts per revolution; that point becomes the home position, and the drive returns to it.

After homing, position actual value 0x6064 reads home offset 0x607C at the home position.
The motion runs on the position modes' profile generator and position loop
(:class:`~omnid.nodes.cia402.position.PositionModes`), with homing acceleration 0x609A.
"""

from __future__ import annotations

import enum
from typing import TYPE_CHECKING

from omnid.protocol.canopen.ds402 import Status

if TYPE_CHECKING:
    from omnid.nodes.cia402.position import PositionModes

#: index-pulse methods: direction of the search
INDEX_METHODS = {33: -1, 34: 1}
#: methods whose home position is the current position
CURRENT_POSITION_METHODS = frozenset({35, 37})
#: far enough ahead that the search never brakes for its target, increments
_FAR = 1e15


class HomingState(enum.Enum):
    """Where a homing run stands (statusword bits 13, 12, 10 per CiA 402)."""

    NOT_STARTED = "not started"
    SEARCHING = "searching the index pulse"
    RETURNING = "returning to the home position"
    DONE = "completed"
    INTERRUPTED = "interrupted"
    ERROR = "error"


class Homing:
    """Homing method 0x6098, offset 0x607C, speeds 0x6099 and acceleration 0x609A (rpm, rpm/s)."""

    def __init__(self) -> None:
        self.method = 37
        self.offset = 0
        self.switch_rpm = 500.0  #: 0x6099:1 (no method here searches a switch)
        self.zero_rpm = 100.0  #: 0x6099:2
        self.accel_rpm_s = 10000.0
        self.state = HomingState.NOT_STARTED
        self.direction = 1
        self.home = 0.0
        self._last_count = 0

    @property
    def running(self) -> bool:
        """Whether the drive is moving for homing."""
        return self.state in (HomingState.SEARCHING, HomingState.RETURNING)

    def start(self, pm: PositionModes) -> None:
        """Controlword bit 4's rising edge in operation enabled."""
        if self.method in CURRENT_POSITION_METHODS:
            pm.set_home(pm.count(), self.offset)
            self.state = HomingState.DONE
            return
        self.direction = INDEX_METHODS[self.method]
        self._last_count = pm.count()
        self.state = HomingState.SEARCHING

    def interrupt(self, error: bool = False) -> None:
        """Bit 4 dropped, halt, or the drive left operation enabled (``error``: a fault)."""
        if self.running:
            self.state = HomingState.ERROR if error else HomingState.INTERRUPTED

    def tick(self, pm: PositionModes, halted: bool, dt: float) -> None:
        """One period of the homing motion on ``pm``'s generator."""
        accel = self.accel_rpm_s * pm.inc_per_rpm_s
        if halted:
            self.interrupt()
        gen = pm.gen
        if self.state is HomingState.SEARCHING:
            speed = self.zero_rpm * pm.inc_per_rpm_s
            gen.step(gen.pos + self.direction * _FAR, speed, accel, accel, dt)
            index = self._index(pm.count(), pm.cpr)
            if index is not None:
                pm.set_home(index, self.offset)
                self.home = float(self.offset)
                self.state = HomingState.RETURNING
        elif self.state is HomingState.RETURNING:
            gen.step(self.home, self.zero_rpm * pm.inc_per_rpm_s, accel, accel, dt)
            if gen.pos == self.home and gen.at_rest and pm.in_window(self.home):
                self.state = HomingState.DONE
        else:
            gen.brake(accel, dt)

    def _index(self, count: int, cpr: int) -> int | None:
        """The index pulse passed since the last period in the search direction, if any."""
        last, self._last_count = self._last_count, count
        if self.direction > 0 and count // cpr > last // cpr:
            return (count // cpr) * cpr
        if self.direction < 0 and count // cpr < last // cpr:
            return (last // cpr) * cpr
        return None

    def bits(self, at_rest: bool) -> int:
        """Statusword bits 10, 12, 13 (CiA 402 homing table)."""
        state = self.state
        if state is HomingState.DONE:
            return int(Status.TARGET_REACHED | Status.SET_POINT_ACK)
        if state is HomingState.ERROR:
            return int(Status.FOLLOWING_ERROR) | (int(Status.TARGET_REACHED) if at_rest else 0)
        if state is HomingState.NOT_STARTED or (state is HomingState.INTERRUPTED and at_rest):
            return int(Status.TARGET_REACHED)
        return 0
