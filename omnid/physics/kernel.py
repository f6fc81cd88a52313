"""One robot's physics (numba): PID firmware, motor bridge, slip, friction and chassis.

One source of truth for the equations: :func:`terms` evaluates the right-hand side of one
robot (forces, torques and their secant slopes); :func:`substep` integrates it
semi-implicitly, :func:`control_all` and :func:`finish_tick` are the firmware's tick, and
:func:`derivative` exposes the equations to an ODE solver (the solve_ivp reference). The loops
over a batch are in :mod:`omnid.physics.batch_step`.
"""

from __future__ import annotations

import math

import numpy as np

from omnid.physics.friction import LINEAR, friction_secant
from omnid.physics.jit import jit
from omnid.physics.layout import (
    FX,
    FY,
    HEADING,
    OMEGA,
    P_AMBIENT,
    P_AW,
    P_COUL,
    P_CPR,
    P_CTH,
    P_DIST,
    P_EFF,
    P_ETX,
    P_ETY,
    P_FMODEL,
    P_INERTIA,
    P_JM,
    P_KT,
    P_KU,
    P_LT,
    P_MASS,
    P_MU,
    P_MUROLL,
    P_MUSLIDE,
    P_N,
    P_PERIOD,
    P_RADIUS,
    P_RATIO,
    P_RES,
    P_RTH,
    P_SEED,
    P_SMOOTH,
    P_SUPPLY,
    P_TEMPCO,
    P_TREF,
    P_VC,
    P_VISC,
    TWO_PI,
    VX,
    VY,
    W_ANGLE,
    W_CUR,
    W_FORCE,
    W_ILIM,
    W_INTEG,
    W_ITGT,
    W_KD,
    W_KI,
    W_KP,
    W_MEAS,
    W_MOTOR,
    W_NOISE,
    W_NORMAL,
    W_READING,
    W_SLIP,
    W_TARGET,
    W_TEMP,
    W_UCMD,
    W_VOLT,
    W_WHEEL,
    X,
    Y,
)
from omnid.physics.modes import MODE_BRAKE, MODE_FREE, MODE_SPEED, MODE_TORQUE

#: rows of the (NWK, 3) per-wheel scratch array
(K_F, K_SEC, K_TNET, K_DAMP, K_EFF, K_CUR, K_VOLT, K_LIM, K_ROLL, K_RES, K_ALPHA, K_BETA) = range(
    12
)
NWK = 12
#: layout of the ODE state vector used by :func:`derivative`
NY = 15

_GOLD = np.uint64(0x9E3779B97F4A7C15)
_C1 = np.uint64(0xBF58476D1CE4E5B9)
_C2 = np.uint64(0x94D049BB133111EB)
_C3 = np.uint64(0xD6E8FEB86659FD93)
_S11, _S27, _S30, _S31 = np.uint64(11), np.uint64(27), np.uint64(30), np.uint64(31)
_U53 = 1.0 / 9007199254740992.0


@jit(inline="always")
def _mix(z: np.uint64) -> np.uint64:
    """splitmix64 finaliser."""
    z = (z ^ (z >> _S30)) * _C1
    z = (z ^ (z >> _S27)) * _C2
    return z ^ (z >> _S31)


@jit(inline="always")
def gauss(seed: float, tick: int, wheel: int) -> float:
    """Standard normal sample keyed by (seed, tick, wheel): the same for a robot in any batch."""
    z = np.uint64(int(seed)) * _GOLD + np.uint64(tick) * _C3 + np.uint64(wheel + 1) * _C1
    u1 = (float(_mix(z) >> _S11) + 1.0) * _U53
    u2 = float(_mix(z ^ _C2) >> _S11) * _U53
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(TWO_PI * u2)


@jit(inline="always")
def _rho(p):
    """Ground speed per motor radian, m/rad: wheel radius over the total gear ratio."""
    return p[P_RADIUS] / p[P_RATIO]


@jit(inline="always")
def _slip(p, j, rho, w, vx, vy, om):
    """Slip velocity of wheel ``j`` (eq. 5): rim speed minus the contact point's ground speed."""
    return rho * w - (p[P_ETX + j] * vx + p[P_ETY + j] * vy + p[P_DIST] * om)


