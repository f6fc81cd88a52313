"""Friction curves mu = f(v_s): odd in the slip velocity, |f| <= mu_max (paper eqs. 9-10).

Each curve returns ``(f, secant)`` where ``secant = f(v) / v`` (its slope at v = 0), which the
integrator uses to treat the stiff slip coupling semi-implicitly; ``secant >= 0`` for every
curve, so friction can only dissipate energy.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnid.physics.jit import jit
from omnid.physics.params import FRICTION_MODELS

LINEAR, ATAN, PEAK = range(3)
_TINY = 1e-300


@jit()
def friction_secant(model: int, mu: float, vc: float, mu_slide: float, v: float) -> tuple:
    """(f(v), f(v)/v) of curve ``model`` with peak ``mu``, scale ``vc`` and slide level."""
    a = abs(v)
    if model == ATAN:
        x = a / vc
        # atan(x)/x -> 1 for small x
        sec = mu * (2.0 / math.pi) / vc * (math.atan(x) / x if x > 1e-8 else 1.0)
    elif model == PEAK:
        # g rises to 1 at v = vc with zero slope there, then decays; beyond vc the curve
        # blends from mu to the slide level: C1 everywhere.
        g_over_v = 2.0 * vc / (a * a + vc * vc)
        sec = mu * g_over_v
        if a > vc:
            sec = mu_slide / max(a, _TINY) + (mu - mu_slide) * g_over_v
    else:
        sec = mu / vc if a <= vc else mu / max(a, _TINY)
    return sec * v, sec


def friction_coefficient(
    model: str, mu_max: float, slip_velocity_mps: float, slide_ratio: float, v_mps: ArrayLike
) -> NDArray[np.float64]:
    """mu for slip velocities ``v_mps`` (array), by model name; the kernel's curve, vectorised."""
    if model not in FRICTION_MODELS:
        raise ValueError(f"friction model {model!r}: one of {', '.join(FRICTION_MODELS)}")
    code = FRICTION_MODELS.index(model)
    v = np.asarray(v_mps, dtype=np.float64)
    flat = np.array(
        [
            friction_secant(code, mu_max, slip_velocity_mps, slide_ratio * mu_max, float(x))[0]
            for x in v.ravel()
        ]
    )
    return flat.reshape(v.shape)
