"""Contacts of a world (numba): bodies, the pairs that touch, sequential impulses.

Bodies are circles (the ball, round footprints) or convex polygons (``robot.
footprint_polygon_m``) against each other and against the field's static obstacles
(half-plane walls, capsules: posts, nets, circles; boxes). Two circles, and a circle against an
obstacle, touch along the line of their centres; a polygon touches by the separating axes of
the two shapes with the incident edge clipped to the reference edge (up to two points), or by
its closest feature where a rounded shape (a circle, a capsule) meets a corner (the shapes and
their geometry: :mod:`~omnid.physics.world_shapes`). Per substep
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
    P_NVERT,
    P_VERT,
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
from omnid.physics.world_shapes import (
    BC,
    BII,
    BIM,
    BNV,
    BR,
    BS,
    BV,
    BVX,
    BVY,
    BW,
    BX,
    BY,
    _cross,
    collide,
    static_distance,
    static_near,
)

#: penetration left alone (pushed out beyond it), m
SLOP_M = 0.0005
#: share of the penetration beyond the slop pushed out per substep
PUSH_OUT = 0.8
#: approach speeds below this bounce without restitution (resting contact), m/s
REST_MPS = 0.05
#: sequential-impulse passes per substep
PASSES = 6
#: columns of the contact scratch: a, b, nx, ny, depth, target vn, mu, jn, jt, kn, kt, the
#: contact point from a's and from b's centre (field axes), and the push-out share (1 / points
#: of the pair)
(CA, CB, CNX, CNY, CDEPTH, CTARGET, CMU, CJN, CJT, CKN, CKT) = range(11)
(CRAX, CRAY, CRBX, CRBY, CW) = range(11, 16)
NCON = 16
#: contacts one pair may give (a polygon's edge on another's)
MANIFOLD = 2


@jit(inline="always")
def _add_contact(ct, nc, bd, a, b, nx, ny, depth, px, py, e, mu, w):
    """Store a contact at point (px, py) (normal n pushes body ``a`` away from ``b``, b < 0:
    static); returns the new count."""
    rax, ray = px - bd[a, BX], py - bd[a, BY]
    if b >= 0:
        rbx, rby = px - bd[b, BX], py - bd[b, BY]
        imb, iib = bd[b, BIM], bd[b, BII]
    else:
        rbx, rby, imb, iib = 0.0, 0.0, 0.0, 0.0
    ct[nc, CA] = a
    ct[nc, CB] = b
    ct[nc, CNX] = nx
    ct[nc, CNY] = ny
    ct[nc, CDEPTH] = depth
    ct[nc, CRAX] = rax
    ct[nc, CRAY] = ray
    ct[nc, CRBX] = rbx
    ct[nc, CRBY] = rby
    ct[nc, CW] = w
    vn, _ = _rel_velocity(bd, ct, nc)
    ct[nc, CTARGET] = -e * vn if vn < -REST_MPS else 0.0
    ct[nc, CMU] = mu
    ct[nc, CJN] = 0.0
    ct[nc, CJT] = 0.0
    ima, iia = bd[a, BIM], bd[a, BII]
    ct[nc, CKN] = (
        ima + imb + iia * _cross(rax, ray, nx, ny) ** 2 + iib * _cross(rbx, rby, nx, ny) ** 2
    )
    # r x t with t = (-ny, nx) is r . n
    ct[nc, CKT] = ima + imb + iia * (rax * nx + ray * ny) ** 2 + iib * (rbx * nx + rby * ny) ** 2
    return nc + 1


@jit(inline="always")
def _rel_velocity(bd, ct, c):
    """Normal and tangential velocity of body a relative to b (static: at rest) at contact c."""
    a = int(ct[c, CA])
    b = int(ct[c, CB])
    nx, ny = ct[c, CNX], ct[c, CNY]
    w = bd[a, BW]
    vx = bd[a, BVX] - w * ct[c, CRAY]
    vy = bd[a, BVY] + w * ct[c, CRAX]
    if b >= 0:
        wb = bd[b, BW]
        vx -= bd[b, BVX] - wb * ct[c, CRBY]
        vy -= bd[b, BVY] + wb * ct[c, CRBX]
    return vx * nx + vy * ny, -vx * ny + vy * nx


@jit(inline="always")
def _apply(bd, ct, c, jn, jt):
    """Apply impulse jn n + jt t at contact c to body a, the opposite to b."""
    a = int(ct[c, CA])
    b = int(ct[c, CB])
    nx, ny = ct[c, CNX], ct[c, CNY]
    ix, iy = jn * nx - jt * ny, jn * ny + jt * nx
    bd[a, BVX] += ix * bd[a, BIM]
    bd[a, BVY] += iy * bd[a, BIM]
    bd[a, BW] += _cross(ct[c, CRAX], ct[c, CRAY], ix, iy) * bd[a, BII]
    if b >= 0:
        bd[b, BVX] -= ix * bd[b, BIM]
        bd[b, BVY] -= iy * bd[b, BIM]
        bd[b, BW] -= _cross(ct[c, CRBX], ct[c, CRBY], ix, iy) * bd[b, BII]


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
        nv = int(p[P_NVERT])
        bd[i, BNV] = nv
        for k in range(nv):
            lx, ly = p[P_VERT + 2 * k], p[P_VERT + 2 * k + 1]
            bd[i, BV + 2 * k] = s[X] + c * lx - sn * ly
            bd[i, BV + 2 * k + 1] = s[Y] + sn * lx + c * ly
    bd[nr, BNV] = 0.0
    bd[nr, BX] = ball[B_X]
    bd[nr, BY] = ball[B_Y]
    bd[nr, BVX] = ball[B_VX]
    bd[nr, BVY] = ball[B_VY]
    bd[nr, BW] = 0.0
    bd[nr, BIM] = 1.0 / f[F_BALL_M]
    bd[nr, BII] = 0.0
    bd[nr, BR] = f[F_BALL_R]


@jit(inline="always")
def _touch(bd, ct, nc, a, b, e, mu):
    """Contacts of bodies ``a`` and ``b`` into ``ct``: (new count, approach speed of the first
    point, or NaN when apart)."""
    dx, dy = bd[a, BX] - bd[b, BX], bd[a, BY] - bd[b, BY]
    d2 = dx * dx + dy * dy
    reach = bd[a, BR] + bd[b, BR]
    if d2 >= reach * reach or d2 == 0.0:
        return nc, math.nan
    if bd[a, BNV] == 0.0 and bd[b, BNV] == 0.0:  # two circles: along the centres
        d = math.sqrt(d2)
        nx, ny = dx / d, dy / d
        px, py = bd[a, BX] - nx * bd[a, BR], bd[a, BY] - ny * bd[a, BR]
        nc = _add_contact(ct, nc, bd, a, b, nx, ny, reach - d, px, py, e, mu, 1.0)
        return nc, -_rel_velocity(bd, ct, nc - 1)[0]
    return _touch_polygon(bd, ct, nc, a, b, e, mu)


@jit()  # called, not inlined: circle-only worlds keep the small inlined loop (measured)
def _touch_polygon(bd, ct, nc, a, b, e, mu):
    """:func:`_touch` where a polygon takes part."""
    ra = bd[a, BR] if bd[a, BNV] == 0.0 else 0.0
    rb = bd[b, BR] if bd[b, BNV] == 0.0 else 0.0
    k, nx, ny, d1, x1, y1, d2_, x2, y2 = collide(bd, a, ra, b, rb)
    if k == 0:
        return nc, math.nan
    nc = _add_contact(ct, nc, bd, a, b, nx, ny, d1, x1, y1, e, mu, 1.0 / k)
    vn = _rel_velocity(bd, ct, nc - 1)[0]
    if k == 2:
        nc = _add_contact(ct, nc, bd, a, b, nx, ny, d2_, x2, y2, e, mu, 0.5)
    return nc, -vn


@jit(inline="always")
def _touch_static(bd, ct, nc, a, ob, k, e, mu, scratch):
    """Contacts of body ``a`` with obstacle row ``ob`` (number ``k``): (new count, approach
    speed of the first point, or NaN)."""
    if bd[a, BNV] == 0.0:  # a circle: along the obstacle's normal at the closest point
        dist, nx, ny = static_distance(ob, bd[a, BX], bd[a, BY])
        depth = bd[a, BR] - dist
        if depth <= 0.0:
            return nc, math.nan
        px, py = bd[a, BX] - nx * bd[a, BR], bd[a, BY] - ny * bd[a, BR]
        nc = _add_contact(ct, nc, bd, a, -1 - k, nx, ny, depth, px, py, e, mu, 1.0)
        return nc, -_rel_velocity(bd, ct, nc - 1)[0]
    return _touch_static_polygon(bd, ct, nc, a, ob, k, e, mu, scratch)


@jit()
def _touch_static_polygon(bd, ct, nc, a, ob, k, e, mu, scratch):
    """:func:`_touch_static` for a polygon."""
    kind = int(ob[0])
    nv = int(bd[a, BNV])
    if kind == OB_PLANE:  # the (up to) two deepest corners behind the wall
        first, second, d_first, d_second = -1, -1, 0.0, 0.0
        for v in range(nv):
            vx, vy = bd[a, BV + 2 * v], bd[a, BV + 2 * v + 1]
            depth = -(ob[3] - (ob[1] * vx + ob[2] * vy))
            if depth > d_first:
                second, d_second = first, d_first
                first, d_first = v, depth
            elif depth > d_second:
                second, d_second = v, depth
        if first < 0:
            return nc, math.nan
        w = 0.5 if second >= 0 else 1.0
        nx, ny = -ob[1], -ob[2]
        px, py = bd[a, BV + 2 * first], bd[a, BV + 2 * first + 1]
        nc = _add_contact(ct, nc, bd, a, -1 - k, nx, ny, d_first, px, py, e, mu, w)
        vn = _rel_velocity(bd, ct, nc - 1)[0]
        if second >= 0:
            px, py = bd[a, BV + 2 * second], bd[a, BV + 2 * second + 1]
            nc = _add_contact(ct, nc, bd, a, -1 - k, nx, ny, d_second, px, py, e, mu, w)
        return nc, -vn
    # a capsule (post, net, circle) or a box: the scratch row holds it as a shape
    if kind == OB_CAPSULE:
        rb = ob[5]
        bd[scratch, BX], bd[scratch, BY] = 0.5 * (ob[1] + ob[3]), 0.5 * (ob[2] + ob[4])
        if ob[1] == ob[3] and ob[2] == ob[4]:
            bd[scratch, BNV] = 0.0
        else:
            bd[scratch, BNV] = 2.0
            bd[scratch, BV], bd[scratch, BV + 1] = ob[1], ob[2]
            bd[scratch, BV + 2], bd[scratch, BV + 3] = ob[3], ob[4]
    else:
        rb = 0.0
        cx, cy, hl, hw, c, sn = ob[1], ob[2], ob[3], ob[4], ob[5], ob[6]
        bd[scratch, BX], bd[scratch, BY] = cx, cy
        bd[scratch, BNV] = 4.0
        for v in range(4):  # counter-clockwise from (+l, -w)
            lx = hl if v == 0 or v == 1 else -hl
            ly = -hw if v == 0 or v == 3 else hw
            bd[scratch, BV + 2 * v] = cx + c * lx - sn * ly
            bd[scratch, BV + 2 * v + 1] = cy + sn * lx + c * ly
    m, nx, ny, d1, x1, y1, d2, x2, y2 = collide(bd, a, 0.0, scratch, rb)
    if m == 0:
        return nc, math.nan
    nc = _add_contact(ct, nc, bd, a, -1 - k, nx, ny, d1, x1, y1, e, mu, 1.0 / m)
    vn = _rel_velocity(bd, ct, nc - 1)[0]
    if m == 2:
        nc = _add_contact(ct, nc, bd, a, -1 - k, nx, ny, d2, x2, y2, e, mu, 0.5)
    return nc, -vn


@jit(inline="always")
def detect(f, ob, nob, ball, nr, bd, ct, touching, ev, nev, w, r0, tick):
    """Every pair in contact into ``ct`` (returns the count); contact onsets are events."""
    has_ball = f[F_BALL_ON] > 0.0
    ball_low = ball[B_Z] < f[F_ROBOT_H]
    ball_in_goal_height = ball[B_Z] + 2.0 * f[F_BALL_R] <= f[F_GOAL_H]
    nb = nr + 1 if has_ball else nr
    scratch = nr + 1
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
            if b == nr:
                e, mu = f[F_EBR], 0.0
            else:
                e, mu = f[F_ERR], f[F_MUR]
            nc, approach = _touch(bd, ct, nc, a, b, e, mu)
            if math.isnan(approach):
                touching[a, b] = 0
                continue
            if touching[a, b] == 0:
                code_b = -1 if b == nr else r0 + b
                push_event(ev, nev, w, tick, EV_CONTACT, r0 + a, code_b, approach)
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
            if a == nr:
                e, mu = (f[F_ENET] if part == PART_NET else f[F_EBW]), 0.0
            else:
                e, mu = f[F_ERR], f[F_MUR]
            nc, approach = _touch_static(bd, ct, nc, a, ob[k], k, e, mu, scratch)
            if math.isnan(approach):
                touching[a, col] = 0
                continue
            if touching[a, col] == 0:
                code_a = -1 if a == nr else r0 + a
                push_event(ev, nev, w, tick, EV_CONTACT, code_a, -2 - k, approach)
            touching[a, col] = 1
    return nc


@jit(inline="always")
def solve(bd, ct, nc):
    """Sequential impulses: accumulated normal impulses >= 0, friction within mu jn."""
    for _ in range(PASSES):
        for c in range(nc):
            vn, _ = _rel_velocity(bd, ct, c)
            jn_old = ct[c, CJN]
            jn = max(jn_old + (ct[c, CTARGET] - vn) / ct[c, CKN], 0.0)
            ct[c, CJN] = jn
            _apply(bd, ct, c, jn - jn_old, 0.0)
            mu = ct[c, CMU]
            if mu > 0.0:
                _, vt = _rel_velocity(bd, ct, c)
                jt_old = ct[c, CJT]
                lim = mu * jn
                jt = min(max(jt_old - vt / ct[c, CKT], -lim), lim)
                ct[c, CJT] = jt
                _apply(bd, ct, c, 0.0, jt - jt_old)


@jit(inline="always")
def push_out(bd, ct, nc):
    """Move bodies apart along the normals by PUSH_OUT of the depth beyond SLOP_M."""
    for c in range(nc):
        a = int(ct[c, CA])
        b = int(ct[c, CB])
        corr = PUSH_OUT * ct[c, CW] * max(ct[c, CDEPTH] - SLOP_M, 0.0)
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


@jit()
def overlap_depth(bd, a, b, ob, ct):
    """How deep body ``a`` of scratch ``bd`` overlaps body ``b`` (b < 0: obstacle row ``ob``,
    tested with the last row of ``bd`` as its shape), m; 0 when apart. For placement checks."""
    if b >= 0:
        nc, _ = _touch(bd, ct, 0, a, b, 0.0, 0.0)
    else:
        nc, _ = _touch_static(bd, ct, 0, a, ob, 0, 0.0, 0.0, bd.shape[0] - 1)
    depth = 0.0
    for c in range(nc):
        depth = max(depth, ct[c, CDEPTH])
    return depth