@jit(inline="always")
def _resistance(p, j, temp):
    """Winding resistance of wheel ``j`` at winding temperature ``temp`` (linear tempco,
    floored at 5 %)."""
    return p[P_RES + j] * max(1.0 + p[P_TEMPCO] * (temp - p[P_TREF]), 0.05)


@jit(inline="always")
def _net_heat_w(p, i, res, temp):
    """Net heat flow into the winding, W: I^2 R minus the loss to ambient; C dT/dt equals it."""
    return i * i * res - (temp - p[P_AMBIENT]) / p[P_RTH]


@jit(inline="always")
def bridge(
    mode: int,
    opened: bool,
    ucmd: float,
    w: float,
    res: float,
    ku: float,
    ilim: float,
    supply: float,
    itgt: float,
) -> tuple:
    """H-bridge and winding: (current, terminal voltage, dI/dw, current-limited).

    Free-wheel or an open circuit carries no current; brake shorts the terminals; speed mode
    applies the PID voltage, reduced so |I| <= ilim unless the supply cannot hold it; torque
    mode makes the current follow ``itgt`` (:func:`current_loop`).
    """
    if opened or (mode != MODE_SPEED and mode != MODE_BRAKE and mode != MODE_TORQUE):
        return 0.0, 0.0, 0.0, False
    if mode == MODE_BRAKE:
        return -ku * w / res, 0.0, -ku / res, False
    if not ilim > 0.0:
        return 0.0, 0.0, 0.0, False
    if mode == MODE_TORQUE:
        return current_loop(itgt, w, res, ku, ilim, supply)
    i = (ucmd - ku * w) / res
    if abs(i) <= ilim:
        return i, ucmd, -ku / res, False
    u = ku * w + (res * ilim if i > 0.0 else -res * ilim)
    if abs(u) > supply:
        u = supply if u > 0.0 else -supply
        return (u - ku * w) / res, u, -ku / res, False
    return (ilim if i > 0.0 else -ilim), u, 0.0, True


@jit(inline="always")
def current_loop(itgt: float, w: float, res: float, ku: float, ilim: float, supply: float) -> tuple:
    """Ideal current controller: (current, terminal voltage, dI/dw, current-limited).

    The target is clamped to +-ilim and the terminal voltage set to K_u w + R I; where that
    passes the supply the voltage stays at +-supply and the current is what it drives
    (back-EMF limits the current at speed). A non-finite target gives no current.
    """
    if not math.isfinite(itgt):
        return 0.0, 0.0, 0.0, False
    i = min(max(itgt, -ilim), ilim)
    u = ku * w + res * i
    if abs(u) > supply:
        u = supply if u > 0.0 else -supply
        return (u - ku * w) / res, u, -ku / res, False
    return i, u, 0.0, i != itgt


@jit(inline="always")
def terms(p, s, mode, opened, wk):
    """Right-hand side pieces of one robot; per-wheel values into ``wk``; returns (Fx, Fy, Mz).

    Slip v_s = R w_wheel - (e_theta . v + r omega); traction F = N f(v_s) along e_theta.
    """
    vx, vy, om = s[VX], s[VY], s[OMEGA]
    rho = _rho(p)
    fmodel = int(p[P_FMODEL])
    fx = 0.0
    fy = 0.0
    mz = 0.0
    for j in range(3):
        etx, ety = p[P_ETX + j], p[P_ETY + j]
        w = s[W_MOTOR + j]
        n = s[W_NORMAL + j]
        vs = _slip(p, j, rho, w, vx, vy, om)
        f, sec = friction_secant(fmodel, p[P_MU], p[P_VC], p[P_MUSLIDE], vs)
        force = n * f
        froll = 0.0
        kroll = 0.0
        if p[P_MUROLL] > 0.0:
            fr, sr = friction_secant(LINEAR, p[P_MUROLL], p[P_VC], 0.0, ety * vx - etx * vy)
            froll = -n * fr
            kroll = n * sr
        # efficiency in the direction the power flows, ramped through w = 0 (continuous,
        # and (c - 1) F w >= 0 so the gear never creates energy)
        sig = min(max(w / p[P_SMOOTH], -1.0), 1.0) * (1.0 if force > 0.0 else -1.0)
        c = 1.0 + sig * (1.0 / p[P_EFF] - 1.0) if sig >= 0.0 else 1.0 + sig * (1.0 - p[P_EFF])
        res = _resistance(p, j, s[W_TEMP + j])
        i, u, di, lim = bridge(
            mode[j],
            opened[j],
            s[W_UCMD + j],
            w,
            res,
            p[P_KU + j],
            s[W_ILIM + j],
            p[P_SUPPLY],
            s[W_ITGT + j],
        )
        coul = p[P_COUL + j] / max(abs(w), p[P_SMOOTH])
        tnet = p[P_KT + j] * i - (coul + p[P_VISC + j]) * w - c * rho * force
        wk[K_F, j] = force
        wk[K_SEC, j] = n * sec
        wk[K_TNET, j] = tnet
        wk[K_DAMP, j] = coul + p[P_VISC + j] - p[P_KT + j] * di
        wk[K_EFF, j] = c
        wk[K_CUR, j] = i
        wk[K_VOLT, j] = u
        wk[K_LIM, j] = 1.0 if lim else 0.0
        wk[K_ROLL, j] = kroll
        wk[K_RES, j] = res
        fx += force * etx + froll * ety
        fy += force * ety - froll * etx
        mz += p[P_DIST] * force
    return fx, fy, mz


