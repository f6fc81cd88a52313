"""The kicker's capacitor and pulse (pure): charging at constant power, an RC discharge.

A charger of power P fills the capacitor's energy E = C V^2 / 2 at dE/dt = P up to
C V_max^2 / 2. A pulse of length t through a coil of resistance R leaves V exp(-t / (R C)),
so it releases E(t) = C V^2 (1 - exp(-2 t / (R C))) / 2; the ball gets efficiency x E(t) as
kinetic energy: v = sqrt(2 efficiency E / m).
"""

from __future__ import annotations

import math

from omnid.physics.world_params import KickerParams


def charged_voltage_v(params: KickerParams, voltage_v: float, dt_s: float) -> float:
    """Capacitor voltage after charging for ``dt_s`` from ``voltage_v``."""
    c = params.capacitance_f
    e = 0.5 * c * voltage_v * voltage_v + params.charger_power_w * max(dt_s, 0.0)
    return min(math.sqrt(2.0 * e / c), params.max_voltage_v)


def pulse(params: KickerParams, voltage_v: float, pulse_s: float) -> tuple[float, float]:
    """(energy released, J; voltage after, V) of a pulse of ``pulse_s`` from ``voltage_v``."""
    tau = params.coil_resistance_ohm * params.capacitance_f
    after = voltage_v * math.exp(-max(pulse_s, 0.0) / tau)
    released = 0.5 * params.capacitance_f * (voltage_v * voltage_v - after * after)
    return released, after


def kick_speed_mps(params: KickerParams, energy_j: float, ball_mass_kg: float) -> float:
    """Speed the ball leaves the plate with (relative to the plate) for ``energy_j`` released."""
    return math.sqrt(2.0 * params.efficiency * max(energy_j, 0.0) / ball_mass_kg)
