"""Contacts of a world (numba): bodies, the pairs that touch, sequential impulses.

Bodies are circles (robots' footprints, the ball) against each other and against the field's
static obstacles (half-plane walls, capsules: posts, nets, circles; boxes). Per substep
:func:`gather` copies the bodies in field axes, :func:`detect` finds the pairs in contact (and
raises an event at each onset), :func:`solve` applies normal impulses with restitution and
Coulomb friction, :func:`push_out` removes penetration beyond :data:`SLOP_M`, and
:func:`scatter` writes the velocities back into each robot's body frame.
"""

from __future__ import annotations

import math

from omnid.physics.jit import jit
from omnid.physics.layout import (
    HEADING,
    OMEGA,
    P_FOOTPRINT,
    P_INERTIA,
    P_MASS,
    VX,
    VY,
    X,
    Y,
)
from omnid.physics.world_layout import (
    B_VX,
    B_VY,
    B_X,
    B_Y,
    B_Z,
    EV_CONTACT,
    F_BALL_M,
    F_BALL_ON,
    F_BALL_R,
    F_EBR,
    F_EBW,
    F_ENET,
    F_ERR,
    F_GOAL_H,
    F_HALF_L,
    F_MUR,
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
#: sequential-impulse passes per substep
PASSES = 6
#: columns of the body scratch: x, y, vx, vy, omega, inverse mass, inverse inertia, radius,
#: cos and sin of the heading
(BX, BY, BVX, BVY, BW, BIM, BII, BR, BC, BS) = range(10)
NBODY = 10
#: columns of the contact scratch: a, b, nx, ny, depth, target vn, mu, jn, jt, kn, kt
(CA, CB, CNX, CNY, CDEPTH, CTARGET, CMU, CJN, CJT, CKN, CKT) = range(11)
NCON = 11


@jit(inline="always")
def static_distance(ob, px, py):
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
def static_near(ob, px, py, reach):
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
def push_event(ev, nev, w, tick, kind, a, b, value):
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
def gather(P, S, f, ball, r0, nr, bd):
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
def detect(f, ob, nob, ball, nr, bd, ct, touching, ev, nev, w, r0, tick):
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
                push_event(ev, nev, w, tick, EV_CONTACT, r0 + a, code_b, -vn)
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
            if not static_near(ob[k], bd[a, BX], bd[a, BY], bd[a, BR]):
                if touching[a, col]:
                    touching[a, col] = 0
                continue
            dist, nx, ny = static_distance(ob[k], bd[a, BX], bd[a, BY])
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
                push_event(ev, nev, w, tick, EV_CONTACT, code_a, -2 - k, -vn)
            touching[a, col] = 1
    return nc


@jit(inline="always")
def solve(bd, ct, nc):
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
def push_out(bd, ct, nc):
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
def scatter(S, ball, r0, nr, bd, has_ball, cf, per_period):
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
