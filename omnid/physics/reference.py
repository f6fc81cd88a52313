"""Reference integration of one robot by ``scipy.integrate.solve_ivp`` on the kernel's RHS.

The firmware (PID, encoder) runs at the controller rate exactly as in :func:`batch_step.advance`;
between controller updates the continuous model :func:`kernel.derivative` is integrated by
an adaptive solver instead of the semi-implicit substeps. Used to check and benchmark the
kernel; scipy is imported lazily (it is a test/benchmark dependency only).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from omnid.physics import layout as L
from omnid.physics.kernel import K_CUR, K_LIM, K_VOLT, NY, control_all, derivative, finish_tick
from omnid.physics.robots import Robots


def _pack_y(s: NDArray[np.float64]) -> NDArray[np.float64]:
    y = np.empty(NY)
    y[0:6] = s[[L.X, L.Y, L.HEADING, L.VX, L.VY, L.OMEGA]]
    y[6:9] = s[L.W_MOTOR : L.W_MOTOR + 3]
    y[9:12] = s[L.W_ANGLE : L.W_ANGLE + 3]
    y[12:15] = s[L.W_TEMP : L.W_TEMP + 3]
    return y


def run_reference(
    robots: Robots, ticks: int, *, method: str = "RK45", rtol: float = 1e-6, atol: float = 1e-9
) -> NDArray[np.float64]:
    """Advance robot 0 of ``robots`` by ``ticks`` periods with solve_ivp; returns (ticks, NY).

    Row k is the ODE state after period k (same layout as :func:`kernel.derivative`'s y).
    Load transfer is not supported (its loads lag one step). The outputs of ``robots`` are
    updated as by ``tick()``.
    """
    from scipy.integrate import solve_ivp

    if robots.n != 1:
        raise ValueError("run_reference integrates a single robot (N = 1)")
    if robots.params(0).robot.load_transfer:
        raise ValueError("run_reference: load transfer makes the RHS depend on the last step")
    p = robots._P[0]
    s = robots._S[0]
    mode, opened = robots.mode[0], robots.open_circuit[0]
    wk = np.zeros_like(robots._wk)
    dy = np.empty(NY)
    period = robots.period_s

    def fun(_t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        derivative(p, s, mode, opened, wk, y, dy)
        return dy.copy()

    out = np.empty((ticks, NY))
    y = _pack_y(s)
    for k in range(ticks):
        t0 = robots.t_s
        robots.rejected_inputs[0] += control_all(
            p,
            s,
            mode,
            robots.encoder_count[0],
            robots.current_limited[0],
            robots.voltage_saturated[0],
            robots.ticks,
        )
        derivative(p, s, mode, opened, wk, y, dy)
        limited = wk[K_LIM] > 0.0  # current limit at the start or the end of the period
        sol = solve_ivp(fun, (t0, t0 + period), y, method=method, rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed at t = {t0:.4f} s: {sol.message}")
        y = sol.y[:, -1].copy()
        derivative(p, s, mode, opened, wk, y, dy)  # writes y back into the state row
        s[L.W_CUR : L.W_CUR + 3] = wk[K_CUR]
        s[L.W_VOLT : L.W_VOLT + 3] = wk[K_VOLT]
        robots.current_limited[0] = limited | (wk[K_LIM] > 0.0)
        finish_tick(p, s, robots.encoder_stuck[0], robots.encoder_count[0])
        robots._tick += 1
        out[k] = y
    return out