@jit(inline="always")
def _solve3(a00, a01, a02, a11, a12, a22, b0, b1, b2):
    """Solve the symmetric positive definite 3x3 system by cofactors."""
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    inv = 1.0 / (a00 * c00 + a01 * c01 + a02 * c02)
    return (
        (c00 * b0 + c01 * b1 + c02 * b2) * inv,
        (c01 * b0 + c11 * b1 + c12 * b2) * inv,
        (c02 * b0 + c12 * b1 + c22 * b2) * inv,
    )


@jit(inline="always")
def _update_loads(p, s):
    """Wheel loads: static loads plus load transfer from the last net ground force, >= 0."""
    for j in range(3):
        n = p[P_N + j] + p[P_LT + 2 * j] * s[FX] + p[P_LT + 2 * j + 1] * s[FY]
        s[W_NORMAL + j] = max(n, 0.0)


@jit(inline="always")
def _implicit(p, wk, h, fx, fy, mz):
    """Backward-Euler velocity increments (d_vx, d_vy, d_omega) with frozen secants.

    Motor unknowns are eliminated per wheel (dw = alpha + beta a . dq, kept in ``wk``),
    leaving a 3x3 SPD system for the body velocity increment dq.
    """
    jm = p[P_JM]
    rho = _rho(p)
    r = p[P_DIST]
    a00, a01, a02, a11, a12, a22 = p[P_MASS], 0.0, 0.0, p[P_MASS], 0.0, p[P_INERTIA]
    b0, b1, b2 = fx, fy, mz
    for j in range(3):
        ax, ay = p[P_ETX + j], p[P_ETY + j]
        k = wk[K_SEC, j]
        damp = jm + h * wk[K_DAMP, j]
        den = damp + h * wk[K_EFF, j] * rho * rho * k
        alpha = h * wk[K_TNET, j] / den
        wk[K_ALPHA, j] = alpha
        wk[K_BETA, j] = h * wk[K_EFF, j] * rho * k / den
        g = h * k * damp / den
        kr = h * wk[K_ROLL, j]
        a00 += g * ax * ax + kr * ay * ay
        a01 += g * ax * ay - kr * ax * ay
        a02 += g * ax * r
        a11 += g * ay * ay + kr * ax * ax
        a12 += g * ay * r
        a22 += g * r * r
        q = k * rho * alpha
        b0 += q * ax
        b1 += q * ay
        b2 += q * r
    return _solve3(a00, a01, a02, a11, a12, a22, h * b0, h * b1, h * b2)


