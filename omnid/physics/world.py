"""``World``: the field, the ball and the contacts around a batch of :class:`Robots`.

A world is a group of robots of one batch that share a field and a ball; a batch holds one
world (a team in the daemon) or many (one per variant of a sweep), advanced by one kernel
(:mod:`omnid.physics.world_kernel`). Once a ``World`` is built on a ``Robots``, the robots'
``tick`` runs it. Without one (``field.preset = "none"``) nothing changes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numba import get_num_threads
from numpy.typing import NDArray

from omnid.errors import ConfigurationError
from omnid.physics import layout as L
from omnid.physics import world_contacts as WC
from omnid.physics import world_layout as WL
from omnid.physics import world_shapes as WS
from omnid.physics.kicker import kick_speed_mps
from omnid.physics.robots import Robots
from omnid.physics.world_contacts import MANIFOLD, NCON
from omnid.physics.world_kernel import advance_world, advance_world_parallel
from omnid.physics.world_params import BallParams, FieldParams, KickerParams
from omnid.physics.world_shapes import NBODY

#: events kept per world between two drains; more are counted in ``dropped_events``
EVENT_CAPACITY = 1024


class WorldError(ConfigurationError):
    """Bodies placed overlapping or outside the boundary, or a world that cannot be built."""


class WorldEvent(NamedTuple):
    """A contact onset, a goal or a kick; ``a``/``b`` name bodies (robot names, ``ball``,
    an obstacle's name); ``value`` is the approach speed (m/s), the goal side (+1/-1) or the
    kick speed (m/s)."""

    t_s: float
    world: int
    kind: str
    a: str
    b: str
    value: float


class World:
    """The worlds of ``robots``: ``starts`` splits the batch into contiguous groups (default:
    one world of every robot); ``field``/``ball``/``kicker`` are one for all worlds or one
    each. ``names`` name the robots in events (default ``robot0``..)."""

    def __init__(
        self,
        robots: Robots,
        field: FieldParams | Sequence[FieldParams],
        ball: BallParams | Sequence[BallParams],
        kicker: KickerParams | Sequence[KickerParams] | None = None,
        *,
        starts: Sequence[int] | None = None,
        names: Sequence[str] | None = None,
    ) -> None:
        n = robots.n
        bounds = list(starts) if starts is not None else [0, n]
        if (
            bounds[0] != 0
            or bounds[-1] != n
            or any(b <= a for a, b in zip(bounds, bounds[1:], strict=False))
        ):
            raise WorldError(f"world starts {bounds} must rise from 0 to {n}, no empty world")
        nw = len(bounds) - 1
        self.fields = _per_world(field, nw, FieldParams, "field")
        self.balls = _per_world(ball, nw, BallParams, "ball")
        self.kickers = _per_world(kicker or KickerParams(), nw, KickerParams, "kicker")
        for f in self.fields:
            if not f.enabled:
                raise WorldError("field.preset = 'none' builds no world")
        self.robots = robots
        self.names = tuple(names) if names is not None else tuple(f"robot{i}" for i in range(n))
        self._starts = np.array(bounds, dtype=np.int64)
        for w in range(nw):
            subs = {int(robots._P[r, L.P_SUBSTEPS]) for r in range(bounds[w], bounds[w + 1])}
            if len(subs) > 1:
                raise WorldError(
                    f"simulation.substeps differs within world {w} ({sorted(subs)}): "
                    "the robots of a world share each substep"
                )
        self._F = np.stack(
            [WL.pack_world(f, b) for f, b in zip(self.fields, self.balls, strict=True)]
        )
        tables = [WL.static_obstacles(f) for f in self.fields]
        self.obstacle_names = [names_ for _rows, names_ in tables]
        kmax = max(rows.shape[0] for rows, _ in tables)
        self._OB = np.zeros((nw, kmax, WL.NOB))
        self._NOBS = np.zeros(nw, dtype=np.int64)
        for w, (rows, _) in enumerate(tables):
            self._OB[w, : rows.shape[0]] = rows
            self._NOBS[w] = rows.shape[0]
        self._B = np.zeros((nw, WL.NB))
        for w, b in enumerate(self.balls):
            self._B[w, WL.B_X], self._B[w, WL.B_Y] = b.start_x_m, b.start_y_m
        nbmax = int(np.max(np.diff(self._starts))) + 1
        self._BD = np.zeros((nw, nbmax + 1, NBODY))  # + the obstacle a polygon meets
        cmax = MANIFOLD * (nbmax * (nbmax - 1) // 2 + nbmax * kmax)
        self._CT = np.zeros((nw, max(cmax, 1), NCON))
        self._TOUCH = np.zeros((nw, nbmax, nbmax + kmax), dtype=np.int8)
        self._EV = np.zeros((nw, EVENT_CAPACITY, WL.NEV))
        self._NEV = np.zeros(nw, dtype=np.int64)
        #: per robot, field axes: contact force (x, y, N) and torque (N m), mean of the last tick
        self.contact_force: NDArray[np.float64] = np.zeros((n, 3))
        #: events lost because a world's buffer was full between two drains
        self.dropped_events = 0
        self._kicks: list[WorldEvent] = []
        self.check_placement()
        robots._world = self

    # --- the ball
    @property
    def n_worlds(self) -> int:
        """Number of worlds."""
        return int(self._F.shape[0])

    def ball(self, world: int = 0) -> dict[str, float]:
        """The ball of ``world``: position (centre height ``z_m``), velocity, spin, goal."""
        b = self._B[world]
        r = self.balls[world].radius_m
        return {
            "x_m": float(b[WL.B_X]),
            "y_m": float(b[WL.B_Y]),
            "z_m": float(b[WL.B_Z] + r),
            "vx_mps": float(b[WL.B_VX]),
            "vy_mps": float(b[WL.B_VY]),
            "vz_mps": float(b[WL.B_VZ]),
            "spin_x_radps": float(b[WL.B_WX]),
            "spin_y_radps": float(b[WL.B_WY]),
            "in_goal": float(b[WL.B_GOAL]),
        }

    def record(self, world: int = 0) -> dict[str, object]:
        """The true state of ``world``, JSON-ready: time, ball, each robot's pose, field
        velocity and contact force (docs/field.md)."""
        r = self.robots
        robots: dict[str, object] = {}
        for i in range(int(self._starts[world]), int(self._starts[world + 1])):
            c, s = math.cos(r.heading_rad[i]), math.sin(r.heading_rad[i])
            vx, vy = float(r.vx_mps[i]), float(r.vy_mps[i])
            robots[self.names[i]] = {
                "x_m": float(r.x_m[i]),
                "y_m": float(r.y_m[i]),
                "heading_rad": float(r.heading_rad[i]),
                "vx_mps": c * vx - s * vy,
                "vy_mps": s * vx + c * vy,
                "omega_radps": float(r.omega_radps[i]),
                "contact_force_n": [float(v) for v in self.contact_force[i, :2]],
                "kick_zone": self.kick_zone(i),
            }
        return {
            "t_s": r.t_s,
            "ball": self.ball(world) if self.balls[world].present else None,
            "robots": robots,
            "dropped_events": self.dropped_events,
        }

    def ball_state(self) -> NDArray[np.float64]:
        """The raw ball rows (NW, NB), a view (columns in :mod:`world_layout`)."""
        return self._B

    def place_ball(
        self,
        x_m: float,
        y_m: float,
        vx_mps: float = 0.0,
        vy_mps: float = 0.0,
        *,
        height_m: float = 0.0,
        vz_mps: float = 0.0,
        world: int = 0,
    ) -> None:
        """Put the ball at (x, y) with ``height_m`` of air below it, sliding without spin.

        Raises :class:`WorldError` (and changes nothing) where it would overlap a robot, a
        wall, a post or an obstacle, or lie outside the boundary.
        """
        values = [x_m, y_m, vx_mps, vy_mps, height_m, vz_mps]
        if not all(math.isfinite(v) for v in values) or height_m < 0.0:
            raise WorldError(f"place_ball: non-finite value or negative height in {values}")
        if not self.balls[world].present:
            raise WorldError("place_ball: this world has no ball (ball.present = false)")
        r = self.balls[world].radius_m
        self._check_free(world, x_m, y_m, r, skip=None, what="the ball", height=height_m)
        b = self._B[world]
        b[:] = 0.0
        b[WL.B_X], b[WL.B_Y], b[WL.B_Z] = x_m, y_m, height_m
        b[WL.B_VX], b[WL.B_VY], b[WL.B_VZ] = vx_mps, vy_mps, vz_mps
        self._TOUCH[world] = 0

    def place_robot(self, index: int, x_m: float, y_m: float, heading_rad: float) -> None:
        """``Robots.set_pose`` after checking the place is free (:class:`WorldError` if not)."""
        w = self.world_of(index)
        self._check_free(
            w,
            x_m,
            y_m,
            float(self.robots._P[index, L.P_FOOTPRINT]),
            skip=index,
            what=None,
            heading=heading_rad,
        )
        self.robots.set_pose(index, x_m, y_m, heading_rad)
        self._TOUCH[w] = 0

    def robots_of(self, world: int) -> range:
        """The batch rows of ``world``'s robots."""
        return range(int(self._starts[world]), int(self._starts[world + 1]))

    def footprint_m(self, index: int) -> float:
        """Robot ``index``'s footprint radius (a polygon's: its farthest vertex)."""
        return float(self.robots._P[index, L.P_FOOTPRINT])

    def footprint_polygon(self, index: int) -> NDArray[np.float64]:
        """Robot ``index``'s footprint vertices (K, 2) in its own frame; (0, 2): a circle."""
        p = self.robots._P[index]
        k = int(p[L.P_NVERT])
        return p[L.P_VERT : L.P_VERT + 2 * k].reshape(k, 2).copy()

    def front_m(self, index: int) -> float:
        """How far robot ``index``'s footprint reaches forward: its kicker plate's distance."""
        poly = self.footprint_polygon(index)
        return float(poly[:, 0].max()) if len(poly) else self.footprint_m(index)

    def world_of(self, index: int) -> int:
        """The world robot ``index`` is in."""
        return int(np.searchsorted(self._starts, index, side="right") - 1)

    # --- kicks
    def kick_zone(self, index: int, kicker: KickerParams | None = None) -> bool:
        """Whether robot ``index``'s ball touches its kicker plate (the light barrier);
        ``kicker`` is the robot's kicker (default: its world's ``kicker`` section)."""
        w = self.world_of(index)
        if not self.balls[w].present:
            return False
        lx, ly = self._ball_in_robot_frame(index, w)
        k = kicker or self.kickers[w]
        r = self.front_m(index)
        rb = self.balls[w].radius_m
        d = math.radians(k.direction_deg)
        along = lx * math.cos(d) + ly * math.sin(d)
        across = -lx * math.sin(d) + ly * math.cos(d)
        z = float(self._B[w, WL.B_Z])
        return bool(
            r + rb - 0.01 <= along <= r + rb + k.reach_m
            and abs(across) <= k.plate_width_m / 2
            and z < rb
        )

    def kick(
        self, index: int, energy_j: float, *, chip: bool = False, kicker: KickerParams | None = None
    ) -> float:
        """Fire robot ``index``'s kicker releasing ``energy_j``: a ball on the plate leaves at
        the kick speed (plus the plate's own velocity), flat or at the chip angle. Returns the
        kick speed, or 0.0 when the ball was not on the plate (nothing moves)."""
        if not math.isfinite(energy_j) or energy_j < 0.0:
            raise ValueError(f"kick energy must be a finite number >= 0 J, got {energy_j!r}")
        w = self.world_of(index)
        if not self.kick_zone(index, kicker):
            return 0.0
        k = kicker or self.kickers[w]
        speed = kick_speed_mps(k, energy_j, self.balls[w].mass_kg)
        s = self.robots._S[index]
        head = s[L.HEADING] + math.radians(k.direction_deg)
        c, sn = math.cos(s[L.HEADING]), math.sin(s[L.HEADING])
        b = self._B[w]
        rx, ry = b[WL.B_X] - s[L.X], b[WL.B_Y] - s[L.Y]
        vx = c * s[L.VX] - sn * s[L.VY] - s[L.OMEGA] * ry
        vy = sn * s[L.VX] + c * s[L.VY] + s[L.OMEGA] * rx
        flat = speed * math.cos(math.radians(k.chip_angle_deg)) if chip else speed
        b[WL.B_VX] = vx + flat * math.cos(head)
        b[WL.B_VY] = vy + flat * math.sin(head)
        b[WL.B_VZ] = speed * math.sin(math.radians(k.chip_angle_deg)) if chip else 0.0
        b[WL.B_WX] = 0.0
        b[WL.B_WY] = 0.0
        self._kicks.append(WorldEvent(self.robots.t_s, w, "kick", self.names[index], "ball", speed))
        return speed

    # --- events
    def has_events(self) -> bool:
        """Whether :meth:`drain_events` has anything (cheap: the daemon asks every tick)."""
        return bool(self._kicks) or bool(self._NEV.any())

    def drain_events(self) -> list[WorldEvent]:
        """Contact onsets, goals and kicks since the last drain, oldest first."""
        out: list[WorldEvent] = []
        rate = self.robots.rate_hz
        for w in range(self.n_worlds):
            count = int(self._NEV[w])
            kept = min(count, EVENT_CAPACITY)
            self.dropped_events += count - kept
            for tick, kind, a, b, value in self._EV[w, :kept]:
                if int(kind) == WL.EV_GOAL:
                    out.append(WorldEvent((tick + 1) / rate, w, "goal", "ball", "", value))
                else:
                    t = (tick + 1) / rate
                    out.append(
                        WorldEvent(t, w, "contact", self._body(w, a), self._body(w, b), value)
                    )
            self._NEV[w] = 0
        out.extend(self._kicks)
        self._kicks.clear()
        out.sort(key=lambda e: e.t_s)
        return out

    def _body(self, w: int, code: float) -> str:
        k = int(code)
        if k >= 0:
            return self.names[k]
        if k == WL.BALL:
            return "ball"
        return self.obstacle_names[w][-2 - k]

    # --- the step (called by Robots.tick)
    def advance(self, count: int) -> None:
        """Advance every world by ``count`` controller periods (``Robots.tick`` calls it)."""
        r = self.robots
        args = (
            r._P,
            r._S,
            r.mode,
            r.open_circuit,
            r.encoder_stuck,
            r.current_limited,
            r.voltage_saturated,
            r.encoder_count,
            r.rejected_inputs,
            int(count),
            r._tick,
        )
        tail = (
            self._F,
            self._B,
            self._OB,
            self._NOBS,
            self._starts,
            self._BD,
            self._CT,
            self._TOUCH,
            self._EV,
            self._NEV,
            self.contact_force,
        )
        if self.n_worlds >= 2 and get_num_threads() > 1:
            advance_world_parallel(*args, *tail)
        else:
            advance_world(*args, r._wk, *tail)

    # --- placement checks
    def check_placement(self) -> None:
        """Raise :class:`WorldError` naming the first two bodies that overlap (or a body
        outside the boundary)."""
        for w in range(self.n_worlds):
            for i in range(self._starts[w], self._starts[w + 1]):
                s = self.robots._S[i]
                r = float(self.robots._P[i, L.P_FOOTPRINT])
                x, y, heading = float(s[L.X]), float(s[L.Y]), float(s[L.HEADING])
                self._check_free(w, x, y, r, skip=int(i), what=None, heading=heading)
            if self.balls[w].present:
                b = self._B[w]
                r = self.balls[w].radius_m
                self._check_free(w, b[WL.B_X], b[WL.B_Y], r, skip=None, what="the ball")

    def _check_free(
        self,
        w: int,
        x: float,
        y: float,
        radius: float,
        *,
        skip: int | None,
        what: str | None,
        height: float = 0.0,
        heading: float = 0.0,
    ) -> None:
        who = what or (self.names[skip] if skip is not None else "a body")
        # robot ``skip`` at the place asked (a polygon: at ``heading``): the kernel's own test
        me = self._shape(x, y, heading, radius, skip if what is None else None)
        for k in range(int(self._NOBS[w])):
            ob = self._OB[w, k]
            if me[WS.BNV] > 0:
                inside = self._depth(me, None, ob) > WC.SLOP_M
            else:
                inside = _static_distance_py(ob, x, y) < radius
            if inside and not (what == "the ball" and ob[7] > 0 and height > 0.0):
                name = self.obstacle_names[w][k]
                where = "outside the boundary" if ob[0] == WL.OB_PLANE else f"on {name}"
                raise WorldError(f"{who} at ({x:g}, {y:g}) m is {where}")
        for j in range(self._starts[w], self._starts[w + 1]):
            if j == skip:
                continue
            s = self.robots._S[j]
            rj = float(self.robots._P[j, L.P_FOOTPRINT])
            other = self._shape(s[L.X], s[L.Y], s[L.HEADING], rj, j)
            if me[WS.BNV] > 0 or other[WS.BNV] > 0:
                hit = self._depth(me, other, None) > WC.SLOP_M
            else:
                hit = math.hypot(x - s[L.X], y - s[L.Y]) < radius + rj
            if hit:
                if what == "the ball" and height >= self.fields[w].robot_height_m:
                    continue
                raise WorldError(
                    f"{who} at ({x:g}, {y:g}) m overlaps {self.names[j]} at "
                    f"({s[L.X]:g}, {s[L.Y]:g}) m: place the bodies apart (robot.start_x_m, "
                    "robot.start_y_m, ball.start_x_m, ...)"
                )
        if what is None and self.balls[w].present:
            b = self._B[w]
            rb = self.balls[w].radius_m
            if me[WS.BNV] > 0:
                ball = self._shape(b[WL.B_X], b[WL.B_Y], 0.0, rb, None)
                hit = self._depth(me, ball, None) > WC.SLOP_M
            else:
                hit = math.hypot(x - b[WL.B_X], y - b[WL.B_Y]) < radius + rb
            if hit and b[WL.B_Z] < self.fields[w].robot_height_m:
                raise WorldError(
                    f"{who} at ({x:g}, {y:g}) m overlaps the ball at "
                    f"({b[WL.B_X]:g}, {b[WL.B_Y]:g}) m: place them apart (ball.start_x_m, "
                    "ball.start_y_m, robot.start_x_m, ...)"
                )

    def _shape(
        self, x: float, y: float, heading: float, radius: float, index: int | None
    ) -> NDArray[np.float64]:
        """A body-scratch row: a circle of ``radius`` at (x, y), or robot ``index``'s polygon
        at (x, y, heading)."""
        row = np.zeros(WS.NBODY)
        row[WS.BX], row[WS.BY], row[WS.BR] = x, y, radius
        row[WS.BIM] = row[WS.BII] = 1.0
        poly = self.footprint_polygon(index) if index is not None else np.zeros((0, 2))
        if len(poly):
            c, s = math.cos(heading), math.sin(heading)
            row[WS.BNV] = len(poly)
            world = np.column_stack(
                [x + c * poly[:, 0] - s * poly[:, 1], y + s * poly[:, 0] + c * poly[:, 1]]
            )
            row[WS.BV : WS.BV + 2 * len(poly)] = world.ravel()
        return row

    def _depth(
        self,
        me: NDArray[np.float64],
        other: NDArray[np.float64] | None,
        ob: NDArray[np.float64] | None,
    ) -> float:
        """How deep ``me`` overlaps ``other`` (a body row) or obstacle row ``ob``, m."""
        bd = np.zeros((3, WS.NBODY))
        bd[0] = me
        if other is not None:
            bd[1] = other
        ct = np.zeros((WC.MANIFOLD, WC.NCON))
        return float(
            WC.overlap_depth(
                bd,
                0,
                1 if other is not None else -1,
                ob if ob is not None else np.zeros(WL.NOB),
                ct,
            )
        )

    def _ball_in_robot_frame(self, index: int, w: int) -> tuple[float, float]:
        s = self.robots._S[index]
        b = self._B[w]
        dx, dy = b[WL.B_X] - s[L.X], b[WL.B_Y] - s[L.Y]
        c, sn = math.cos(s[L.HEADING]), math.sin(s[L.HEADING])
        return c * dx + sn * dy, -sn * dx + c * dy


def _static_distance_py(ob: NDArray[np.float64], x: float, y: float) -> float:
    """Signed distance of (x, y) to an obstacle row (the kernel's rule, in Python)."""
    from omnid.physics.world_shapes import static_distance

    return float(static_distance(ob, x, y)[0])


def _per_world(value: Any, nw: int, cls: type, name: str) -> list[Any]:
    items = [value] * nw if isinstance(value, cls) else list(value)
    if len(items) != nw:
        raise WorldError(f"{name}: {len(items)} sections for {nw} worlds")
    for item in items:
        if not isinstance(item, cls):
            raise TypeError(f"{name}: expected {cls.__name__}, got {type(item).__name__}")
        checked: Any = item
        checked.validate()
    return items
