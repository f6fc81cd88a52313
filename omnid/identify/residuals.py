"""Residuals: the model's signals at the logged samples minus the logged values, normalised.

Blocks (each wheel separately), as the log's profile measured them (``LogData.measured``): speed
(rpm; DBC Feedback, CiA 402 velocity actual 0x606C), current (A; Feedback, 0x2004 / 0x6078 /
0x6077), encoder counts (relative to the first sample; Feedback, position actual 0x6064), terminal
voltage (V; DBC Status), and the pose (x, y in m, heading in rad; both sides relative to their
own pose at the first pose's instant) when a pose log is given. Both sides are averaged over
windows of :data:`WINDOW_S` (the same samples on both sides, so a dropped frame drops on both):
the cost then sees the dynamics, not the speed loop's tick-to-tick chatter nor the encoder's
quantisation, which no parameter explains. A block's residuals are divided by its scale (the
measured signal's spread, floored) and by the square root of its window count, so every block
weighs the same: the cost is the sum over blocks of the mean squared normalised error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from omnid.identify.decoded import LogData
from omnid.identify.logs import PoseLog
from omnid.identify.replay import ModelTrace

RADPS_TO_RPM = 60.0 / (2.0 * math.pi)
#: smallest scale of each block (its unit): below it a block's spread is noise
SCALE_FLOOR = {"speed": 10.0, "current": 0.05, "counts": 2000.0, "voltage": 0.1}
POSE_FLOOR = {"x": 0.02, "y": 0.02, "heading": 0.05}
UNITS = {"speed": "rpm", "current": "A", "counts": "counts", "voltage": "V"}
UNITS |= {"x": "m", "y": "m", "heading": "rad"}
#: largest command-to-effect delay searched, s
MAX_DELAY_S = 0.1
#: largest pose measurement delay searched, either sign (a clock offset can lead), s
MAX_POSE_DELAY_S = 0.5
POSE_AXES = ("x", "y", "heading")
#: span of the poses' second differences in the delay estimate (smooths the pose noise), s
POSE_ACCELERATION_S = 0.06
#: averaging window of the residuals, s
WINDOW_S = 0.01


@dataclass(frozen=True)
class Block:
    """One signal of one wheel (or one pose axis): the tick of each sample and its value."""

    name: str
    wheel: int | None
    t_s: NDArray[np.float64]
    measured: NDArray[np.float64]
    scale: float
    starts: NDArray[np.intp]

    @property
    def windowed(self) -> NDArray[np.float64]:
        """The measured values averaged per window."""
        return window_means(self.measured[None, :], self.starts)[0]

    @property
    def label(self) -> str:
        """``speed wheel 1`` or ``pose x``."""
        return (
            f"{self.name} wheel {self.wheel + 1}" if self.wheel is not None else f"pose {self.name}"
        )

    @property
    def unit(self) -> str:
        return UNITS[self.name]


class Signals:
    """The measured blocks of one log, and the model's values at the same instants."""

    def __init__(
        self, data: LogData, pose: PoseLog | None, t0_s: float, counts_per_rev: int
    ) -> None:
        self.data = data
        self.counts_per_rev = counts_per_rev
        self.delay_s = 0.0
        #: the poses' measurement delay (localisation latency), on top of ``delay_s``
        self.pose_delay_s = 0.0
        blocks = [
            _block(m.name, m.node - 1, m.t_s, m.values, SCALE_FLOOR[m.name]) for m in data.measured
        ]
        if pose is not None:
            blocks += _pose_blocks(pose, t0_s, data.duration_s)
        self.blocks = tuple(blocks)

    @property
    def size(self) -> int:
        """Residuals per candidate."""
        return sum(b.starts.size for b in self.blocks)

    def model_values(self, trace: ModelTrace, block: Block) -> NDArray[np.float64]:
        """(N, samples) model values of ``block`` for every row of ``trace``."""
        if block.wheel is None:
            rel = relative_model_pose(trace, block.t_s - self.delay_s - self.pose_delay_s)
            return rel[:, :, POSE_AXES.index(block.name)].T
        k = _ticks(trace, block.t_s - self.delay_s)
        w = block.wheel
        if block.name == "speed":
            # the firmware's speed is the count difference of the period before the tick whose
            # count a frame carries (its controller runs before the tick's motion): the mean of
            # the motor speed over ticks k - 2 .. k - 1
            speed = trace.signal("motor_radps")[:, :, w]
            before = np.maximum(k - 1, 0)
            return 0.5 * (speed[before] + speed[np.maximum(k - 2, 0)]).T * RADPS_TO_RPM
        if block.name == "current":
            return trace.signal("current_a")[k, :, w].T
        if block.name == "voltage":
            return trace.signal("voltage_v")[k, :, w].T
        angle = trace.signal("motor_angle_rad")[k, :, w].T
        counts = angle * (self.counts_per_rev / (2.0 * math.pi))
        return counts - counts[:, :1]

    def residuals(self, trace: ModelTrace) -> NDArray[np.float64]:
        """(N, size) normalised residuals of every row."""
        parts = [
            (window_means(self.model_values(trace, b), b.starts) - b.windowed)
            / (b.scale * math.sqrt(b.starts.size))
            for b in self.blocks
        ]
        return np.concatenate(parts, axis=1)

    def rms_errors(self, trace: ModelTrace, row: int = 0) -> dict[str, float]:
        """RMS error of the window means in the block's unit, by block label, of one row."""
        out = {}
        for b in self.blocks:
            model = window_means(self.model_values(trace, b)[row : row + 1], b.starts)[0]
            out[b.label] = float(np.sqrt(np.mean((model - b.windowed) ** 2)))
        return out

    def estimate_delay(self, trace: ModelTrace, row: int = 0) -> float:
        """Command-to-effect delay (s, >= 0): the lag maximising the cross-correlation of the
        measured and simulated wheel speeds (their changes), refined by a parabola."""
        rate = trace.rate_hz
        lags = int(MAX_DELAY_S * rate)
        grid_t = np.arange(trace.values.shape[0]) / rate
        total = np.zeros(2 * lags + 1)
        for b in self.blocks:
            if b.name != "speed" or b.wheel is None:
                continue
            measured = np.interp(grid_t, b.t_s, b.measured)
            speed = trace.signal("motor_radps")[:, row, b.wheel]
            model = 0.5 * (speed + np.concatenate(([speed[0]], speed[:-1]))) * RADPS_TO_RPM
            dm, ds = np.diff(measured), np.diff(model)
            if not np.any(ds) or not np.any(dm):
                continue
            total += _lagged_correlation(dm, ds, lags) / (np.linalg.norm(dm) * np.linalg.norm(ds))
        if not np.any(total):
            return 0.0
        return max(0.0, _peak(total, lags) / rate)

    @property
    def pose_blocks(self) -> tuple[Block, ...]:
        """The pose blocks (x, y, heading), empty without poses."""
        return tuple(b for b in self.blocks if b.wheel is None)

    def estimate_pose_delay(self, trace: ModelTrace, row: int = 0) -> float:
        """Measurement delay of the poses (s, either sign, within :data:`MAX_POSE_DELAY_S`): the
        lag maximising the cross-correlation of the measured and simulated pose accelerations
        (second differences of x, y, heading over :data:`POSE_ACCELERATION_S` on a grid of the
        pose period, summed over one fixed window), with ``delay_s`` applied, refined by a
        parabola; 0 without poses or motion. Accelerations, as the wheel speeds' changes, peak
        sharply at the lag; the velocities' correlation is too flat to place it."""
        blocks = self.pose_blocks
        if not blocks:
            return 0.0
        t = blocks[0].t_s
        step = max(float(np.median(np.diff(t))), 1.0 / trace.rate_hz)
        grid = np.arange(t[0], t[-1], step)
        lags = min(int(MAX_POSE_DELAY_S / step), grid.size // 4)  # a window of half the log
        if lags < 1:
            return 0.0
        rel = relative_model_pose(trace, grid - self.delay_s)[:, row]
        h = max(1, round(POSE_ACCELERATION_S / step))
        total = np.zeros(2 * lags + 1)
        for b in blocks:
            dm = _second_difference(np.interp(grid, b.t_s, b.measured), h)
            ds = _second_difference(rel[:, POSE_AXES.index(b.name)], h)
            if not np.any(ds) or not np.any(dm):
                continue
            total += _fixed_window_correlation(dm, ds, lags)
        if not np.any(total):
            return 0.0
        return _peak(total, lags) * step


def _peak(total: NDArray[np.float64], lags: int) -> float:
    """The lag (in samples, fractional) of the maximum of ``total`` (lags -lags .. lags)."""
    i = int(np.argmax(total))
    shift = float(i - lags)
    if 0 < i < total.size - 1:
        a, b_, c = total[i - 1], total[i], total[i + 1]
        den = a - 2 * b_ + c
        if den < 0:
            shift += 0.5 * (a - c) / den
    return shift


def _ticks(trace: ModelTrace, t_s: NDArray[np.float64]) -> NDArray[np.int64]:
    """The trace rows (ticks) nearest to times ``t_s`` (s from the log start), clipped."""
    k = np.rint(np.asarray(t_s) * trace.rate_hz).astype(np.int64)
    return np.clip(k, 0, trace.values.shape[0] - 1)


def relative_model_pose(trace: ModelTrace, t_s: NDArray[np.float64]) -> NDArray[np.float64]:
    """(samples, N, 3) model pose at ``t_s`` relative to its pose at ``t_s[0]``: x, y in the
    body frame of that first pose, heading change; as the measured poses are compared."""
    pose = trace.signal("pose")[_ticks(trace, t_s)]
    first = pose[0]
    c, s = np.cos(first[:, 2]), np.sin(first[:, 2])
    dx, dy = pose[:, :, 0] - first[:, 0], pose[:, :, 1] - first[:, 1]
    return np.stack((c * dx + s * dy, -s * dx + c * dy, pose[:, :, 2] - first[:, 2]), axis=-1)


def _second_difference(v: NDArray[np.float64], h: int) -> NDArray[np.float64]:
    """``v[k + h] - 2 v[k] + v[k - h]``: acceleration times ``(h step)**2``."""
    return np.asarray(v[2 * h :] - 2.0 * v[h:-h] + v[: -2 * h])


def _fixed_window_correlation(
    a: NDArray[np.float64], b: NDArray[np.float64], lags: int
) -> NDArray[np.float64]:
    """Normalised ``sum(a[k + lag] * b[k])`` over the same ``k`` (``lags .. n - lags``) for every
    lag: a sum over the overlap alone would favour the lag that keeps the largest samples at
    the ends."""
    n = a.size
    window = b[lags : n - lags]
    out = np.array(
        [np.dot(a[lags + lag : n - lags + lag], window) for lag in range(-lags, lags + 1)]
    )
    norm = np.linalg.norm(a) * np.linalg.norm(window)
    return out / norm if norm > 0 else out


def _lagged_correlation(
    a: NDArray[np.float64], b: NDArray[np.float64], lags: int
) -> NDArray[np.float64]:
    """``sum(a[k + lag] * b[k])`` for lag = -lags .. lags (only those: O(n lags), not O(n^2))."""
    n = a.size
    out = np.empty(2 * lags + 1)
    for i, lag in enumerate(range(-lags, lags + 1)):
        if lag >= 0:
            out[i] = np.dot(a[lag:], b[: n - lag])
        else:
            out[i] = np.dot(a[: n + lag], b[-lag:])
    return out


def window_means(values: NDArray[np.float64], starts: NDArray[np.intp]) -> NDArray[np.float64]:
    """(N, windows) means of (N, samples) ``values`` over the windows starting at ``starts``."""
    sums = np.add.reduceat(values, starts, axis=1)
    sizes = np.diff(np.append(starts, values.shape[1]))
    return np.asarray(sums / sizes)


def _block(
    name: str, wheel: int | None, t: NDArray[np.float64], v: NDArray[np.float64], floor: float
) -> Block:
    order = np.argsort(t, kind="stable")
    t, v = t[order], v[order]
    window = np.floor(t / WINDOW_S).astype(np.int64)
    starts = np.flatnonzero(np.diff(window, prepend=window[0] - 1)).astype(np.intp)
    return Block(name, wheel, t, v, max(float(np.std(v)), floor), starts)


def _pose_blocks(pose: PoseLog, t0_s: float, duration_s: float) -> list[Block]:
    """x, y (in the first pose's frame) and heading change of the poses within the log's span
    (``pose`` on the log's clock, see :mod:`omnid.identify.pose_clock`)."""
    t = pose.t_s - t0_s
    keep = (t >= 0) & (t <= duration_s)
    if np.count_nonzero(keep) < 2:
        return []
    t = t[keep]
    x, y, h = pose.x_m[keep], pose.y_m[keep], pose.heading_rad[keep]
    c, s = math.cos(h[0]), math.sin(h[0])
    dx, dy = x - x[0], y - y[0]
    rel = {"x": c * dx + s * dy, "y": -s * dx + c * dy, "heading": h - h[0]}
    return [_block(k, None, t, v, POSE_FLOOR[k]) for k, v in rel.items()]
