"""``Robots``: a batch of N robots, their state as (N, ...) arrays, advanced by the kernel."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, overload

import numpy as np
from numba import get_num_threads
from numpy.typing import ArrayLike, NDArray

from omnid.physics import layout as L
from omnid.physics.batch_step import (
    advance,
    advance_parallel,
    advance_recorded,
    advance_recorded_parallel,
)
from omnid.physics.kernel import NWK
from omnid.physics.robot_params import RobotParams

#: smallest batch, and smallest robot-periods per ``tick()`` call, that run on numba's threads:
#: below them starting the threads costs more than they give (measured, docs/physics.md)
PARALLEL_MIN_ROBOTS = 2
PARALLEL_MIN_WORK = 8


def runs_parallel(n: int, count: int) -> bool:
    """Whether ``tick(count)`` of ``n`` robots takes the threaded kernel (bit-identical)."""
    return n >= PARALLEL_MIN_ROBOTS and n * count >= PARALLEL_MIN_WORK and get_num_threads() > 1


class _Column:
    """A named view into the state array: (N,) for chassis values, (N, 3) for wheel blocks.

    Reading gives a writable view; assigning copies into it (``robots.kp = 0.1`` sets all).
    """

    def __init__(self, start: int, width: int, doc: str) -> None:
        self.start = start
        self.width = width
        self.__doc__ = doc

    @overload
    def __get__(self, obj: None, objtype: type | None = None) -> _Column: ...
    @overload
    def __get__(self, obj: Robots, objtype: type | None = None) -> NDArray[np.float64]: ...
    def __get__(self, obj: Robots | None, objtype: type | None = None) -> Any:
        if obj is None:
            return self
        if self.width == 1:
            return obj._S[:, self.start]
        return obj._S[:, self.start : self.start + self.width]

    def __set__(self, obj: Robots, value: ArrayLike) -> None:
        self.__get__(obj)[...] = value


def _wheel(block: int, doc: str) -> _Column:
    return _Column(block, 3, doc)


def _chassis(col: int, doc: str) -> _Column:
    return _Column(col, 1, doc)


class Robots:
    """N robots simulated in lockstep; ``Robots(params)`` is N = 1, ``Robots([p] * n)`` a batch.

    Inputs (writable between ticks): ``target_motor_radps``, ``target_current_a``, ``mode``,
    ``kp``, ``ki``, ``kd``, ``current_limit_a``, and the faults ``open_circuit``, ``encoder_stuck``,
    ``encoder_noise_counts``. Outputs are views of the state after the last tick.
    """

    # inputs
    target_motor_radps = _wheel(L.W_TARGET, "controller set speed at the motor shaft, rad/s")
    kp = _wheel(L.W_KP, "proportional gain, V s/rad")
    ki = _wheel(L.W_KI, "integral gain, V/rad")
    kd = _wheel(L.W_KD, "derivative gain, V s^2/rad")
    current_limit_a = _wheel(L.W_ILIM, "bridge current limit, A")
    encoder_noise_counts = _wheel(L.W_NOISE, "std. deviation of encoder read noise, counts")
    target_current_a = _wheel(L.W_ITGT, "current target of the torque mode (MODE_TORQUE), A")
    # chassis outputs
    x_m = _chassis(L.X, "field x of the robot centre, m")
    y_m = _chassis(L.Y, "field y of the robot centre, m")
    heading_rad = _chassis(L.HEADING, "heading (robot x axis from field x axis), rad")
    vx_mps = _chassis(L.VX, "body-frame velocity along the robot x axis, m/s")
    vy_mps = _chassis(L.VY, "body-frame velocity along the robot y axis, m/s")
    omega_radps = _chassis(L.OMEGA, "yaw rate, rad/s")
    # wheel outputs
    motor_radps = _wheel(L.W_MOTOR, "motor shaft speed, rad/s")
    motor_angle_rad = _wheel(L.W_ANGLE, "motor shaft angle, rad (unwrapped)")
    measured_motor_radps = _wheel(L.W_MEAS, "speed measured by the firmware, rad/s")
    wheel_radps = _wheel(L.W_WHEEL, "wheel speed, rad/s")
    current_a = _wheel(L.W_CUR, "winding current, A")
    voltage_v = _wheel(L.W_VOLT, "terminal voltage applied by the bridge, V")
    temperature_c = _wheel(L.W_TEMP, "winding temperature, C")
    slip_mps = _wheel(L.W_SLIP, "slip velocity R w_wheel - (e_theta . v + r omega), m/s")
    force_n = _wheel(L.W_FORCE, "traction force along e_theta, N")
    normal_force_n = _wheel(L.W_NORMAL, "vertical wheel load, N")
    integrator_v = _wheel(L.W_INTEG, "PID integrator state, V")
    voltage_command_v = _wheel(L.W_UCMD, "PID output voltage held over the period, V")

    def __init__(
        self, params: RobotParams | Sequence[RobotParams], *, validate: bool = True
    ) -> None:
        """``validate=False`` trusts the caller's checks (a sweep validates once per axis)."""
        plist = [params] if isinstance(params, RobotParams) else list(params)
        if not plist:
            raise ValueError("Robots needs at least one RobotParams")
        for p in plist:
            if not isinstance(p, RobotParams):
                raise TypeError(f"expected RobotParams, got {type(p).__name__}")
            if validate:
                p.validate()
        self._rate_hz = plist[0].controller.rate_hz
        for p in plist:
            self._check_rate(p)
        n = len(plist)
        self._params = plist
        self._P = np.ascontiguousarray(np.stack([L.pack_params(p) for p in plist]))
        self._S = np.ascontiguousarray(np.stack([L.initial_state(p) for p in plist]))
        self.mode: NDArray[np.int8] = np.zeros((n, 3), dtype=np.int8)
        self.open_circuit: NDArray[np.bool_] = np.zeros((n, 3), dtype=np.bool_)
        self.encoder_stuck: NDArray[np.bool_] = np.zeros((n, 3), dtype=np.bool_)
        self.current_limited: NDArray[np.bool_] = np.zeros((n, 3), dtype=np.bool_)
        self.voltage_saturated: NDArray[np.bool_] = np.zeros((n, 3), dtype=np.bool_)
        self.encoder_count: NDArray[np.int64] = np.zeros((n, 3), dtype=np.int64)
        #: per robot: wheel-periods with a rejected input (unknown mode, non-finite set speed,
        #: gain or current target); such a wheel free-wheels (unknown mode, bad current target)
        #: or gets 0 V (bad set speed or gain)
        self.rejected_inputs: NDArray[np.int64] = np.zeros(n, dtype=np.int64)
        self._wk = np.zeros((NWK, 3))
        self._tick = 0
        #: the :class:`omnid.physics.world.World` around the robots, once one is built
        self._world: Any = None

    def _check_rate(self, p: RobotParams) -> None:
        if p.controller.rate_hz != self._rate_hz:
            raise ValueError(
                f"controller.rate_hz differs within a batch ({p.controller.rate_hz:g} vs "
                f"{self._rate_hz:g} Hz): all robots of a batch share one clock"
            )

    @property
    def n(self) -> int:
        """Number of robots in the batch."""
        return int(self._S.shape[0])

    def __len__(self) -> int:
        return self.n

    @property
    def rate_hz(self) -> float:
        """Controller rate shared by the batch, Hz (``t_s = ticks / rate_hz``)."""
        return float(self._rate_hz)

    @property
    def period_s(self) -> float:
        """Controller period, s: the time one ``tick()`` advances."""
        return 1.0 / self._rate_hz

    @property
    def ticks(self) -> int:
        """Controller periods simulated so far."""
        return self._tick

    @property
    def t_s(self) -> float:
        """Simulation time, s."""
        return self._tick / self._rate_hz

    def params(self, index: int) -> RobotParams:
        """The parameters robot ``index`` currently runs with."""
        return self._params[index]

    @classmethod
    def state_column(cls, attr: str, wheel: int | None = None) -> int:
        """Column of state attribute ``attr`` (of wheel 0..2 for per-wheel ones) in samples."""
        column = cls.__dict__.get(attr)
        if not isinstance(column, _Column):
            raise KeyError(f"not a state attribute of Robots: {attr!r}")
        if (column.width == 1) != (wheel is None) or (wheel is not None and not 0 <= wheel < 3):
            raise KeyError(f"{attr}: wheel {wheel!r} does not fit a {column.width}-wide column")
        return column.start + (wheel or 0)

    def _kernel_args(self, count: int) -> tuple[Any, ...]:
        if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
            raise ValueError(f"tick count must be an integer >= 0, got {count!r}")
        return (
            self._P,
            self._S,
            self.mode,
            self.open_circuit,
            self.encoder_stuck,
            self.current_limited,
            self.voltage_saturated,
            self.encoder_count,
            self.rejected_inputs,
            int(count),
            self._tick,
        )

    def tick(self, count: int = 1) -> None:
        """Advance every robot by ``count`` controller periods."""
        if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
            raise ValueError(f"tick count must be an integer >= 0, got {count!r}")
        if count == 0:
            return
        count = int(count)
        if self._world is not None:
            self._world.advance(count)
        elif self._S.shape[0] >= PARALLEL_MIN_ROBOTS and runs_parallel(self._S.shape[0], count):
            advance_parallel(*self._kernel_args(count))
        else:  # the daemon's single robot: the direct call, no thread start
            advance(
                self._P,
                self._S,
                self.mode,
                self.open_circuit,
                self.encoder_stuck,
                self.current_limited,
                self.voltage_saturated,
                self.encoder_count,
                self.rejected_inputs,
                count,
                self._tick,
                self._wk,
            )
        self._tick += count

    def advance_through(
        self,
        serial: Callable[..., None],
        parallel: Callable[..., None],
        count: int,
        samples: int,
        *extra: Any,
    ) -> None:
        """Advance ``samples * count`` periods through a kernel built on
        :func:`omnid.physics.batch_step.advance_one` (e.g. one folding each sample into sweep
        metrics). Both take ``(P, S, mode, opened, stuck, limited, vsat, enc, rejects, count,
        tick0, *extra)``; ``parallel`` runs where :func:`runs_parallel` says so. ``ticks`` and
        ``t_s`` stay true."""
        args = self._kernel_args(count)
        if self._world is not None:
            raise ValueError("advance_through runs robots without a world; this batch has one")
        if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 0:
            raise ValueError(f"sample count must be an integer >= 0, got {samples!r}")
        if runs_parallel(self.n, int(count) * int(samples)):
            parallel(*args, *extra)
        else:
            serial(*args, *extra)
        self._tick += int(count) * int(samples)

    def tick_recorded(
        self, count: int, samples: int, columns: NDArray[np.intp]
    ) -> NDArray[np.float64]:
        """``samples`` times ``tick(count)``, returning the state ``columns`` after each one,
        shape (samples, N, len(columns)); the same bits as ticking and reading in Python."""
        args = self._kernel_args(count)
        if count == 0 or isinstance(samples, bool) or samples < 0:
            raise ValueError(
                f"tick_recorded needs count >= 1 and samples >= 0, got {count, samples}"
            )
        cols = np.ascontiguousarray(columns, dtype=np.intp)
        if cols.ndim != 1 or np.any((cols < 0) | (cols >= self._S.shape[1])):
            raise ValueError("tick_recorded: columns must be state columns (Robots.state_column)")
        out = np.empty((int(samples), self.n, cols.size))
        if self._world is not None:  # the world kernel, one call per sample
            for k in range(int(samples)):
                self.tick(int(count))
                out[k] = self._S[:, cols]
            return out
        if runs_parallel(self.n, int(count) * int(samples)):
            advance_recorded_parallel(*args, cols, out)
        else:
            advance_recorded(*args, self._wk, cols, out)
        self._tick += int(count) * int(samples)
        return out

    def set_pose(self, index: int, x_m: float, y_m: float, heading_rad: float) -> None:
        """Place robot ``index`` in the field (its velocities are kept)."""
        values = np.array([x_m, y_m, heading_rad], dtype=np.float64)
        if not np.all(np.isfinite(values)):
            raise ValueError(f"set_pose: non-finite pose {values.tolist()}")
        self._S[index, L.X], self._S[index, L.Y], self._S[index, L.HEADING] = values

    def set_params(self, index: int, params: RobotParams) -> None:
        """Run robot ``index`` with new parameters from the next tick on (state is kept).

        The gains and current limit are reset from ``params`` only when the ``controller``
        section changed, so gains written at runtime survive e.g. a friction change.
        """
        if not isinstance(params, RobotParams):
            raise TypeError(f"expected RobotParams, got {type(params).__name__}")
        params.validate()
        self._check_rate(params)
        old = self._params[index]
        self._P[index] = L.pack_params(params)
        if params.controller != old.controller:
            L.set_gains(self._S[index], params)
        self._params[index] = params
