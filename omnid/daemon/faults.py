"""Transport fault knobs: frame drop rate and frame delay, writable while the daemon runs."""

from __future__ import annotations

import random


class FaultKnobs:
    """Transport fault injection, applied to frames in both directions (rx and tx).

    ``drop_rate`` is the probability of losing each frame, ``delay_s`` holds each frame back.
    Writable at runtime (telemetry control requests); the RNG is seeded for repeatable runs.
    """

    def __init__(self, seed: int = 0) -> None:
        self._drop_rate = 0.0
        self._delay_s = 0.0
        self.rng = random.Random(seed)

    @property
    def drop_rate(self) -> float:
        """Probability in [0, 1] that a frame is lost."""
        return self._drop_rate

    @drop_rate.setter
    def drop_rate(self, value: float) -> None:
        if not 0.0 <= float(value) <= 1.0:
            raise ValueError(f"frame drop rate {value!r}: a probability in [0, 1]")
        self._drop_rate = float(value)

    @property
    def delay_s(self) -> float:
        """Delay in s added to every frame (0 = none)."""
        return self._delay_s

    @delay_s.setter
    def delay_s(self, value: float) -> None:
        if not 0.0 <= float(value) <= 10.0:
            raise ValueError(f"frame delay {value!r} s: a number of seconds in [0, 10]")
        self._delay_s = float(value)

    @property
    def active(self) -> bool:
        """Whether any fault is set (checked on the hot path)."""
        return self._drop_rate > 0.0 or self._delay_s > 0.0

    def drop(self) -> bool:
        """Draw whether the next frame is lost."""
        return self._drop_rate > 0.0 and self.rng.random() < self._drop_rate
