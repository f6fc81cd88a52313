"""The shapes of a world's contacts (numba): the body scratch's columns, the distance of a point
to a static obstacle, and the contact of two convex shapes.

A shape is a row of the body scratch: a circle (no vertices: its centre, rounded by its
radius), a segment (two vertices: a net side, rounded by the post radius) or a convex polygon
(a robot's footprint, a box). :func:`collide` finds the axis of least overlap among both
shapes' edge normals (separating axes); where the cores overlap or a face meets a face, the
incident edge is clipped to the reference edge's span (up to two points); where a rounded
shape meets a corner, the closest points of the two features give one point along their line.
"""

from __future__ import annotations

import math

from omnid.physics.footprint import MAX_VERTICES
from omnid.physics.jit import jit
from omnid.physics.world_layout import OB_CAPSULE, OB_PLANE

#: columns of the body scratch: x, y, vx, vy, omega, inverse mass, inverse inertia, radius
#: (a polygon's: its farthest vertex), cos and sin of the heading, the polygon's vertex count
#: (0: a circle) and its vertices in field axes (x0, y0, x1, ...); one row more than the
#: bodies holds the obstacle a polygon is tested against
(BX, BY, BVX, BVY, BW, BIM, BII, BR, BC, BS, BNV) = range(11)
BV = 11
NBODY = BV + 2 * MAX_VERTICES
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
