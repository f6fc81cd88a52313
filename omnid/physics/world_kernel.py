"""The world step (numba): the robots of a world, their ball, and the contacts between them.

A world advances tick by tick: each robot's firmware, then per substep every robot's chassis
(:func:`omnid.physics.kernel.substep`), the ball on the floor or in flight, and one contact
solve. Contacts are sequential impulses (normal with restitution, Coulomb friction) between
circles, walls, posts and boxes, so they change the chassis velocities inside the same
substep as the wheel forces; the wheels then slip against the new chassis motion. Penetration
beyond :data:`SLOP_M` is pushed out after the velocities. Fixed loop order: bit-identical
reruns, serial or over threads (one world per thread).
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from omnid.physics.jit import jit
from omnid.physics.kernel import NWK, control_all, finish_tick, substep
from omnid.physics.layout import (
    HEADING,
    OMEGA,
    P_FOOTPRINT,
    P_INERTIA,
    P_MASS,
    P_PERIOD,
    P_SUBSTEPS,
    VX,
    VY,
    X,
    Y,
)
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
    EV_CONTACT,
    EV_GOAL,
    F_BALL_IR,
    F_BALL_M,
    F_BALL_ON,
    F_BALL_R,
    F_CRR,
    F_EBR,
    F_EBW,
    F_EFLOOR,
    F_ENET,
    F_ERR,
    F_G,
    F_GOAL_H,
    F_GOAL_HW,
    F_HALF_L,
    F_MUR,
    F_MUS,
    F_POST_R,
    F_ROBOT_H,
    OB_CAPSULE,
    OB_PLANE,
    PART_NET,
)

#: penetration left alone (pushed out beyond it), m
SLOP_M = 0.0005
#: share of the penetration beyond the slop pushed out per substep
PUSH_OUT = 0.8
#: approach speeds below this bounce without restitution (resting contact), m/s
REST_MPS = 0.05
#: a ball landing slower than this stays on the floor, m/s
LAND_MPS = 0.2
#: sequential-impulse passes per substep
PASSES = 6
#: contact-point slip below which the ball counts as rolling, m/s
ROLL_MPS = 1e-9
#: columns of the body scratch: x, y, vx, vy, omega, inverse mass, inverse inertia, radius,
#: cos and sin of the heading
(BX, BY, BVX, BVY, BW, BIM, BII, BR, BC, BS) = range(10)
NBODY = 10
#: columns of the contact scratch: a, b, nx, ny, depth, target vn, mu, jn, jt, kn, kt
(CA, CB, CNX, CNY, CDEPTH, CTARGET, CMU, CJN, CJT, CKN, CKT) = range(11)
NCON = 11


@jit(inline="always")
def _static_distance(ob, px, py):
    """Signed distance of point (px, py) to obstacle row ``ob`` and the outward normal."""
    kind = int(ob[0])
    if kind == OB_PLANE:
        nx, ny = ob[1], ob[2]
        return ob[3] - (nx * px + ny * py), -nx, -ny
    if kind == OB_CAPSULE:
        ax, ay, bx, by, rad = ob[1], ob[2], ob[3], ob[4], ob[5]
        dx, dy = bx - ax, by - ay
        ll = dx * dx + dy * dy
        u = 0.0 if ll == 0.0 else min(max(((px - ax) * dx + (py - ay) * dy) / ll, 0.0), 1.0)
        qx, qy = px - (ax + u * dx), py - (ay + u * dy)
        d = math.sqrt(qx * qx + qy * qy)
        if d == 0.0:
            return -rad, 1.0, 0.0
        return d - rad, qx / d, qy / d
    # box
    cx, cy, hl, hw, c, s = ob[1], ob[2], ob[3], ob[4], ob[5], ob[6]
    lx = c * (px - cx) + s * (py - cy)
    ly = -s * (px - cx) + c * (py - cy)
    if abs(lx) < hl and abs(ly) < hw:
        dx, dy = hl - abs(lx), hw - abs(ly)
        if dx < dy:
            nlx, nly, dist = (1.0 if lx >= 0.0 else -1.0), 0.0, -dx
        else:
            nlx, nly, dist = 0.0, (1.0 if ly >= 0.0 else -1.0), -dy
    else:
        qx = lx - min(max(lx, -hl), hl)
        qy = ly - min(max(ly, -hw), hw)
        dist = math.sqrt(qx * qx + qy * qy)
        nlx, nly = qx / dist, qy / dist
    return dist, c * nlx - s * nly, s * nlx + c * nly


@jit(inline="always")
def _static_near(ob, px, py, reach):
    """Whether a body of radius ``reach`` at (px, py) may touch obstacle ``ob`` (no sqrt)."""
    kind = int(ob[0])
    if kind == OB_PLANE:
        return ob[3] - (ob[1] * px + ob[2] * py) < reach
    if kind == OB_CAPSULE:
        ax, ay, bx, by = ob[1], ob[2], ob[3], ob[4]
        lo_x, hi_x = min(ax, bx), max(ax, bx)
        lo_y, hi_y = min(ay, by), max(ay, by)
        r = ob[5] + reach
        return lo_x - r < px < hi_x + r and lo_y - r < py < hi_y + r
    dx, dy = px - ob[1], py - ob[2]
    r = math.sqrt(ob[3] * ob[3] + ob[4] * ob[4]) + reach  # the box's circumcircle
    return dx * dx + dy * dy < r * r


@jit(inline="always")
def _add_contact(ct, nc, a, b, nx, ny, depth, vn, e, mu, kn, kt):
    """Store a contact (normal n pushes body ``a`` away from ``b``); returns the new count."""
    ct[nc, CA] = a
    ct[nc, CB] = b
    ct[nc, CNX] = nx
    ct[nc, CNY] = ny
    ct[nc, CDEPTH] = depth
    ct[nc, CTARGET] = -e * vn if vn < -REST_MPS else 0.0
    ct[nc, CMU] = mu
    ct[nc, CJN] = 0.0
    ct[nc, CJT] = 0.0
    ct[nc, CKN] = kn
    ct[nc, CKT] = kt
    return nc + 1


@jit(inline="always")
def _rel_velocity(bd, a, b, nx, ny):
    """Normal and tangential velocity of body ``a`` relative to ``b`` (-1: static) at contact."""
    tx, ty = -ny, nx
    vx = bd[a, BVX]
    vy = bd[a, BVY]
    vt_spin = -bd[a, BR] * bd[a, BW]
    if b >= 0:
        vx -= bd[b, BVX]
        vy -= bd[b, BVY]
        vt_spin -= bd[b, BR] * bd[b, BW]
    return vx * nx + vy * ny, vx * tx + vy * ty + vt_spin


@jit(inline="always")
def _apply(bd, a, b, nx, ny, jn, jt):
    """Apply impulse jn n + jt t to body ``a`` at its contact point, the opposite to ``b``."""
    tx, ty = -ny, nx
    ix, iy = jn * nx + jt * tx, jn * ny + jt * ty
    bd[a, BVX] += ix * bd[a, BIM]
    bd[a, BVY] += iy * bd[a, BIM]
    bd[a, BW] -= bd[a, BR] * jt * bd[a, BII]
    if b >= 0:
        bd[b, BVX] -= ix * bd[b, BIM]
        bd[b, BVY] -= iy * bd[b, BIM]
        bd[b, BW] -= bd[b, BR] * jt * bd[b, BII]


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
def _event(ev, nev, w, tick, kind, a, b, value):
    """Append an event to world ``w``'s buffer; past its capacity only the count grows."""
    k = nev[w]
    if k < ev.shape[1]:
        ev[w, k, 0] = tick
        ev[w, k, 1] = kind
        ev[w, k, 2] = a
        ev[w, k, 3] = b
        ev[w, k, 4] = value
    nev[w] = k + 1