@jit(inline="always")
def _cap_traction(p, s, wk, d0, d1, d2):
    """Freeze at +-mu_max N the traction of wheels whose linearised force would exceed it.

    Returns the change of (Fx, Fy, Mz) and whether any wheel was capped.
    """
    rho = _rho(p)
    r = p[P_DIST]
    dfx, dfy, dmz = 0.0, 0.0, 0.0
    capped = False
    for j in range(3):
        ax, ay = p[P_ETX + j], p[P_ETY + j]
        k = wk[K_SEC, j]
        if k == 0.0:
            continue
        dq = ax * d0 + ay * d1 + r * d2
        w = s[W_MOTOR + j] + wk[K_ALPHA, j] + wk[K_BETA, j] * dq
        vs = _slip(p, j, rho, w, s[VX] + d0, s[VY] + d1, s[OMEGA] + d2)
        cap = p[P_MU] * s[W_NORMAL + j]
        if abs(k * vs) > cap:
            df = (cap if vs > 0.0 else -cap) - wk[K_F, j]
            wk[K_F, j] += df
            wk[K_SEC, j] = 0.0
            wk[K_TNET, j] -= wk[K_EFF, j] * rho * df
            dfx += df * ax
            dfy += df * ay
            dmz += df * r
            capped = True
    return dfx, dfy, dmz, capped


@jit(inline="always")
def substep(p, s, mode, opened, wk, h, limited):
    """Advance one robot by ``h`` seconds, linearly implicit in the slip and motor damping.

    Friction secants and motor damping enter a backward-Euler step (:func:`_implicit`);
    a wheel whose linearised traction would pass mu_max N is held at that limit and the
    step solved again. The omega x v term is an exact rotation of the body velocity, so it
    never creates kinetic energy.
    """
    _update_loads(p, s)
    fx, fy, mz = terms(p, s, mode, opened, wk)
    d0, d1, d2 = _implicit(p, wk, h, fx, fy, mz)
    for _ in range(3):
        dfx, dfy, dmz, capped = _cap_traction(p, s, wk, d0, d1, d2)
        if not capped:
            break
        fx += dfx
        fy += dfy
        mz += dmz
        d0, d1, d2 = _implicit(p, wk, h, fx, fy, mz)
    _commit(p, s, wk, h, d0, d1, d2, limited)
    s[FX], s[FY] = fx, fy


@jit(inline="always")
def _commit(p, s, wk, h, d0, d1, d2, limited):
    """Apply the velocity increments; integrate pose, motor angles and winding temperature."""
    r = p[P_DIST]
    om = s[OMEGA] + d2
    vx = s[VX] + d0
    vy = s[VY] + d1
    t = 0.5 * h * om  # Cayley rotation by -h omega: norm-preserving
    cr = (1.0 - t * t) / (1.0 + t * t)
    sr = 2.0 * t / (1.0 + t * t)
    s[VX] = cr * vx + sr * vy
    s[VY] = cr * vy - sr * vx
    s[OMEGA] = om
    head = s[HEADING] + 0.5 * h * om
    ch, sh = math.cos(head), math.sin(head)
    s[X] += h * (ch * s[VX] - sh * s[VY])
    s[Y] += h * (sh * s[VX] + ch * s[VY])
    s[HEADING] += h * om
    for j in range(3):
        ax, ay = p[P_ETX + j], p[P_ETY + j]
        w = s[W_MOTOR + j] + wk[K_ALPHA, j] + wk[K_BETA, j] * (ax * d0 + ay * d1 + r * d2)
        s[W_MOTOR + j] = w
        s[W_ANGLE + j] += h * w
        i = wk[K_CUR, j]
        temp = s[W_TEMP + j]
        s[W_TEMP + j] = temp + h * _net_heat_w(p, i, wk[K_RES, j], temp) / p[P_CTH]
        s[W_CUR + j] = i
        s[W_VOLT + j] = wk[K_VOLT, j]
        if wk[K_LIM, j] > 0.0:
            limited[j] = True


