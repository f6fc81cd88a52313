"""Physics test rig: run a scenario and record every controller period."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from omnid.physics import MODE_SPEED, RobotParams, Robots, body_to_motor_radps

FIELDS = (
    "x_m",
    "y_m",
    "heading_rad",
    "vx_mps",
    "vy_mps",
    "omega_radps",
    "slip_mps",
    "force_n",
    "motor_radps",
    "wheel_radps",
    "current_a",
    "voltage_v",
    "temperature_c",
    "normal_force_n",
    "measured_motor_radps",
    "motor_angle_rad",
    "encoder_count",
)


@dataclass
class Trace:
    """Per-period samples of one robot; attributes as in FIELDS, shape (T,) or (T, 3)."""

    t_s: NDArray[np.float64]
    data: dict[str, NDArray[np.float64]]

    def __getattr__(self, name: str) -> NDArray[np.float64]:
        try:
            return self.data[name]
        except KeyError:
            raise AttributeError(name) from None


def drive(
    params: RobotParams,
    command: tuple[float, float, float] = (2.0, 0.0, 0.0),
    duration_s: float = 3.0,
    robots: Robots | None = None,
    index: int = 0,
) -> Trace:
    """Speed-control robot ``index`` to the body-velocity ``command`` and record each period."""
    r = robots if robots is not None else Robots(params)
    r.target_motor_radps[index] = body_to_motor_radps(params, *command)
    r.mode[index] = MODE_SPEED
    return record(r, duration_s, index)


def record(r: Robots, duration_s: float, index: int = 0) -> Trace:
    """Tick ``r`` for ``duration_s`` and record robot ``index`` after each period."""
    ticks = int(round(duration_s / r.period_s))
    rows: dict[str, list[NDArray[np.float64]]] = {f: [] for f in FIELDS}
    t = []
    for _ in range(ticks):
        r.tick()
        t.append(r.t_s)
        for f in FIELDS:
            rows[f].append(np.array(getattr(r, f)[index], dtype=np.float64))
    return Trace(np.array(t), {f: np.array(v) for f, v in rows.items()})