@jit(inline="always")
def _gather(P, S, f, ball, r0, nr, bd):
    """Bodies of the world into the scratch: robots in field axes, then the ball."""
    for i in range(nr):
        p, s = P[r0 + i], S[r0 + i]
        c, sn = math.cos(s[HEADING]), math.sin(s[HEADING])
        bd[i, BC] = c
        bd[i, BS] = sn
        bd[i, BX] = s[X]
        bd[i, BY] = s[Y]
        bd[i, BVX] = c * s[VX] - sn * s[VY]
        bd[i, BVY] = sn * s[VX] + c * s[VY]
        bd[i, BW] = s[OMEGA]
        bd[i, BIM] = 1.0 / p[P_MASS]
        bd[i, BII] = 1.0 / p[P_INERTIA]
        bd[i, BR] = p[P_FOOTPRINT]
    bd[nr, BX] = ball[B_X]
    bd[nr, BY] = ball[B_Y]
    bd[nr, BVX] = ball[B_VX]
    bd[nr, BVY] = ball[B_VY]
    bd[nr, BW] = 0.0
    bd[nr, BIM] = 1.0 / f[F_BALL_M]
    bd[nr, BII] = 0.0
    bd[nr, BR] = f[F_BALL_R]


@jit(inline="always")
def _detect(f, ob, nob, ball, nr, bd, ct, touching, ev, nev, w, r0, tick):
    """Every pair in contact into ``ct`` (returns the count); contact onsets are events."""
    has_ball = f[F_BALL_ON] > 0.0
    ball_low = ball[B_Z] < f[F_ROBOT_H]
    ball_in_goal_height = ball[B_Z] + 2.0 * f[F_BALL_R] <= f[F_GOAL_H]
    nb = nr + 1 if has_ball else nr
    nc = 0
    for a in range(nb):
        for b in range(a + 1, nb):
            if b == nr and not ball_low:
                touching[a, b] = 0
                continue
            dx, dy = bd[a, BX] - bd[b, BX], bd[a, BY] - bd[b, BY]
            d2 = dx * dx + dy * dy
            reach = bd[a, BR] + bd[b, BR]
            if d2 >= reach * reach or d2 == 0.0:
                if touching[a, b]:
                    touching[a, b] = 0
                continue
            d = math.sqrt(d2)
            depth = reach - d
            if depth <= 0.0:
                touching[a, b] = 0
                continue
            nx, ny = dx / d, dy / d
            vn, _ = _rel_velocity(bd, a, b, nx, ny)
            if b == nr:
                e, mu = f[F_EBR], 0.0
            else:
                e, mu = f[F_ERR], f[F_MUR]
            kn = bd[a, BIM] + bd[b, BIM]
            kt = kn + bd[a, BR] ** 2 * bd[a, BII] + bd[b, BR] ** 2 * bd[b, BII]
            nc = _add_contact(ct, nc, a, b, nx, ny, depth, vn, e, mu, kn, kt)
            if touching[a, b] == 0:
                code_b = -1 if b == nr else r0 + b
                _event(ev, nev, w, tick, EV_CONTACT, r0 + a, code_b, -vn)
            touching[a, b] = 1
        # the goals' posts and nets lie beyond the goal lines: a body well inside skips them
        clear_of_goals = abs(bd[a, BX]) + bd[a, BR] < f[F_HALF_L] - f[F_POST_R]
        for k in range(nob):
            col = nb + k
            part = ob[k, 7]
            # goal pieces stop a ball under the crossbar only; walls and boxes always
            if part > 0.0 and (clear_of_goals or (a == nr and not ball_in_goal_height)):
                if touching[a, col]:
                    touching[a, col] = 0
                continue
            if not _static_near(ob[k], bd[a, BX], bd[a, BY], bd[a, BR]):
                if touching[a, col]:
                    touching[a, col] = 0
                continue
            dist, nx, ny = _static_distance(ob[k], bd[a, BX], bd[a, BY])
            depth = bd[a, BR] - dist
            if depth <= 0.0:
                touching[a, col] = 0
                continue
            vn, _ = _rel_velocity(bd, a, -1, nx, ny)
            if a == nr:
                e, mu = (f[F_ENET] if ob[k, 7] == PART_NET else f[F_EBW]), 0.0
            else:
                e, mu = f[F_ERR], f[F_MUR]
            kn = bd[a, BIM]
            kt = kn + bd[a, BR] ** 2 * bd[a, BII]
            nc = _add_contact(ct, nc, a, -1 - k, nx, ny, depth, vn, e, mu, kn, kt)
            if touching[a, col] == 0:
                code_a = -1 if a == nr else r0 + a
                _event(ev, nev, w, tick, EV_CONTACT, code_a, -2 - k, -vn)
            touching[a, col] = 1
    return nc


