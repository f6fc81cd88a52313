#!/usr/bin/env python3
"""Physics benchmark: prints figures, asserts nothing.

- JIT compile time (cold numba cache) and warm start (cache hit), each in a fresh process
- single-robot real-time factor, ticked once per controller period as the daemon does
- batch throughput at N = 1, 100, 10,000 in simulated robot-seconds per wall second
- the same single-robot scenario integrated by scipy solve_ivp (RK45, rtol 1e-6) on the same
  right-hand side, as a ratio
- N = 10,000 on the serial and on the threaded kernel side by side, against this machine's
  roofline (numpy copy bandwidth, dgemm flops; the kernel's flops and bytes per robot-substep)
- end to end through the CLI (warm JIT cache, in this process): a 10,000-variant 1 s
  ``omnid sweep`` and a 20 s ``omnid simulate`` with its CSV (no figure), and the same as fresh
  processes; ``--dask`` adds a sweep on a local Dask cluster of 1 and of 2 workers; the CSV
  path of ``simulate`` is also timed alone (no MCAP, no figure); ``--cli-only`` runs just these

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

import numba
import numpy as np

from omnid.physics import MODE_SPEED, RobotParams, Robots, body_to_motor_radps
from omnid.physics.batch_step import advance, advance_parallel
from omnid.physics.reference import run_reference

#: counted by hand from kernel.substep (terms, _implicit, _cap_traction once, _commit with its
#: cos/sin taken as ~20 flops each) plus half of a control period (2 substeps per period)
FLOPS_PER_SUBSTEP = 480
#: state row (65 float64) read and written, parameter row (44) read, per tick() call; the
#: per-wheel scratch (36 float64) stays in L1
STATE_BYTES = 65 * 8 * 2 + 44 * 8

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


def _kernel_args(r: Robots, ticks: int) -> tuple[object, ...]:
    return (
        r._P, r._S, r.mode, r.open_circuit, r.encoder_stuck, r.current_limited,
        r.voltage_saturated, r.encoder_count, r.rejected_inputs, ticks, r._tick,
    )  # fmt: skip


def bench_threads(repeats: int) -> float:
    """Serial and threaded kernel on N = 10,000, interleaved; returns the threaded rate."""
    n, ticks = 10_000, 200
    serial, threaded = [], []
    r = _robots(n)
    r.tick(1)
    for _ in range(repeats):
        t = time.perf_counter()
        advance(*_kernel_args(r, ticks), r._wk)
        serial.append(time.perf_counter() - t)
        t = time.perf_counter()
        advance_parallel(*_kernel_args(r, ticks))
        threaded.append(time.perf_counter() - t)
    s_rate = n * ticks * r.period_s / statistics.median(serial)
    p_rate = n * ticks * r.period_s / statistics.median(threaded)
    print(f"N = 10000 serial kernel                : {s_rate:9.0f} robot-s/s")
    print(
        f"N = 10000 threaded kernel ({numba.get_num_threads()} threads)   : {p_rate:9.0f} "
        f"robot-s/s  ({p_rate / s_rate:.2f}x, layer {numba.threading_layer()})"
    )
    return p_rate


def bench_roofline(rate: float) -> None:
    """The threaded kernel's flops and bytes against numpy's copy bandwidth and dgemm flops."""
    a = np.ones(25_000_000)
    b = np.empty_like(a)
    copy = min(_timed(lambda: np.copyto(b, a)) for _ in range(5))
    bandwidth = 2 * a.nbytes / copy
    m = np.ones((1500, 1500))
    gemm = min(_timed(lambda: m @ m) for _ in range(3))
    flops = 2 * 1500**3 / gemm
    substeps = rate * 1000 * RobotParams().simulation.substeps
    print(
        f"roofline: numpy copy {bandwidth / 1e9:5.1f} GB/s, dgemm {flops / 1e9:5.1f} GFLOP/s; "
        f"kernel {FLOPS_PER_SUBSTEP} flop and {STATE_BYTES / 400:.1f} B from memory per "
        f"robot-substep (tick(200))"
    )
    print(
        f"          kernel at {substeps * FLOPS_PER_SUBSTEP / 1e9:5.2f} GFLOP/s "
        f"({100 * substeps * FLOPS_PER_SUBSTEP / flops:.0f} % of dgemm), "
        f"{substeps * STATE_BYTES / 400 / 1e9:5.3f} GB/s "
        f"({100 * substeps * STATE_BYTES / 400 / bandwidth:.2f} % of the copy bandwidth)"
    )


def _timed(fn: Callable[[], object]) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


SWEEP = ["sweep", "--preset", "none", "--duration", "1", "--no-figure"]
SWEEP_SETS = ["--set", "friction.mu_max=0.1:0.5:100", "--set", "robot.mass_kg=12:22:100"]
SIMULATE = ["simulate", "--preset", "none", "--duration", "20", "--no-figure"]


def _cli(argv: list[str]) -> float:
    from omnid.cli import main

    with tempfile.TemporaryDirectory(prefix="omnid-bench-") as out:
        t = time.perf_counter()
        code = main([*argv, "--out", out])
        wall = time.perf_counter() - t
    if code != 0:
        raise SystemExit(f"omnid {' '.join(argv)} exited {code}")
    return wall


def _cli_process(argv: list[str]) -> float:
    with tempfile.TemporaryDirectory(prefix="omnid-bench-") as out:
        t = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "omnid", *argv, "--out", out], check=True, capture_output=True
        )
        return time.perf_counter() - t


def _simulate_csv(duration_s: float) -> float:
    """omnid simulate's CSV path alone (configuration, run_batch, TraceWriter; no MCAP, figure)."""
    from omnid.config import load_config
    from omnid.offline.metrics import BodyCommand
    from omnid.offline.run import plan_sampling, run_batch
    from omnid.trace import TraceWriter

    with tempfile.TemporaryDirectory(prefix="omnid-bench-") as out:
        t = time.perf_counter()
        params = load_config(preset=None, files=[], env={}, sets=[]).robot_params()
        sampling = plan_sampling(params.controller.rate_hz, duration_s, 0.001)
        with TraceWriter(os.path.join(out, "trace.csv")) as writer:
            run_batch([params], BodyCommand(2.0, 0.0, 0.0), sampling, writer.write)
        return time.perf_counter() - t


