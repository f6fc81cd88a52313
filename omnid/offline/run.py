"""Drive a batch of robots from rest with a constant body-velocity command and sample it."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from omnid.offline.metrics import BodyCommand
from omnid.offline.progress import Progress
from omnid.trace import sample_rows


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


def run_batch(
    params: Sequence[Any],
    command: BodyCommand,
    sampling: Sampling,
    on_rows: Callable[[np.ndarray], None],
    progress: Progress | None = None,
) -> None:
    """Simulate ``params`` (one robot each) from rest; call ``on_rows`` with each (N, C) sample."""
    from omnid.physics import MODE_SPEED, Robots, body_to_motor_radps

    robots = Robots(list(params))
    robots.mode[:] = MODE_SPEED
    robots.target_motor_radps[:] = np.stack(
        [
            body_to_motor_radps(p, command.vx_mps, command.vy_mps, command.omega_radps)
            for p in params
        ]
    )
    on_rows(sample_rows(robots))
    for k in range(sampling.samples):
        robots.tick(count=sampling.ticks_per_sample)
        on_rows(sample_rows(robots))
        if progress is not None:
            progress.update((k + 1) * sampling.period_s)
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