@jit(inline="always")
def _solve(bd, ct, nc):
    """Sequential impulses: accumulated normal impulses >= 0, friction within mu jn."""
    for _ in range(PASSES):
        for c in range(nc):
            a = int(ct[c, CA])
            b = int(ct[c, CB])
            nx, ny = ct[c, CNX], ct[c, CNY]
            vn, vt = _rel_velocity(bd, a, b, nx, ny)
            jn_old = ct[c, CJN]
            jn = max(jn_old + (ct[c, CTARGET] - vn) / ct[c, CKN], 0.0)
            ct[c, CJN] = jn
            _apply(bd, a, b, nx, ny, jn - jn_old, 0.0)
            mu = ct[c, CMU]
            if mu > 0.0:
                _, vt = _rel_velocity(bd, a, b, nx, ny)
                jt_old = ct[c, CJT]
                lim = mu * jn
                jt = min(max(jt_old - vt / ct[c, CKT], -lim), lim)
                ct[c, CJT] = jt
                _apply(bd, a, b, nx, ny, 0.0, jt - jt_old)


@jit(inline="always")
def _push_out(bd, ct, nc):
    """Move bodies apart along the normals by PUSH_OUT of the depth beyond SLOP_M."""
    for c in range(nc):
        a = int(ct[c, CA])
        b = int(ct[c, CB])
        corr = PUSH_OUT * max(ct[c, CDEPTH] - SLOP_M, 0.0)
        if corr == 0.0:
            continue
        ima = bd[a, BIM]
        imb = bd[b, BIM] if b >= 0 else 0.0
        share = corr / (ima + imb)
        bd[a, BX] += ct[c, CNX] * share * ima
        bd[a, BY] += ct[c, CNY] * share * ima
        if b >= 0:
            bd[b, BX] -= ct[c, CNX] * share * imb
            bd[b, BY] -= ct[c, CNY] * share * imb