def bench_cli(repeats: int) -> None:
    _cli([*SIMULATE[:4], "0.01", "--no-figure"])  # warm up
    _simulate_csv(0.01)
    sweep = statistics.median(_cli([*SWEEP, *SWEEP_SETS]) for _ in range(repeats))
    sim = statistics.median(_cli(SIMULATE) for _ in range(repeats))
    csv = statistics.median(_simulate_csv(20.0) for _ in range(repeats))
    print(
        f"CLI sweep 10,000 variants x 1 s        : {10_000 / sweep:9.0f} robot-s/s ({sweep:.2f} s)"
    )
    print(f"simulate 20 s, trace.csv path alone    : {20 / csv:9.0f} x real time ({csv:.3f} s)")
    print(f"CLI simulate 20 s, CSV + trace.mcap    : {20 / sim:9.0f} x real time ({sim:.3f} s)")
    sweep_p = _cli_process([*SWEEP, *SWEEP_SETS])
    sim_p = _cli_process(SIMULATE)
    print(
        f"  as fresh processes (import, cache load): sweep {10_000 / sweep_p:.0f} robot-s/s "
        f"({sweep_p:.2f} s), simulate {20 / sim_p:.0f} x real time ({sim_p:.2f} s)"
    )


def bench_dask() -> None:
    sets = ["--set", "friction.mu_max=0.1:0.5:100", "--set", "robot.mass_kg=12:22:200"]
    for workers in (1, 2):
        wall = _cli([*SWEEP, *sets, "--dask", f"local:{workers}"])
        print(
            f"dask local:{workers} sweep 20,000 x 1 s       : {20_000 / wall:9.0f} robot-s/s "
            f"({wall:.2f} s, cluster start included)"
        )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, shorter runs")
    ap.add_argument("--no-compile", action="store_true", help="skip the fresh-process timings")
    ap.add_argument("--no-cli", action="store_true", help="skip the end-to-end CLI rows")
    ap.add_argument("--dask", action="store_true", help="add local Dask cluster sweeps")
    ap.add_argument("--cli-only", action="store_true", help="only the end-to-end CLI rows")
    args = ap.parse_args()
    repeats = 3 if args.quick else 5
    print(
        f"omnid physics benchmark (numpy {np.__version__}, numba {numba.__version__}, "
        f"{os.cpu_count()} cores, {numba.get_num_threads()} numba threads, substeps "
        f"{RobotParams().simulation.substeps} per 1 ms period)"
    )
    if args.cli_only:
        bench_cli(3 if args.quick else 5)
        return 0
    if not args.no_compile:
        bench_compile()
    _robots(1).tick(1)  # compile in this process
    sim_s = 2.0 if args.quick else 5.0
    wall = bench_single(sim_s, repeats)
    bench_batch((1, 100, 10_000), repeats)
    bench_reference(0.5 if args.quick else 1.0, wall, sim_s)
    bench_roofline(bench_threads(repeats))
    if not args.no_cli:
        bench_cli(3 if args.quick else 5)
    if args.dask:
        bench_dask()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
