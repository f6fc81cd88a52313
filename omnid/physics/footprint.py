"""A robot's footprint as a convex polygon in its own frame (``robot.footprint_polygon_m``).

``"X Y; X Y; ..."`` in metres, x forward, y left, about the robot's centre (the point the
chassis equations move). An empty text is the circle of ``robot.footprint_radius_m``. Pure:
no I/O.
"""

from __future__ import annotations

import math

#: most vertices of a footprint (the kernel's fixed scratch size)
MAX_VERTICES = 8
#: a vertex's turn below this (cross product, m^2) counts as collinear: refused
MIN_TURN_M2 = 1e-8


def parse_polygon(text: str) -> tuple[tuple[float, float], ...]:
    """The vertices, counter-clockwise; ``()`` for an empty text. ``ValueError`` names what is
    wrong: not pairs of numbers, fewer than 3 or more than :data:`MAX_VERTICES` vertices, not
    convex, or not around the centre."""
    items = [p.strip() for p in text.split(";") if p.strip()]
    if not items:
        return ()
    points: list[tuple[float, float]] = []
    for n, item in enumerate(items):
        words = item.split()
        try:
            x, y = (float(w) for w in words)
        except ValueError:
            raise ValueError(f"vertex {n + 1} ({item!r}): expected 'X Y' in metres") from None
        if not (math.isfinite(x) and math.isfinite(y)) or max(abs(x), abs(y)) > 10.0:
            raise ValueError(f"vertex {n + 1} ({item!r}): finite, within 10 m of the centre")
        points.append((x, y))
    if not 3 <= len(points) <= MAX_VERTICES:
        raise ValueError(f"{len(points)} vertices: a footprint has 3 to {MAX_VERTICES}")
    if _area2(points) < 0.0:
        points.reverse()
    k = len(points)
    for i in range(k):
        (ax, ay), (bx, by), (cx, cy) = points[i], points[(i + 1) % k], points[(i + 2) % k]
        if (bx - ax) * (cy - by) - (by - ay) * (cx - bx) <= MIN_TURN_M2:
            raise ValueError(
                f"not convex at vertex {(i + 1) % k + 1} ({bx:g} {by:g}): the vertices must go "
                "round a convex polygon, in order, without repeats or collinear points"
            )
    for i in range(k):
        (ax, ay), (bx, by) = points[i], points[(i + 1) % k]
        if (bx - ax) * (0.0 - ay) - (by - ay) * (0.0 - ax) <= 0.0:
            raise ValueError("the centre (0, 0) must lie inside the footprint")
    return tuple(points)


def _area2(points: list[tuple[float, float]]) -> float:
    """Twice the signed area (positive: counter-clockwise)."""
    k = len(points)
    return sum(
        points[i][0] * points[(i + 1) % k][1] - points[(i + 1) % k][0] * points[i][1]
        for i in range(k)
    )


def bounding_radius_m(points: tuple[tuple[float, float], ...]) -> float:
    """The distance of the farthest vertex from the centre."""
    return max(math.hypot(x, y) for x, y in points)


def front_m(points: tuple[tuple[float, float], ...], radius_m: float) -> float:
    """How far the footprint reaches forward (+x): the kicker plate's distance from the centre."""
    return max(x for x, _ in points) if points else radius_m
