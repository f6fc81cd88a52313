#!/usr/bin/env python3
"""World benchmark: prints figures, asserts nothing.

- a team of 10 robots (in speed mode, driving circles on an MSL field) and a ball, ticked as
  one batch: the world kernel against the same 10 robots without a world (the issue's "adds
  at most 20 %"), per call of 1 tick (the daemon) and of 1,000 ticks (offline)
- the same with polygon footprints (a 0.5 m square each) instead of circles
- a 10-robot match with a ball offline, as a real-time factor (simulated s per wall s), with
  circles and with squares
- 256 one-robot worlds (a sweep's shape) on numba's threads against the serial loop
- the daemon with 5 robots on one field and a ball in lockstep: Syncs handled per second

Medians of repeats in one run, interleaved. Usage: ``.venv/bin/python scripts/bench_world.py``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

from numba import get_num_threads, set_num_threads

from omnid.physics import MODE_SPEED, RobotParams, Robots, body_to_motor_radps
from omnid.physics.world import World
from omnid.physics.world_params import BallParams, FieldParams

MSL = FieldParams(preset="msl")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # tests.team.team_harness


#: the polygon rows' footprint: a 0.5 m square
SQUARE = "0.25 0.25; -0.25 0.25; -0.25 -0.25; 0.25 -0.25"


def _team(n: int, world: bool, polygon: bool = False) -> Robots:
    p = RobotParams()
    if polygon:
        p = p.replace(**{"robot.footprint_polygon_m": SQUARE})
    rows = [
        p.replace(
            **{
                "robot.start_x_m": -8.0 + 1.6 * (k % 10),
                "robot.start_y_m": -3.0 + 3.0 * (k // 10),
            }
        )
        for k in range(n)
    ]
    robots = Robots(rows)
    if world:
        World(robots, MSL, BallParams(start_x_m=0.5, start_y_m=1.5))
    robots.mode[:] = MODE_SPEED
    robots.target_motor_radps = body_to_motor_radps(p, 1.5, 0.3, 1.0)
    return robots


def _median(fn: Callable[[], None], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def bench_overhead(repeats: int) -> None:
    print("world step, 10 robots and a ball, against the same robots without a world:")
    plain, world, square = _team(10, False), _team(10, True), _team(10, True, polygon=True)
    for r in (plain, world, square):
        r.tick(1)
    threads = get_num_threads()
    for count, calls in ((1, 1000), (1000, 1)):
        results: dict[str, list[float]] = {"plain": [], "serial": [], "world": [], "square": []}
        for _ in range(repeats):  # interleaved
            runs = (("plain", plain), ("serial", plain), ("world", world), ("square", square))
            for name, r in runs:
                set_num_threads(1 if name == "serial" else threads)
                t = time.perf_counter()
                for _ in range(calls):
                    r.tick(count)
                results[name].append((time.perf_counter() - t) / (calls * count))
        set_num_threads(threads)
        a, s, b, q = (statistics.median(results[k]) for k in ("plain", "serial", "world", "square"))
        print(
            f"  tick({count:>4}) x {calls:>4}: without {a * 1e6:6.2f} us/tick "
            f"({threads} threads; serial {s * 1e6:6.2f}), with world {b * 1e6:6.2f} us/tick "
            f"(one world: serial), ratio {b / a:4.2f} ({b / s:4.2f} to serial); squares "
            f"{q * 1e6:6.2f} us/tick ({q / b:4.2f} x circles)"
        )


def bench_match(seconds: float, repeats: int) -> None:
    for polygon, label in ((False, "circles"), (True, "squares")):
        r = _team(10, True, polygon)
        r.tick(1)
        ticks = int(seconds * r.rate_hz)
        wall = _median(lambda r=r, ticks=ticks: r.tick(ticks), repeats)
        print(
            f"10-robot match with a ball offline ({label}): {seconds / wall:7.1f}x real time "
            f"({ticks} ticks)"
        )


def bench_sweep_worlds(repeats: int) -> None:
    n = 256
    p = RobotParams()
    rows = [p.replace(**{"robot.start_x_m": -1.0}) for _ in range(n)]
    r = Robots(rows)
    World(r, [MSL] * n, [BallParams()] * n, starts=list(range(n + 1)))
    r.mode[:] = MODE_SPEED
    r.target_motor_radps = body_to_motor_radps(p, 2.0, 0.0, 0.0)
    r.tick(1)
    threads = get_num_threads()
    par = _median(lambda: r.tick(200), repeats)
    set_num_threads(1)
    try:
        ser = _median(lambda: r.tick(200), repeats)
    finally:
        set_num_threads(threads)
    rate = n * 200 / r.rate_hz
    print(
        f"{n} one-robot worlds x 200 ticks: serial {rate / ser:8.0f} robot-s/s, "
        f"{threads} threads {rate / par:8.0f} robot-s/s ({ser / par:.2f}x)"
    )


def bench_daemon(syncs: int) -> None:
    """Five robots on one field in lockstep on virtual buses: Syncs per wall second."""
    import tempfile
    from pathlib import Path

    from tests.team.team_harness import TeamRun, drive, team_config

    with tempfile.TemporaryDirectory() as tmp:
        channels = [f"bench-world-{k}" for k in range(5)]
        toml = "".join(
            f'[team.robots.r{k}]\nchannel = "{ch}"\nrobot.start_x_m = {-4.0 + 2.0 * k}\n'
            for k, ch in enumerate(channels)
        )
        world = ['field.preset="msl"', "ball.start_y_m=2.0"]
        for sets, label in (([], "no world"), (world, "world")):
            config = team_config(Path(tmp), toml, sets)
            with TeamRun(config) as run:
                frames = {ch: drive() for ch in channels}
                run.step(channels[0], 10, frames)
                t = time.perf_counter()
                run.step(channels[0], syncs, frames)
                wall = time.perf_counter() - t
                received = sum(len(run.received(ch)) for ch in channels)
            print(
                f"daemon, 5 robots ({label}), lockstep: {syncs / wall:7.0f} Syncs/s "
                f"({received} frames to the hosts)"
            )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--no-daemon", action="store_true", help="skip the daemon row")
    args = ap.parse_args()
    repeats = 3 if args.quick else 7
    print(f"numba threads: {get_num_threads()}")
    bench_overhead(repeats)
    bench_match(5.0 if args.quick else 20.0, 3)
    bench_sweep_worlds(repeats)
    if not args.no_daemon:
        bench_daemon(300 if args.quick else 2000)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
