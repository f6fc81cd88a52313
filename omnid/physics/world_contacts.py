"""Contacts of a world (numba): bodies, the pairs that touch, sequential impulses.

Bodies are circles (the ball, round footprints) or convex polygons (``robot.
footprint_polygon_m``) against each other and against the field's static obstacles
(half-plane walls, capsules: posts, nets, circles; boxes). Two circles, and a circle against an
obstacle, touch along the line of their centres; a polygon touches by the separating axes of
the two shapes with the incident edge clipped to the reference edge (up to two points), or by
its closest feature where a rounded shape (a circle, a capsule) meets a corner. Per substep
:func:`gather` copies the bodies in field axes, :func:`detect` finds the pairs in contact (and
raises an event at each onset), :func:`solve` applies normal impulses with restitution and
Coulomb friction, :func:`push_out` removes penetration beyond :data:`SLOP_M`, and
:func:`scatter` writes the velocities back into each robot's body frame.
"""

from __future__ import annotations

import math

from omnid.physics.footprint import MAX_VERTICES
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

#: penetration left alone (pushed out beyond it), m
SLOP_M = 0.0005
#: share of the penetration beyond the slop pushed out per substep
PUSH_OUT = 0.8
#: approach speeds below this bounce without restitution (resting contact), m/s
REST_MPS = 0.05
#: sequential-impulse passes per substep
PASSES = 6
#: columns of the body scratch: x, y, vx, vy, omega, inverse mass, inverse inertia, radius
#: (a polygon's: its farthest vertex), cos and sin of the heading, the polygon's vertex count
#: (0: a circle) and its vertices in field axes (x0, y0, x1, ...); one row more than the
#: bodies holds the obstacle a polygon is tested against
(BX, BY, BVX, BVY, BW, BIM, BII, BR, BC, BS, BNV) = range(11)
BV = 11
NBODY = BV + 2 * MAX_VERTICES
#: columns of the contact scratch: a, b, nx, ny, depth, target vn, mu, jn, jt, kn, kt, the
#: contact point from a's and from b's centre (field axes), and the push-out share (1 / points
#: of the pair)
(CA, CB, CNX, CNY, CDEPTH, CTARGET, CMU, CJN, CJT, CKN, CKT) = range(11)
(CRAX, CRAY, CRBX, CRBY, CW) = range(11, 16)
NCON = 16
#: contacts one pair may give (a polygon's edge on another's)
MANIFOLD = 2
#: separations below this count as touching cores (clipped edges, not closest features), m
CORE_M = 1e-4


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
def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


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
def _vertex(bd, i, k):
    """Vertex ``k`` of body ``i`` (a circle: its centre)."""
    if bd[i, BNV] == 0.0:
        return bd[i, BX], bd[i, BY]
    return bd[i, BV + 2 * k], bd[i, BV + 2 * k + 1]


@jit(inline="always")
def _count(bd, i):
    return max(1, int(bd[i, BNV]))


@jit(inline="always")
def _max_separation(bd, a, b):
    """The edge of ``a`` that separates it farthest from ``b``'s vertices: (separation, edge);
    (-inf, -1) when ``a`` has no edges (a point)."""
    na, nb = _count(bd, a), _count(bd, b)
    best, edge = -math.inf, -1
    if na < 2:
        return best, edge
    for i in range(na):
        x1, y1 = _vertex(bd, a, i)
        x2, y2 = _vertex(bd, a, (i + 1) % na)
        ex, ey = x2 - x1, y2 - y1
        inv = 1.0 / math.sqrt(ex * ex + ey * ey)
        nx, ny = ey * inv, -ex * inv
        low = math.inf
        for j in range(nb):
            px, py = _vertex(bd, b, j)
            low = min(low, nx * (px - x1) + ny * (py - y1))
        if low > best:
            best, edge = low, i
    return best, edge


@jit(inline="always")
def _segments(p1x, p1y, p2x, p2y, q1x, q1y, q2x, q2y):
    """Closest points of segments p1p2 and q1q2: (s, t, px, py, qx, qy) with p = p1 + s (p2 -
    p1) and q = q1 + t (q2 - q1); either may be a point."""
    dx1, dy1 = p2x - p1x, p2y - p1y
    dx2, dy2 = q2x - q1x, q2y - q1y
    rx, ry = p1x - q1x, p1y - q1y
    a = dx1 * dx1 + dy1 * dy1
    e = dx2 * dx2 + dy2 * dy2
    f = dx2 * rx + dy2 * ry
    if a <= 1e-18 and e <= 1e-18:
        s, t = 0.0, 0.0
    elif a <= 1e-18:
        s, t = 0.0, min(max(f / e, 0.0), 1.0)
    else:
        c = dx1 * rx + dy1 * ry
        if e <= 1e-18:
            s, t = min(max(-c / a, 0.0), 1.0), 0.0
        else:
            b = dx1 * dx2 + dy1 * dy2
            den = a * e - b * b
            s = min(max((b * f - c * e) / den, 0.0), 1.0) if den > 1e-18 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                s, t = min(max(-c / a, 0.0), 1.0), 0.0
            elif t > 1.0:
                s, t = min(max((b - c) / a, 0.0), 1.0), 1.0
    return s, t, p1x + s * dx1, p1y + s * dy1, q1x + t * dx2, q1y + t * dy2


