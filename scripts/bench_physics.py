#!/usr/bin/env python3
"""Physics benchmark: prints figures, asserts nothing.

- JIT compile time (cold numba cache) and warm start (cache hit), each in a fresh process
- single-robot real-time factor, ticked once per controller period as the daemon does
- batch throughput at N = 1, 100, 10,000 in simulated robot-seconds per wall second
- the same single-robot scenario integrated by scipy solve_ivp (RK45, rtol 1e-6) on the same
  right-hand side, as a ratio

Medians of repeats in one run. Usage: ``.venv/bin/python scripts/bench_physics.py [--quick]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

import numpy as np

from omnid.physics import MODE_SPEED, RobotParams, Robots, body_to_motor_radps
from omnid.physics.reference import run_reference

_START = (
    "import time; t = time.perf_counter(); import omnid.physics as ph; "
    "r = ph.Robots(ph.RobotParams()); r.tick(1); print(time.perf_counter() - t)"
)


def _start_time(cache_dir: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run(
        [sys.executable, "-c", _START], env=env, check=True, capture_output=True, text=True
    )
    return float(out.stdout.strip().splitlines()[-1])


def _robots(n: int) -> Robots:
    p = RobotParams()
    r = Robots([p] * n)
    r.target_motor_radps[:] = body_to_motor_radps(p, 2.0, 0.0, 0.0)
    r.mode[:] = MODE_SPEED
    return r


def _median_time(fn: Callable[[], None], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def bench_compile() -> None:
    with tempfile.TemporaryDirectory(prefix="omnid-numba-") as cache:
        cold = _start_time(cache)
        warm = statistics.median(_start_time(cache) for _ in range(3))
    print(f"start (import + first tick), cold numba cache : {cold:7.2f} s  (JIT compile)")
    print(f"start (import + first tick), warm numba cache : {warm:7.2f} s")


def bench_single(sim_s: float, repeats: int) -> float:
    ticks = int(sim_s * 1000)

    def per_period() -> None:
        r = _robots(1)
        for _ in range(ticks):
            r.tick(1)

    wall = _median_time(per_period, repeats)
    print(
        f"single robot, tick(1) per period       : {sim_s / wall:9.0f} x real time "
        f"({wall / ticks * 1e6:.1f} us per tick)"
    )
    return wall


def bench_batch(sizes: tuple[int, ...], repeats: int) -> None:
    for n in sizes:
        ticks = max(20, min(5000, int(2e6 / n)))
        r = _robots(n)
        r.tick(1)

        def run(r: Robots = r, ticks: int = ticks) -> None:
            r.tick(ticks)

        wall = _median_time(run, repeats)
        rate = n * ticks * r.period_s / wall
        print(f"batch N = {n:6d}, tick({ticks:4d})            : {rate:9.0f} robot-s/s")


def bench_reference(sim_s: float, kernel_wall: float, kernel_sim_s: float) -> None:
    ticks = int(sim_s * 1000)
    ref = _robots(1)
    run_reference(ref, 2)  # warm up
    ref = _robots(1)
    t = time.perf_counter()
    y = run_reference(ref, ticks)
    wall = time.perf_counter() - t
    k = _robots(1)
    k.tick(ticks)
    dv = float(np.max(np.abs(np.array([k.vx_mps[0], k.vy_mps[0]]) - y[-1, 3:5])))
    dx = float(np.hypot(k.x_m[0] - y[-1, 0], k.y_m[0] - y[-1, 1]))
    kernel_per_s = kernel_wall / kernel_sim_s
    print(f"solve_ivp RK45 rtol 1e-6, same RHS    : {sim_s / wall:9.1f} x real time")
    print(
        f"kernel speed-up over solve_ivp        : {wall / sim_s / kernel_per_s:9.0f} x "
        f"(after {sim_s:g} s: |dv| = {dv:.1e} m/s, |dpos| = {dx:.1e} m)"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, shorter runs")
    ap.add_argument("--no-compile", action="store_true", help="skip the fresh-process timings")
    args = ap.parse_args()
    repeats = 3 if args.quick else 5
    print(
        f"omnid physics benchmark (numpy {np.__version__}, one core, substeps "
        f"{RobotParams().simulation.substeps} per 1 ms period)"
    )
    if not args.no_compile:
        bench_compile()
    _robots(1).tick(1)  # compile in this process
    sim_s = 2.0 if args.quick else 5.0
    wall = bench_single(sim_s, repeats)
    bench_batch((1, 100, 10_000), repeats)
    bench_reference(0.5 if args.quick else 1.0, wall, sim_s)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
