"""The world step (numba): the robots of a world, their ball, and the contacts between them.

A world advances tick by tick: each robot's firmware, then per substep every robot's chassis
(:func:`omnid.physics.kernel.substep`), the ball on the floor or in flight, and one contact
solve. Contacts are sequential impulses (normal with restitution, Coulomb friction) between
circles, walls, posts and boxes, so they change the chassis velocities inside the same
substep as the wheel forces; the wheels then slip against the new chassis motion. Penetration
beyond :data:`~omnid.physics.world_contacts.SLOP_M` is pushed out after the velocities (the
contacts are :mod:`~omnid.physics.world_contacts`). Fixed loop order: bit-identical
reruns, serial or over threads (one world per thread).
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from omnid.physics.jit import jit
from omnid.physics.kernel import NWK, control_all, finish_tick, substep
from omnid.physics.layout import (
    P_PERIOD,
    P_SUBSTEPS,
)
from omnid.physics.world_contacts import detect, gather, push_event, push_out, scatter, solve
from omnid.physics.world_layout import (
    B_GOAL,
    B_VX,
    B_VY,
    B_VZ,
    B_WX,
    B_WY,
    B_X,
    B_Y,
    B_Z,
    EV_GOAL,
    F_BALL_IR,
    F_BALL_ON,
    F_BALL_R,
    F_CRR,
    F_EFLOOR,
    F_G,
    F_GOAL_H,
    F_GOAL_HW,
    F_HALF_L,
    F_MUS,
)

#: a ball landing slower than this stays on the floor, m/s
LAND_MPS = 0.2
#: contact-point slip below which the ball counts as rolling, m/s
ROLL_MPS = 1e-9


@jit(inline="always")
def _ball_floor(f, ball, h):
    """The ball over one substep: flight under gravity and bounces, or sliding then rolling.

    On the floor the contact point slips at v_c = v + w x (-r z); sliding friction mu m g
    acts against it and also spins the ball, so v_c falls at mu g (1 + 1/ir) until the ball
    rolls (v = v0 / (1 + ir) from a ball kicked without spin). A rolling ball decelerates at
    c_rr g with its spin kept at rolling.
    """
    g = f[F_G]
    rb = f[F_BALL_R]
    ir = f[F_BALL_IR]
    budget = 0.0
    if ball[B_Z] > 0.0 or ball[B_VZ] > 0.0:
        ball[B_VZ] -= g * h
        ball[B_X] += h * ball[B_VX]
        ball[B_Y] += h * ball[B_VY]
        ball[B_Z] += h * ball[B_VZ]
        if ball[B_Z] > 0.0:
            return
        vin = -ball[B_VZ]
        ball[B_Z] = 0.0
        up = f[F_EFLOOR] * vin
        ball[B_VZ] = up if up > LAND_MPS else 0.0
        budget = f[F_MUS] * (vin + ball[B_VZ])
    else:
        ball[B_X] += h * ball[B_VX]
        ball[B_Y] += h * ball[B_VY]
        budget = f[F_MUS] * g * h
    vcx = ball[B_VX] - rb * ball[B_WY]
    vcy = ball[B_VY] + rb * ball[B_WX]
    sp = math.sqrt(vcx * vcx + vcy * vcy)
    if sp > ROLL_MPS:
        kfac = 1.0 + 1.0 / ir
        dv = min(sp / kfac, budget)
        dvx, dvy = -dv * vcx / sp, -dv * vcy / sp
        ball[B_VX] += dvx
        ball[B_VY] += dvy
        if dv * kfac >= sp:  # reached rolling: the spin that rolls exactly
            ball[B_WY] = ball[B_VX] / rb
            ball[B_WX] = -ball[B_VY] / rb
        else:
            ball[B_WX] += dvy / (ir * rb)
            ball[B_WY] -= dvx / (ir * rb)
    elif ball[B_Z] == 0.0 and ball[B_VZ] == 0.0:
        v = math.sqrt(ball[B_VX] ** 2 + ball[B_VY] ** 2)
        if v > 0.0:
            scale = max(v - f[F_CRR] * g * h, 0.0) / v
            ball[B_VX] *= scale
            ball[B_VY] *= scale
        ball[B_WY] = ball[B_VX] / rb
        ball[B_WX] = -ball[B_VY] / rb


@jit(inline="always")
def _goal(f, ball, ev, nev, w, tick):
    """A goal once per crossing: the whole ball past a goal line, between the posts and under
    the crossbar; the ball counts again only after it is back in the field."""
    hl = f[F_HALF_L]
    rb = f[F_BALL_R]
    x = ball[B_X]
    if ball[B_GOAL] == 0.0:
        if (
            abs(x) - rb > hl
            and abs(ball[B_Y]) < f[F_GOAL_HW]
            and ball[B_Z] + 2.0 * rb <= f[F_GOAL_H]
        ):
            side = 1.0 if x > 0.0 else -1.0
            ball[B_GOAL] = side
            push_event(ev, nev, w, tick, EV_GOAL, -1, -1, side)
    elif abs(x) + rb < hl:
        ball[B_GOAL] = 0.0


@jit()
def _world_one(
    P,
    S,
    mode,
    opened,
    stuck,
    limited,
    vsat,
    enc,
    rejects,
    count,
    tick0,
    wk,
    F,
    B,
    OB,
    NOBS,
    starts,
    w,
    bd,
    ct,
    touching,
    EV,
    NEVS,
    CF,
):
    """Advance world ``w`` by ``count`` controller periods."""
    r0 = starts[w]
    nr = starts[w + 1] - r0
    f = F[w]
    ball = B[w]
    ob = OB[w]
    nob = NOBS[w]
    has_ball = f[F_BALL_ON] > 0.0
    nsub = int(P[r0, P_SUBSTEPS])
    h = P[r0, P_PERIOD] / nsub
    share = 1.0 / (h * nsub)
    for k in range(count):
        tick = tick0 + k
        for i in range(nr):
            r = r0 + i
            rejects[r] += control_all(P[r], S[r], mode[r], enc[r], limited[r], vsat[r], tick)
            CF[r, 0] = 0.0
            CF[r, 1] = 0.0
            CF[r, 2] = 0.0
        for _ in range(nsub):
            for i in range(nr):
                r = r0 + i
                substep(P[r], S[r], mode[r], opened[r], wk, h, limited[r])
            if has_ball:
                _ball_floor(f, ball, h)
            gather(P, S, f, ball, r0, nr, bd)
            nc = detect(f, ob, nob, ball, nr, bd, ct, touching, EV, NEVS, w, r0, tick)
            if nc > 0:
                solve(bd, ct, nc)
                push_out(bd, ct, nc)
                scatter(S, ball, r0, nr, bd, has_ball, CF, share)
            if has_ball:
                _goal(f, ball, EV, NEVS, w, tick)
        for i in range(nr):
            r = r0 + i
            finish_tick(P[r], S[r], stuck[r], enc[r])


@jit()
def advance_world(
    P,
    S,
    mode,
    opened,
    stuck,
    limited,
    vsat,
    enc,
    rejects,
    count,
    tick0,
    wk,
    F,
    B,
    OB,
    NOBS,
    starts,
    BD,
    CT,
    TOUCH,
    EV,
    NEVS,
    CF,
):
    """Advance every world (and so every robot of the batch) by ``count`` periods."""
    for w in range(F.shape[0]):
        _world_one(
            P,
            S,
            mode,
            opened,
            stuck,
            limited,
            vsat,
            enc,
            rejects,
            count,
            tick0,
            wk,
            F,
            B,
            OB,
            NOBS,
            starts,
            w,
            BD[w],
            CT[w],
            TOUCH[w],
            EV,
            NEVS,
            CF,
        )


@jit(parallel=True)
def advance_world_parallel(
    P,
    S,
    mode,
    opened,
    stuck,
    limited,
    vsat,
    enc,
    rejects,
    count,
    tick0,
    F,
    B,
    OB,
    NOBS,
    starts,
    BD,
    CT,
    TOUCH,
    EV,
    NEVS,
    CF,
):
    """:func:`advance_world` with the worlds spread over numba's threads (bit-identical)."""
    for w in prange(F.shape[0]):
        wk = np.empty((NWK, 3))
        _world_one(
            P,
            S,
            mode,
            opened,
            stuck,
            limited,
            vsat,
            enc,
            rejects,
            count,
            tick0,
            wk,
            F,
            B,
            OB,
            NOBS,
            starts,
            w,
            BD[w],
            CT[w],
            TOUCH[w],
            EV,
            NEVS,
            CF,
        )