@jit()  # called, not inlined: it is large, and inlined at every site it tripled the compile
def collide(bd, a, ra, b, rb):
    """Contact of shape ``a`` (rounded by ``ra``) with shape ``b`` (by ``rb``), either a polygon,
    a segment (2 vertices) or a point: (count 0..2, nx, ny, depth1, x1, y1, depth2, x2, y2), the
    normal pushing ``a`` away from ``b``, the points in field axes."""
    reach = ra + rb
    sep_a, edge_a = _max_separation(bd, a, b)
    sep_b, edge_b = _max_separation(bd, b, a)
    if sep_a > reach or sep_b > reach or (edge_a < 0 and edge_b < 0):
        return 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    flip = edge_a < 0 or (edge_b >= 0 and sep_b > sep_a + CORE_M)
    ref, inc, edge, sep = (b, a, edge_b, sep_b) if flip else (a, b, edge_a, sep_a)
    r_ref, r_inc = (rb, ra) if flip else (ra, rb)
    sign = 1.0 if flip else -1.0  # the reference face's normal as the push on a
    n_ref = _count(bd, ref)
    v1x, v1y = _vertex(bd, ref, edge)
    v2x, v2y = _vertex(bd, ref, (edge + 1) % n_ref)
    tx, ty = v2x - v1x, v2y - v1y
    length = math.sqrt(tx * tx + ty * ty)
    tx, ty = tx / length, ty / length
    nx, ny = ty, -tx
    n_inc = _count(bd, inc)
    j = 0
    if n_inc >= 2:  # the incident edge: the most anti-parallel to the reference normal
        low = math.inf
        for k in range(n_inc):
            x1, y1 = _vertex(bd, inc, k)
            x2, y2 = _vertex(bd, inc, (k + 1) % n_inc)
            d = nx * (y2 - y1) - ny * (x2 - x1)  # n . (its outward normal), times its length
            d /= math.sqrt((x2 - x1) ** 2 + (y2 - y1) ** 2)
            if d < low:
                low, j = d, k
    w1x, w1y = _vertex(bd, inc, j)
    w2x, w2y = _vertex(bd, inc, (j + 1) % n_inc) if n_inc >= 2 else (w1x, w1y)
    if sep > CORE_M:  # the cores are apart: rounded contact, or a corner on a rounded shape
        s, t, px, py, qx, qy = _segments(v1x, v1y, v2x, v2y, w1x, w1y, w2x, w2y)
        dx, dy = qx - px, qy - py
        dist = math.sqrt(dx * dx + dy * dy)
        if dist > reach or dist == 0.0:
            return 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        corner_ref = s == 0.0 or s == 1.0
        corner_inc = n_inc == 1 or t == 0.0 or t == 1.0
        if corner_ref and corner_inc:  # vertex against vertex: along the closest points
            mx, my = dx / dist, dy / dist
            half = 0.5 * (r_ref + dist - r_inc)
            return (
                1,
                sign * mx,
                sign * my,
                reach - dist,
                px + mx * half,
                py + my * half,
                0.0,
                0.0,
                0.0,
            )
    # clip the incident feature to the reference edge's span
    u1 = tx * (w1x - v1x) + ty * (w1y - v1y)
    u2 = tx * (w2x - v1x) + ty * (w2y - v1y)
    if u1 > u2:
        u1, u2 = u2, u1
        w1x, w1y, w2x, w2y = w2x, w2y, w1x, w1y
    if u2 < 0.0 or u1 > length:
        return 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    if u2 - u1 > 1e-12:
        lo, hi = max(u1, 0.0), min(u2, length)
        fa, fb = (lo - u1) / (u2 - u1), (hi - u1) / (u2 - u1)
        c1x, c1y = w1x + fa * (w2x - w1x), w1y + fa * (w2y - w1y)
        c2x, c2y = w1x + fb * (w2x - w1x), w1y + fb * (w2y - w1y)
    else:
        c1x, c1y, c2x, c2y = w1x, w1y, w1x, w1y
    count, d1, x1, y1, d2, x2, y2 = 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    s1 = nx * (c1x - v1x) + ny * (c1y - v1y)
    if s1 <= reach:
        mid = 0.5 * (r_ref - r_inc - s1)
        count, d1, x1, y1 = 1, reach - s1, c1x + nx * mid, c1y + ny * mid
    s2 = nx * (c2x - v1x) + ny * (c2y - v1y)
    if s2 <= reach and abs(c2x - c1x) + abs(c2y - c1y) > 1e-9:
        mid = 0.5 * (r_ref - r_inc - s2)
        if count == 0:
            count, d1, x1, y1 = 1, reach - s2, c2x + nx * mid, c2y + ny * mid
        else:
            count, d2, x2, y2 = 2, reach - s2, c2x + nx * mid, c2y + ny * mid
    return count, sign * nx, sign * ny, d1, x1, y1, d2, x2, y2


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
