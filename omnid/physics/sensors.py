"""What a robot's software senses of the world: a vision stand-in and a self-localisation pose.

Pure and seeded (docs/field.md). :class:`Sensors` of one robot takes the world's true state
at each tick and keeps, per sensor, frames taken at its rate and released ``latency_s`` later:

- **vision**: the ball and the other robots, in the robot's own frame (x forward, y left),
  each with Gaussian position noise (``vision_noise_m`` plus ``vision_noise_per_m`` of the
  distance), seen only within ``vision_range_m`` and the ``vision_fov_deg`` wedge around the
  camera axis, and not when another robot hides it (a body whose footprint, disc or polygon,
  crosses the line of sight before it);
- **localisation**: the robot's field pose with Gaussian noise.

The noise comes from ``numpy.random.Generator(PCG64(seed, robot))``: a rerun with the same seed
and the same commands gives the same frames.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from omnid.schema import check_fields, param

if TYPE_CHECKING:
    from omnid.physics.world import World


@dataclass(frozen=True)
class SensorParams:
    """Section ``sensors``: the vision stand-in and the self-localisation (docs/field.md)."""

    vision_rate_hz: float = param(30.0, unit="Hz", gt=0.0, le=1000.0, doc="camera frame rate")
    vision_latency_s: float = param(
        0.05, unit="s", ge=0.0, le=10.0, doc="a frame is published this long after it is taken"
    )
    vision_noise_m: float = param(
        0.02, unit="m", ge=0.0, le=10.0, doc="position noise of a detection (std. deviation)"
    )
    vision_noise_per_m: float = param(
        0.01, unit="-", ge=0.0, le=1.0, doc="position noise added per metre of distance"
    )
    vision_range_m: float = param(
        10.0, unit="m", gt=0.0, le=1000.0, doc="farthest detection (centre distance)"
    )
    vision_fov_deg: float = param(
        360.0,
        unit="deg",
        gt=0.0,
        le=360.0,
        doc="field of view around the camera axis (360: an omnidirectional camera, as MSL "
        "robots carry)",
    )
    vision_axis_deg: float = param(
        0.0, unit="deg", ge=-180.0, le=180.0, doc="camera axis in the robot frame"
    )
    localization_rate_hz: float = param(
        30.0, unit="Hz", gt=0.0, le=1000.0, doc="self-localisation poses per second"
    )
    localization_latency_s: float = param(
        0.03, unit="s", ge=0.0, le=10.0, doc="a pose is published this long after it is true"
    )
    localization_noise_m: float = param(
        0.02, unit="m", ge=0.0, le=10.0, doc="position noise (std. deviation, per axis)"
    )
    localization_noise_rad: float = param(
        0.01, unit="rad", ge=0.0, le=10.0, doc="heading noise (std. deviation)"
    )
    seed: int = param(0, unit="-", ge=0, le=2**62, doc="seed of the sensor noise")

    def validate(self) -> None:
        """Field checks."""
        check_fields(self, "sensors")


#: a blocker in the observer's frame: centre, radius, and a polygon's vertices (or None: a disc)
Blocker = tuple[float, float, float, "np.ndarray | None"]


def _occluded(ox: float, oy: float, target_d: float, blockers: list[Blocker]) -> bool:
    """Whether a blocker (a disc, or a convex polygon; robot frame) crosses the sight line from
    the origin to (ox, oy) nearer than the target."""
    if target_d == 0.0:
        return False
    ux, uy = ox / target_d, oy / target_d
    for bx, by, br, poly in blockers:
        along = bx * ux + by * uy
        if not (along + br > 0.0 and along - br < target_d and abs(-bx * uy + by * ux) < br):
            continue  # the bounding disc misses the sight line
        if poly is None:
            if 0.0 < along < target_d:
                return True
        elif _crosses_polygon(ox, oy, poly):
            return True
    return False


def _crosses_polygon(ox: float, oy: float, poly: np.ndarray) -> bool:
    """Whether the segment from the origin to (ox, oy) enters the counter-clockwise convex
    polygon ``poly`` (K, 2) (Cyrus-Beck clipping)."""
    enter, leave = 0.0, 1.0
    k = len(poly)
    for m in range(k):
        (x1, y1), (x2, y2) = poly[m], poly[(m + 1) % k]
        nx, ny = y2 - y1, x1 - x2  # outward normal
        den = nx * ox + ny * oy  # n . direction
        num = nx * x1 + ny * y1  # n . (vertex - origin)
        if den == 0.0:
            if num < 0.0:
                return False  # parallel and outside this edge
        elif den > 0.0:
            leave = min(leave, num / den)
        else:
            enter = max(enter, num / den)
        if enter >= leave:
            return False
    return True


class Sensors:
    """The sensors of robot ``index`` of ``world``: call :meth:`step` after each tick, take the
    released frames with :meth:`due`."""

    def __init__(self, world: World, index: int, params: SensorParams) -> None:
        params.validate()
        self.world = world
        self.index = index
        self.params = params
        self.rng = np.random.Generator(np.random.PCG64([params.seed, index]))
        self._next_vision_s = 0.0
        self._next_pose_s = 0.0
        self._pending: deque[tuple[float, str, dict[str, Any]]] = deque()
        self.latest: dict[str, dict[str, Any]] = {}
        #: the frames :meth:`advance` released at the last tick, oldest first
        self.released: list[tuple[str, dict[str, Any]]] = []

    def advance(self, t_s: float) -> None:
        """:meth:`step` then :meth:`due` at ``t_s``: the frames released now in
        :attr:`released` (the daemon calls this after every tick)."""
        self.step(t_s)
        self.released = self.due(t_s) if self._pending else []

    def step(self, t_s: float) -> None:
        """Take the frames due at ``t_s`` (true state now, published after the latency)."""
        p = self.params
        if t_s + 1e-9 >= self._next_vision_s:
            self._next_vision_s = max(self._next_vision_s + 1.0 / p.vision_rate_hz, t_s)
            self._pending.append((t_s + p.vision_latency_s, "vision", self.vision_frame(t_s)))
        if t_s + 1e-9 >= self._next_pose_s:
            self._next_pose_s = max(self._next_pose_s + 1.0 / p.localization_rate_hz, t_s)
            self._pending.append(
                (t_s + p.localization_latency_s, "localization", self.localization_frame(t_s))
            )

    def due(self, t_s: float) -> list[tuple[str, dict[str, Any]]]:
        """Frames whose latency has passed at ``t_s``, oldest first (kept as :attr:`latest`)."""
        out = []
        pending = sorted(self._pending, key=lambda item: item[0])
        self._pending = deque(pending)
        while self._pending and self._pending[0][0] <= t_s + 1e-9:
            _, kind, frame = self._pending.popleft()
            self.latest[kind] = frame
            out.append((kind, frame))
        return out

    def localization_frame(self, t_s: float) -> dict[str, Any]:
        """The noisy field pose now."""
        r = self.world.robots
        i = self.index
        p = self.params
        dx, dy = self.rng.normal(0.0, 1.0, 2) * p.localization_noise_m
        dh = float(self.rng.normal(0.0, 1.0)) * p.localization_noise_rad
        heading = math.remainder(float(r.heading_rad[i]) + dh, 2 * math.pi)
        return {
            "t_s": t_s,
            "x_m": float(r.x_m[i]) + float(dx),
            "y_m": float(r.y_m[i]) + float(dy),
            "heading_rad": heading,
        }

    def vision_frame(self, t_s: float) -> dict[str, Any]:
        """Detections now: ball and robots seen, robot frame, noisy."""
        world, r, i = self.world, self.world.robots, self.index
        w = world.world_of(i)
        c, s = math.cos(r.heading_rad[i]), math.sin(r.heading_rad[i])
        x0, y0 = float(r.x_m[i]), float(r.y_m[i])

        def local(x: float, y: float) -> tuple[float, float]:
            dx, dy = x - x0, y - y0
            return c * dx + s * dy, -s * dx + c * dy

        others = [
            (j, *local(float(r.x_m[j]), float(r.y_m[j])), world.footprint_m(j))
            for j in world.robots_of(w)
            if j != i
        ]
        blockers: list[Blocker] = []
        for j, x, y, rad in others:
            poly = world.footprint_polygon(j)
            if len(poly):  # its vertices in the field, then in this robot's frame
                cj, sj = math.cos(r.heading_rad[j]), math.sin(r.heading_rad[j])
                fx = float(r.x_m[j]) + cj * poly[:, 0] - sj * poly[:, 1]
                fy = float(r.y_m[j]) + sj * poly[:, 0] + cj * poly[:, 1]
                dx, dy = fx - x0, fy - y0
                poly = np.column_stack([c * dx + s * dy, -s * dx + c * dy])
            blockers.append((x, y, rad, poly if len(poly) else None))
        robots_seen = []
        for j, x, y, _rad in others:
            det = self._detect(x, y, [b for b in blockers if b[:2] != (x, y)])
            if det is not None:
                robots_seen.append({"name": world.names[j], **det})
        ball_seen = None
        if world.balls[w].present:
            b = world.ball(w)
            bx, by = local(b["x_m"], b["y_m"])
            ball_seen = self._detect(bx, by, blockers)
            if ball_seen is not None:
                ball_seen["z_m"] = b["z_m"]
        return {"t_s": t_s, "ball": ball_seen, "robots": robots_seen}

    def _detect(self, x: float, y: float, blockers: list[Blocker]) -> dict[str, float] | None:
        p = self.params
        d = math.hypot(x, y)
        bearing = math.degrees(math.atan2(y, x)) - p.vision_axis_deg
        bearing = (bearing + 180.0) % 360.0 - 180.0
        noise = self.rng.normal(0.0, 1.0, 2) * (p.vision_noise_m + p.vision_noise_per_m * d)
        if d > p.vision_range_m or abs(bearing) > p.vision_fov_deg / 2:
            return None
        if _occluded(x, y, d, blockers):
            return None
        return {"x_m": x + float(noise[0]), "y_m": y + float(noise[1])}
