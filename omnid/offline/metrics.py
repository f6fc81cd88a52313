"""Summary metrics of a step response, computed streaming over trace rows (pure, no I/O).

The command is a constant body velocity (vx, vy, omega) in the robot frame, applied at the first
sample. "Progress" is the body velocity projected on the command: (v . c) / |c|^2 for a linear
command, omega / omega_c for a pure rotation. The ideal path integrates the command exactly from
the first sample's pose; offsets and heading error are measured against it at the last sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from omnid.trace import COLUMN_INDEX, TRACE_COLUMNS

if TYPE_CHECKING:
    from omnid.physics import Robots

#: Metric columns of ``sweep.csv``, in order.
METRIC_COLUMNS: tuple[str, ...] = (
    "rise_time_s",
    "overshoot_pct",
    "final_velocity_error_mps",
    "final_omega_error_radps",
    "final_lateral_offset_m",
    "heading_error_rad",
    "peak_current_a",
    "peak_slip_mps",
    "energy_drawn_j",
    "final_vx_mps",
    "final_vy_mps",
    "final_omega_radps",
)
RISE_FRACTION = 0.9

_C = COLUMN_INDEX
_CURRENT = [_C[f"current{i}_a"] for i in (1, 2, 3)]
_VOLTAGE = [_C[f"voltage{i}_v"] for i in (1, 2, 3)]
_SLIP = [_C[f"slip{i}_mps"] for i in (1, 2, 3)]


@dataclass(frozen=True)
class BodyCommand:
    """A constant body-velocity command in the robot frame."""

    vx_mps: float
    vy_mps: float
    omega_radps: float

    @property
    def linear_speed_mps(self) -> float:
        return math.hypot(self.vx_mps, self.vy_mps)


def ideal_pose(
    command: BodyCommand, x0_m: float, y0_m: float, heading0_rad: float, t_s: float
) -> tuple[float, float, float]:
    """Field pose after ``t_s`` of the exact command from the given start pose (closed form)."""
    vx, vy, w = command.vx_mps, command.vy_mps, command.omega_radps
    h = heading0_rad + w * t_s
    if abs(w) < 1e-12:
        c, s = math.cos(heading0_rad), math.sin(heading0_rad)
        return x0_m + (vx * c - vy * s) * t_s, y0_m + (vx * s + vy * c) * t_s, h
    ds, dc = math.sin(h) - math.sin(heading0_rad), math.cos(h) - math.cos(heading0_rad)
    return x0_m + (vx * ds + vy * dc) / w, y0_m + (-vx * dc + vy * ds) / w, h


def wrap_angle(angle_rad: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi)."""
    return (np.asarray(angle_rad) + math.pi) % (2 * math.pi) - math.pi


