"""Replay a log's commands into a batch of candidate robots: one code path for every candidate.

Each row of one :class:`~omnid.physics.Robots` batch is a candidate parameter set (a start, or
a finite-difference perturbation); each row has its own node bank on its
:class:`~omnid.nodes.DriveView`, built by the configured drive profile
(:meth:`omnid.profiles.base.DriveConfig.build`: a DBC ``NodeBank``, or the CiA 402 drives), so
the model's firmware closes its own loop as on the robot. Every logged host frame goes to every
row's bank at its timestamp (rounded to the controller tick), after the bank's periodic work of
that tick, in the daemon's order (a CiA 402 SYNC then acts from the next tick on, as in
lockstep); between frames the whole batch advances in one kernel call, recording the signals the
nodes report. The banks' periodic work runs at each input and every ``service_period_s`` (the
DBC firmware's supervision: :data:`SUPERVISION_S`; the CiA 402 drives ramp and take their CSV
target in it, so every tick); the frames they would send are not used, since the replay reads
the same values from the recorded state.

The batch runs the serial kernel: between two inputs (10 ms at a 100 Hz command rate) a
segment is too short for numba's threads to pay for their start (measured in
``scripts/bench_identify.py``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from omnid.identify.decoded import LogData
from omnid.nodes import DriveView, FirmwareParams
from omnid.physics import Robots
from omnid.physics.batch_step import advance_recorded
from omnid.physics.kernel import NWK
from omnid.physics.robot_params import RobotParams
from omnid.protocol import CanFrame, Protocol

if TYPE_CHECKING:
    from omnid.profiles.base import DriveConfig

#: period of the banks' supervision between inputs, s
SUPERVISION_S = 0.01
#: recorded state columns, in this order: per wheel blocks of three, then the pose. The motor's
#: speed and angle are the continuous ones (not the encoder's quantised reading), so that a
#: finite-difference Jacobian sees the parameters' effect and not the quantisation steps
SIGNALS = ("motor_radps", "current_a", "motor_angle_rad", "voltage_v")
POSE = ("x_m", "y_m", "heading_rad")


def _columns() -> NDArray[np.intp]:
    cols = [Robots.state_column(a, w) for a in SIGNALS for w in range(3)]
    cols += [Robots.state_column(a) for a in POSE]
    return np.array(cols, dtype=np.intp)


COLUMNS = _columns()
#: column offset of each signal's wheel block in a recorded trace, and of the pose
OFFSET = {name: 3 * i for i, name in enumerate(SIGNALS)} | {"pose": 3 * len(SIGNALS)}


@dataclass(frozen=True)
class ModelTrace:
    """The recorded signals after each tick: ``values[k, row, column]`` at ``t = k / rate_hz``."""

    values: NDArray[np.float64]
    rate_hz: float

    def signal(self, name: str) -> NDArray[np.float64]:
        """(K, N, 3) block of ``name`` (one of :data:`SIGNALS`), or the pose (K, N, 3)."""
        o = OFFSET[name]
        return self.values[:, :, o : o + 3]


class Replay:
    """The host frames of one decoded log, ready to drive any batch of candidates."""

    def __init__(
        self,
        data: LogData,
        drive: DriveConfig,
        firmware: FirmwareParams,
        rate_hz: float,
        service_period_s: float = SUPERVISION_S,
    ) -> None:
        self.data = data
        self.drive = drive
        self.firmware = quiet_firmware(firmware)
        self.rate_hz = float(rate_hz)
        self.ticks = int(round(data.end_s * self.rate_hz)) + 2
        by_tick: dict[int, list[CanFrame]] = {}
        for t, frame in data.inputs:
            by_tick.setdefault(max(0, int(round(t * self.rate_hz))), []).append(frame)
        self.frames_at = by_tick
        every = max(1, int(round(service_period_s * self.rate_hz)))
        marks = set(by_tick) | set(range(0, self.ticks, every))
        self.marks = sorted(k for k in marks if k < self.ticks)

    def run(self, params: Sequence[RobotParams]) -> ModelTrace:
        """Replay into ``len(params)`` candidates at once; the trace of every row."""
        robots = Robots(list(params), validate=False)
        banks = [
            self.drive.build(DriveView(robots, i), self.firmware, p.controller).bank
            for i, p in enumerate(params)
        ]
        for bank in banks:
            bank.boot(0.0)
        out = np.empty((self.ticks, robots.n, COLUMNS.size))
        out[0] = initial_values(robots)
        wk = np.zeros((NWK, 3))
        rate = self.rate_hz
        marks = self.marks + [self.ticks - 1]
        for a, b in zip(marks[:-1], marks[1:], strict=True):
            t = a / rate
            for bank in banks:
                bank.on_tick(t)
            for frame in self.frames_at.get(a, ()):
                for bank in banks:
                    bank.handle(frame, t)
            block = out[a + 1 : b + 1]
            robots.advance_through(advance_recorded, advance_recorded, 1, b - a, wk, COLUMNS, block)
        return ModelTrace(out, rate)


class DecodedOnce:
    """The protocol, with each logged frame decoded once for every row's bank (decoding is
    pure, so the banks see the same typed frames; anything else goes to the protocol)."""

    def __init__(self, protocol: Protocol, frames: Sequence[CanFrame]) -> None:
        self._protocol = protocol
        self._typed: dict[CanFrame, Any] = {f: protocol.decode(f) for f in frames}

    def decode(self, frame: CanFrame) -> Any:
        typed = self._typed.get(frame)
        return typed if typed is not None else self._protocol.decode(frame)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._protocol, name)


def quiet_firmware(firmware: FirmwareParams) -> FirmwareParams:
    """``firmware`` with the periodic frames at their longest periods (timeouts unchanged)."""
    return dataclasses.replace(
        firmware, feedback_period_s=1.0, status_period_s=10.0, heartbeat_period_s=60.0
    )


def initial_values(robots: Robots) -> NDArray[np.float64]:
    """The recorded columns of the state before the first tick, (N, len(COLUMNS))."""
    blocks = [getattr(robots, a) for a in SIGNALS]
    pose = [getattr(robots, a)[:, None] for a in POSE]
    return np.concatenate(blocks + pose, axis=1)
