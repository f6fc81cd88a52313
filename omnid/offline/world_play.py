"""A world offline: robots from rest under a command, on a field with a ball, kicking once
when the light barrier sees the ball (``omnid simulate`` and ``omnid sweep`` on a field).

Each variant is a world of its own (one robot, its field, ball and kicker), all in one batch
and one kernel call per sample (:class:`~omnid.physics.world.World` with one world per row).
The capacitor starts full (``kicker.max_voltage_v``): a kick of ``pulse_s`` releases
``pulse(kicker, V_max, pulse_s)`` (docs/field.md). Pure: no I/O.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from omnid.offline.chunks import ChunkResult, VariantChunk, use_threads
from omnid.offline.metrics import BodyCommand
from omnid.offline.run import Sampling, start_robots
from omnid.physics import world_layout as WL
from omnid.physics.kicker import pulse
from omnid.physics.world import World, WorldEvent
from omnid.physics.world_params import BallParams, FieldParams, KickerParams
from omnid.trace import sample_rows

#: ball columns of ``ball.csv`` (one row per sample)
BALL_COLUMNS = ("t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "in_goal")
#: per-variant outcome columns of a world sweep
OUTCOME_COLUMNS = (
    "kick_t_s",
    "kick_speed_mps",
    "ball_travel_m",
    "ball_max_speed_mps",
    "goal",
    "goal_t_s",
)


@dataclass(frozen=True)
class Play:
    """What each robot does: drive at ``command``; with ``kick_pulse_s`` fire once (flat, or
    ``chip``) the first time the ball is on its plate."""

    command: BodyCommand
    kick_pulse_s: float | None = None
    chip: bool = False

    def check(self, kicker: KickerParams) -> None:
        """ValueError for a pulse the board would not fire."""
        p = self.kick_pulse_s
        if p is not None and not (math.isfinite(p) and 0.0 < p <= kicker.max_pulse_s):
            raise ValueError(
                f"--kick {p * 1e3:g} ms: a pulse in (0, {kicker.max_pulse_s * 1e3:g}] ms "
                "(kicker.max_pulse_s)"
            )


@dataclass
class Outcome:
    """One variant's result (NaN: did not happen)."""

    kick_t_s: float = math.nan
    kick_speed_mps: float = math.nan
    ball_travel_m: float = 0.0
    ball_max_speed_mps: float = 0.0
    goal: float = 0.0
    goal_t_s: float = math.nan

    def row(self) -> list[float]:
        return [float(getattr(self, name)) for name in OUTCOME_COLUMNS]


def run_play(
    params: Sequence[Any],
    fields: Sequence[FieldParams],
    balls: Sequence[BallParams],
    kickers: Sequence[KickerParams],
    play: Play,
    sampling: Sampling,
    on_sample: Callable[[np.ndarray, np.ndarray], None] | None = None,
    events: list[WorldEvent] | None = None,
    *,
    validated: bool = False,
) -> list[Outcome]:
    """Run every variant (a world each) for ``sampling``; returns their outcomes.

    ``on_sample(rows, balls)`` gets, at t = 0 and after every sample, the trace rows (N,
    len(omnid.trace.TRACE_COLUMNS)) and the ball rows (N, len(BALL_COLUMNS)); ``events``
    collects the world's events.
    """
    n = len(params)
    robots = start_robots(params, play.command, validated=validated)
    world = World(robots, list(fields), list(balls), list(kickers), starts=list(range(n + 1)))
    start = world.ball_state()[:, [WL.B_X, WL.B_Y]].copy()
    outcomes = [Outcome() for _ in range(n)]
    pending = np.full(n, play.kick_pulse_s is not None)
    _emit(robots, world, on_sample)
    for _ in range(sampling.samples):
        robots.tick(sampling.ticks_per_sample)
        b = world.ball_state()
        speed = np.hypot(b[:, WL.B_VX], b[:, WL.B_VY])
        for row in np.flatnonzero(pending).tolist():
            if world.kick_zone(row):
                k = world.kickers[row]
                energy, _after = pulse(k, k.max_voltage_v, float(play.kick_pulse_s or 0.0))
                v = world.kick(row, energy, chip=play.chip)
                outcomes[row].kick_t_s, outcomes[row].kick_speed_mps = robots.t_s, v
                pending[row] = False
        for o, s in zip(outcomes, speed.tolist(), strict=True):
            o.ball_max_speed_mps = max(o.ball_max_speed_mps, s)
        for event in world.drain_events():
            if events is not None:
                events.append(event)
            if event.kind == "goal" and outcomes[event.world].goal == 0.0:
                outcomes[event.world].goal = event.value
                outcomes[event.world].goal_t_s = event.t_s
        _emit(robots, world, on_sample)
    b = world.ball_state()
    for k, o in enumerate(outcomes):
        o.ball_travel_m = float(np.hypot(*(b[k, [WL.B_X, WL.B_Y]] - start[k])))
    return outcomes