class MetricsAccumulator:
    """Streaming metrics of N robots: feed rows (N, len(TRACE_COLUMNS)) in time order."""

    def __init__(self, command: BodyCommand, n: int) -> None:
        self.command = command
        self.n = n
        self._first: np.ndarray | None = None
        self._last: np.ndarray | None = None
        # one row per robot, columns as in omnid.offline.metrics_kernel: rise time, peak progress,
        # peak current, peak slip, energy, last power, last progress (updated there in place)
        self._acc = np.zeros((n, 7))
        self._acc[:, 0] = np.nan
        self._acc[:, 1] = -np.inf
        self._rise = self._acc[:, 0]
        self._peak_progress = self._acc[:, 1]
        self._peak_current = self._acc[:, 2]
        self._peak_slip = self._acc[:, 3]
        self._energy = self._acc[:, 4]
        self._last_power = self._acc[:, 5]
        self._last_progress = self._acc[:, 6]

    def _progress(self, rows: np.ndarray) -> np.ndarray | None:
        c = self.command
        if c.linear_speed_mps > 0:
            dot = rows[:, _C["vx_mps"]] * c.vx_mps + rows[:, _C["vy_mps"]] * c.vy_mps
            return dot / c.linear_speed_mps**2
        if c.omega_radps != 0:
            return rows[:, _C["omega_radps"]] / c.omega_radps
        return None

    def update(self, rows: np.ndarray) -> None:
        """Add one sample of every robot (rows share the same time ``rows[:, 0]``)."""
        rows = np.asarray(rows, dtype=float)
        if rows.shape != (self.n, len(TRACE_COLUMNS)):
            raise ValueError(
                f"expected rows of shape {(self.n, len(TRACE_COLUMNS))}, got {rows.shape}"
            )
        power = np.maximum(rows[:, _VOLTAGE] * rows[:, _CURRENT], 0.0).sum(axis=1)
        progress = self._progress(rows)
        if self._first is None:
            self._first = rows.copy()
            if progress is not None:
                self._rise[progress >= RISE_FRACTION] = 0.0
        else:
            assert self._last is not None
            t0, t1 = self._last[:, 0], rows[:, 0]
            self._energy += 0.5 * (self._last_power + power) * (t1 - t0)
            if progress is not None:
                self._record_rise(t0, t1, self._last_progress, progress)
        if progress is not None:
            np.maximum(self._peak_progress, progress, out=self._peak_progress)
            self._last_progress[:] = progress
        np.maximum(
            self._peak_current, np.abs(rows[:, _CURRENT]).max(axis=1), out=self._peak_current
        )
        np.maximum(self._peak_slip, np.abs(rows[:, _SLIP]).max(axis=1), out=self._peak_slip)
        self._last_power[:] = power
        self._last = rows.copy()

    def run(self, robots: Robots, ticks_per_sample: int, samples: int) -> None:
        """Advance ``robots`` (the batch whose first sample was fed) by ``samples`` samples of
        ``ticks_per_sample`` periods, each folded in as :meth:`update` would, inside numba."""
        from omnid.offline.metrics_kernel import PROGRESS_KIND, run_kernel
        from omnid.trace import sample_rows

        if self._first is None:
            raise ValueError("run() needs the first sample fed with update()")
        c = self.command
        if c.linear_speed_mps > 0:
            progress = (PROGRESS_KIND["linear"], c.vx_mps, c.vy_mps, c.linear_speed_mps**2)
        elif c.omega_radps != 0:
            progress = (PROGRESS_KIND["rotation"], 0.0, 0.0, c.omega_radps)
        else:
            progress = (PROGRESS_KIND["none"], 0.0, 0.0, 1.0)
        first_t = np.ascontiguousarray(self._first[:, 0])
        run_kernel(robots, ticks_per_sample, samples, self._acc, progress, first_t)
        self._last = sample_rows(robots)

    def _record_rise(self, t0: np.ndarray, t1: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> None:
        """Time of the first upward crossing of RISE_FRACTION, interpolated between samples."""
        crossed = np.isnan(self._rise) & (p0 < RISE_FRACTION) & (p1 >= RISE_FRACTION)
        if not crossed.any():
            return
        assert self._first is not None
        frac = (RISE_FRACTION - p0[crossed]) / (p1[crossed] - p0[crossed])
        t_cross = t0[crossed] + frac * (t1[crossed] - t0[crossed])
        self._rise[crossed] = t_cross - self._first[crossed, 0]

    def result(self) -> dict[str, np.ndarray]:
        """Metric name -> (N,) array; NaN where a metric is undefined (e.g. no rise)."""
        if self._first is None or self._last is None:
            raise ValueError("no samples")
        first, last, c = self._first, self._last, self.command
        lateral = np.empty(self.n)
        heading_err = np.empty(self.n)
        for k in range(self.n):
            lateral[k], heading_err[k] = self._final_offsets(first[k], last[k])
        has_progress = c.linear_speed_mps > 0 or c.omega_radps != 0
        overshoot = np.maximum(self._peak_progress - 1.0, 0.0) * 100.0
        return {
            "rise_time_s": self._rise.copy(),
            "overshoot_pct": overshoot if has_progress else np.full(self.n, np.nan),
            "final_velocity_error_mps": np.hypot(
                last[:, _C["vx_mps"]] - c.vx_mps, last[:, _C["vy_mps"]] - c.vy_mps
            ),
            "final_omega_error_radps": last[:, _C["omega_radps"]] - c.omega_radps,
            "final_lateral_offset_m": lateral,
            "heading_error_rad": heading_err,
            "peak_current_a": self._peak_current.copy(),
            "peak_slip_mps": self._peak_slip.copy(),
            "energy_drawn_j": self._energy.copy(),
            "final_vx_mps": last[:, _C["vx_mps"]].copy(),
            "final_vy_mps": last[:, _C["vy_mps"]].copy(),
            "final_omega_radps": last[:, _C["omega_radps"]].copy(),
        }

    def _final_offsets(self, first: np.ndarray, last: np.ndarray) -> tuple[float, float]:
        """Signed lateral offset (left of the ideal direction, m) and heading error (rad)."""
        c = self.command
        xi, yi, hi = ideal_pose(
            c, first[_C["x_m"]], first[_C["y_m"]], first[_C["heading_rad"]], last[0] - first[0]
        )
        dx, dy = last[_C["x_m"]] - xi, last[_C["y_m"]] - yi
        heading_err = float(wrap_angle(np.array(last[_C["heading_rad"]] - hi)))
        speed = c.linear_speed_mps
        if speed == 0:
            return math.hypot(dx, dy), heading_err
        ux = (c.vx_mps * math.cos(hi) - c.vy_mps * math.sin(hi)) / speed
        uy = (c.vx_mps * math.sin(hi) + c.vy_mps * math.cos(hi)) / speed
        return ux * dy - uy * dx, heading_err


def trace_metrics(rows: np.ndarray, command: BodyCommand) -> dict[str, float]:
    """Metrics of one robot's whole trace, rows of shape (T, len(TRACE_COLUMNS))."""
    acc = MetricsAccumulator(command, 1)
    for row in np.atleast_2d(rows):
        acc.update(row[np.newaxis, :])
    return {name: float(values[0]) for name, values in acc.result().items()}