@jit(inline="always")
def control(p, s, j, mode, count, limited_before, tick):
    """One PID period of wheel ``j``'s firmware; returns (output saturated, input rejected).

    Speed is measured from the (possibly noisy) encoder count difference over the period;
    the derivative acts on the measured speed; anti-windup holds the integrator while the
    output is limited in the direction of the error.
    """
    period = p[P_PERIOD]
    reading = float(count)
    noise = s[W_NOISE + j]
    if noise > 0.0:
        reading += noise * gauss(p[P_SEED], tick, j)
    meas_old = s[W_MEAS + j]
    meas = (reading - s[W_READING + j]) * (TWO_PI / (p[P_CPR] * period))
    s[W_READING + j] = reading
    s[W_MEAS + j] = meas
    target, kp, ki, kd = s[W_TARGET + j], s[W_KP + j], s[W_KI + j], s[W_KD + j]
    if mode != MODE_SPEED:
        s[W_INTEG + j] = 0.0
        s[W_UCMD + j] = 0.0
        return False, mode == MODE_TORQUE and not math.isfinite(s[W_ITGT + j])
    if not (math.isfinite(target) and math.isfinite(kp + ki + kd) and min(kp, ki, kd) >= 0.0):
        s[W_INTEG + j] = 0.0
        s[W_UCMD + j] = 0.0
        return False, True
    supply = p[P_SUPPLY]
    err = target - meas
    integ = s[W_INTEG + j]
    u_raw = kp * err + integ - kd * (meas - meas_old) / period
    u = min(max(u_raw, -supply), supply)
    saturated = u != u_raw
    if p[P_AW] > 0.0:
        if not ((saturated or limited_before) and err * u_raw > 0.0):
            integ += ki * err * period
        integ = min(max(integ, -supply), supply)
    else:
        integ += ki * err * period
    s[W_INTEG + j] = integ
    s[W_UCMD + j] = u
    return saturated, False


@jit(inline="always")
def finish_tick(p, s, stuck, enc):
    """End of a controller period: encoder counts, wheel speeds, exact slip and force outputs."""
    rho = _rho(p)
    fmodel = int(p[P_FMODEL])
    for j in range(3):
        w = s[W_MOTOR + j]
        s[W_WHEEL + j] = w / p[P_RATIO]
        if not stuck[j]:
            enc[j] = np.int64(math.floor(s[W_ANGLE + j] * p[P_CPR] / TWO_PI))
        vs = _slip(p, j, rho, w, s[VX], s[VY], s[OMEGA])
        f, _ = friction_secant(fmodel, p[P_MU], p[P_VC], p[P_MUSLIDE], vs)
        s[W_SLIP + j] = vs
        s[W_FORCE + j] = s[W_NORMAL + j] * f


@jit(inline="always")
def control_all(p, s, mode, enc, limited, vsat, tick):
    """Run the three wheels' firmware for one period; returns the number of rejected inputs."""
    rejected = 0
    for j in range(3):
        sat, bad = control(p, s, j, mode[j], enc[j], limited[j], tick)
        vsat[j] = sat
        limited[j] = False
        if bad or mode[j] < MODE_FREE or mode[j] > MODE_TORQUE:
            rejected += 1
    return rejected


@jit()
def derivative(p, s, mode, opened, wk, y, dy):
    """dy/dt of the continuous model for ODE solvers, y = (x, y, heading, vx, vy, omega,
    motor_radps[3], motor_angle_rad[3], temperature_c[3]), the PID voltage held in ``s``."""
    s[X], s[Y], s[HEADING], s[VX], s[VY], s[OMEGA] = y[0], y[1], y[2], y[3], y[4], y[5]
    for j in range(3):
        s[W_MOTOR + j] = y[6 + j]
        s[W_ANGLE + j] = y[9 + j]
        s[W_TEMP + j] = y[12 + j]
    _update_loads(p, s)
    fx, fy, mz = terms(p, s, mode, opened, wk)
    ch, sh = math.cos(y[2]), math.sin(y[2])
    dy[0] = ch * y[3] - sh * y[4]
    dy[1] = sh * y[3] + ch * y[4]
    dy[2] = y[5]
    dy[3] = fx / p[P_MASS] + y[5] * y[4]
    dy[4] = fy / p[P_MASS] - y[5] * y[3]
    dy[5] = mz / p[P_INERTIA]
    for j in range(3):
        i = wk[K_CUR, j]
        dy[6 + j] = wk[K_TNET, j] / p[P_JM]
        dy[9 + j] = y[6 + j]
        dy[12 + j] = _net_heat_w(p, i, wk[K_RES, j], y[12 + j]) / p[P_CTH]