def _emit(robots: Any, world: World, on_sample: Callable[..., None] | None) -> None:
    if on_sample is None:
        return
    b = world.ball_state()
    radius = np.array([f[WL.F_BALL_R] for f in world._F])
    balls = np.column_stack(
        [
            np.full(b.shape[0], robots.t_s),
            b[:, WL.B_X],
            b[:, WL.B_Y],
            b[:, WL.B_Z] + radius,
            b[:, WL.B_VX],
            b[:, WL.B_VY],
            b[:, WL.B_VZ],
            b[:, WL.B_GOAL],
        ]
    )
    on_sample(sample_rows(robots), balls)


#: the world sections a sweep may vary (beside the robot's physics sections)
WORLD_SECTIONS = {"field": FieldParams, "ball": BallParams, "kicker": KickerParams}


def variant_sections(
    base: Any,
    world: tuple[FieldParams, BallParams, KickerParams],
    keys: Sequence[str],
    integer: Sequence[bool],
    values: np.ndarray,
) -> tuple[list[Any], list[FieldParams], list[BallParams], list[KickerParams]]:
    """Each variant's robot parameters and world sections, validated (ParameterError on a
    bad value, naming the key)."""
    params, fields, balls, kickers = [], [], [], []
    for row in values:
        robot: dict[str, object] = {}
        parts: dict[str, dict[str, object]] = {name: {} for name in WORLD_SECTIONS}
        for key, whole, value in zip(keys, integer, row, strict=True):
            section, _, name = key.partition(".")
            typed = int(value) if whole else float(value)
            if section in WORLD_SECTIONS:
                parts[section][name] = typed
            else:
                robot[key] = typed
        p = base.replace(**robot) if robot else base
        p.validate()
        field = dataclasses.replace(world[0], **parts["field"])  # type: ignore[arg-type]
        ball = dataclasses.replace(world[1], **parts["ball"])  # type: ignore[arg-type]
        kicker = dataclasses.replace(world[2], **parts["kicker"])  # type: ignore[arg-type]
        field.validate()
        ball.validate()
        kicker.validate()
        params.append(p)
        fields.append(field)
        balls.append(ball)
        kickers.append(kicker)
    return params, fields, balls, kickers


@dataclass(frozen=True, kw_only=True)
class WorldChunkJob(VariantChunk):
    """Variants of a sweep on a field, self-contained (here or on a Dask worker): each a world
    of its own, all in one batch; its rows are the variants' outcomes."""

    world: tuple[FieldParams, BallParams, KickerParams]
    play: Play

    def run(self) -> ChunkResult:
        """Run the chunk's worlds; WorldError for a placement that does not fit."""
        use_threads(self.threads)
        params, fields, balls, kickers = variant_sections(
            self.base, self.world, self.keys, self.integer, self.values
        )
        outcomes = run_play(
            params, fields, balls, kickers, self.play, self.sampling, validated=True
        )
        rows = np.array([o.row() for o in outcomes], dtype=np.float64)
        return ChunkResult(self.start, self.values, rows.reshape(len(outcomes), -1))
