"""Drive a batch of robots from rest with a constant body-velocity command and sample it."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from omnid.offline.metrics import BodyCommand, MetricsAccumulator
from omnid.offline.progress import Progress
from omnid.trace import TRACE_COLUMNS, sample_rows, state_columns

if TYPE_CHECKING:
    from omnid.physics import Robots


@dataclass(frozen=True)
class Sampling:
    """How a run is sampled: controller ticks per sample and number of samples after t = 0."""

    ticks_per_sample: int
    samples: int
    period_s: float


def plan_sampling(rate_hz: float, duration_s: float, sample_period_s: float) -> Sampling:
    """Check that the sample period is a whole number of controller periods; ValueError if not."""
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"--duration {duration_s}: a finite number of seconds > 0")
    if not (math.isfinite(sample_period_s) and sample_period_s > 0):
        raise ValueError(f"--sample-period {sample_period_s}: a finite number of seconds > 0")
    ticks = sample_period_s * rate_hz
    whole = round(ticks)
    if whole < 1 or abs(ticks - whole) > 1e-6 * max(1.0, ticks):
        raise ValueError(
            f"--sample-period {sample_period_s:g}: must be a whole multiple of the controller "
            f"period {1.0 / rate_hz:g} s (controller.rate_hz = {rate_hz:g})"
        )
    period = whole / rate_hz
    return Sampling(whole, int(math.floor(duration_s / period + 1e-9)), period)


def common_rate_hz(params: Sequence[Any]) -> float:
    """The controller rate shared by every robot of a batch (ValueError when they differ)."""
    rates = {p.controller.rate_hz for p in params}
    if len(rates) != 1:
        raise ValueError("controller.rate_hz must be the same for every robot of a batch")
    return float(rates.pop())


#: trace values recorded per block (samples x robots x columns): bounds a block to 8 MB
BLOCK_VALUES = 1 << 20


def set_speeds(params: Sequence[Any], command: BodyCommand) -> np.ndarray:
    """Motor set speeds (N, 3) of ``command``; computed once per distinct geometry."""
    from omnid.physics import body_to_motor_radps

    memo: dict[tuple[Any, Any], np.ndarray] = {}
    out = np.empty((len(params), 3))
    for k, p in enumerate(params):
        key = (p.wheels, p.drivetrain)
        speeds = memo.get(key)
        if speeds is None:
            speeds = body_to_motor_radps(p, command.vx_mps, command.vy_mps, command.omega_radps)
            memo[key] = speeds
        out[k] = speeds
    return out


def start_robots(params: Sequence[Any], command: BodyCommand, *, validated: bool = False) -> Robots:
    """A batch at rest, one robot per ``params``, in speed mode with ``command``'s set speeds."""
    from omnid.physics import MODE_SPEED, Robots

    robots = Robots(list(params), validate=not validated)
    robots.mode[:] = MODE_SPEED
    robots.target_motor_radps[:] = set_speeds(params, command)
    return robots


def run_metrics(
    params: Sequence[Any], command: BodyCommand, sampling: Sampling, *, validated: bool = False
) -> MetricsAccumulator:
    """Simulate ``params`` from rest and return the step-response metrics of every robot.

    The samples are folded into the metrics inside the kernel (``MetricsAccumulator.run``):
    no trace is recorded, and the result is the same as feeding :func:`run_batch`'s blocks
    to :meth:`MetricsAccumulator.update`.
    """
    robots = start_robots(params, command, validated=validated)
    acc = MetricsAccumulator(command, robots.n)
    acc.update(sample_rows(robots))
    acc.run(robots, sampling.ticks_per_sample, sampling.samples)
    return acc


def run_batch(
    params: Sequence[Any],
    command: BodyCommand,
    sampling: Sampling,
    on_block: Callable[[np.ndarray], None],
    progress: Progress | None = None,
    *,
    validated: bool = False,
) -> None:
    """Simulate ``params`` (one robot each) from rest; call ``on_block`` with trace samples.

    Each call gets a block (B, N, len(TRACE_COLUMNS)) of consecutive samples in time order,
    the first a single sample at t = 0; the kernel records the samples of a block itself
    (``Robots.tick_recorded``), so no Python runs per sample. ``validated=True`` skips the
    per-robot parameter checks when the caller made them (a sweep checks once per axis).
    """
    robots = start_robots(params, command, validated=validated)
    on_block(sample_rows(robots)[np.newaxis])
    columns = state_columns()
    per_block = max(1, BLOCK_VALUES // (robots.n * len(TRACE_COLUMNS)))
    rate_hz = robots.rate_hz
    done = 0
    while done < sampling.samples:
        count = min(per_block, sampling.samples - done)
        tick0 = robots.ticks
        block = np.empty((count, robots.n, len(TRACE_COLUMNS)))
        block[:, :, 1:] = robots.tick_recorded(sampling.ticks_per_sample, count, columns)
        ticks = [tick0 + (k + 1) * sampling.ticks_per_sample for k in range(count)]
        block[:, :, 0] = np.array([t / rate_hz for t in ticks])[:, np.newaxis]
        on_block(block)
        done += count
        if progress is not None:
            progress.update(done * sampling.period_s)
    if progress is not None:
        progress.close()


def parse_command(text: str) -> BodyCommand:
    """``VX,VY,OMEGA`` (m/s, m/s, rad/s) -> BodyCommand; ValueError naming the problem."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 3:
        raise ValueError(f"--command {text!r}: expected VX,VY,OMEGA (m/s, m/s, rad/s)")
    try:
        vx, vy, w = (float(p) for p in parts)
    except ValueError:
        raise ValueError(f"--command {text!r}: VX,VY,OMEGA must be numbers") from None
    if not all(math.isfinite(v) for v in (vx, vy, w)):
        raise ValueError(f"--command {text!r}: values must be finite")
    return BodyCommand(vx, vy, w)