@jit(inline="always")
def _scatter(S, ball, r0, nr, bd, has_ball, cf, per_period):
    """Bodies back: robot velocities into their body frames, their contact force summed."""
    for i in range(nr):
        s = S[r0 + i]
        c, sn = bd[i, BC], bd[i, BS]
        wvx = c * s[VX] - sn * s[VY]
        wvy = sn * s[VX] + c * s[VY]
        m_inv = bd[i, BIM]
        cf[r0 + i, 0] += (bd[i, BVX] - wvx) / m_inv * per_period
        cf[r0 + i, 1] += (bd[i, BVY] - wvy) / m_inv * per_period
        cf[r0 + i, 2] += (bd[i, BW] - s[OMEGA]) / bd[i, BII] * per_period
        s[X] = bd[i, BX]
        s[Y] = bd[i, BY]
        s[VX] = c * bd[i, BVX] + sn * bd[i, BVY]
        s[VY] = -sn * bd[i, BVX] + c * bd[i, BVY]
        s[OMEGA] = bd[i, BW]
    if has_ball:
        ball[B_X] = bd[nr, BX]
        ball[B_Y] = bd[nr, BY]
        ball[B_VX] = bd[nr, BVX]
        ball[B_VY] = bd[nr, BVY]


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
            _event(ev, nev, w, tick, EV_GOAL, -1, -1, side)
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
            _gather(P, S, f, ball, r0, nr, bd)
            nc = _detect(f, ob, nob, ball, nr, bd, ct, touching, EV, NEVS, w, r0, tick)
            if nc > 0:
                _solve(bd, ct, nc)
                _push_out(bd, ct, nc)
                _scatter(S, ball, r0, nr, bd, has_ball, CF, share)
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
