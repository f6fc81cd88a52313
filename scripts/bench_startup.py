#!/usr/bin/env python3
"""Start-up cost of the CLI: prints figures, asserts nothing.

- wall time of ``omnid --help`` and of a 0.01 s ``omnid simulate`` (no figure; with and, when
  the checkout has ``--no-mcap``, without trace.mcap), fresh processes, median of repeats
- the top import costs (``python -X importtime``) of each, summed per top-level package

Usage (each run is a fresh ``python -m omnid`` with ``PYTHONPATH=ROOT``):
  .venv/bin/python scripts/bench_startup.py [--repeat 7] [--root DIR] [--python PYTHON]
``--root`` is the checkout whose ``omnid`` is measured (default: this script's); numba's cache
is warmed by one run first, so the figures are warm starts.
"""

from __future__ import annotations

import argparse
import collections
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def _env(root: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(root)}


def timed(python: str, root: Path, argv: list[str], repeat: int) -> tuple[float, float]:
    """Median wall and CPU (user + system) time of ``python -m omnid ARGV``, fresh processes.

    The CPU time is the steadier figure on a machine that other work shares."""
    walls, cpus = [], []
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(
            [python, "-m", "omnid", *argv],
            env=_env(root),
            cwd=root,
            check=True,
            stdout=subprocess.DEVNULL,
        )
        walls.append(time.perf_counter() - t0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


def import_costs(python: str, root: Path, argv: list[str]) -> list[tuple[str, float]]:
    """Self import time per top-level package (s), largest first, of ``python -m omnid ARGV``."""
    result = subprocess.run(
        [python, "-X", "importtime", "-m", "omnid", *argv],
        env=_env(root),
        cwd=root,
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    per_package: collections.Counter[str] = collections.Counter()
    for line in result.stderr.splitlines():
        if not line.startswith("import time:") or "|" not in line:
            continue
        self_us, _, name = (part.strip() for part in line[len("import time:") :].split("|"))
        if self_us.isdigit():
            per_package[name.split(".")[0]] += int(self_us) / 1e6
    return per_package.most_common()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="runs per row (default 7)")
    parser.add_argument("--root", type=Path, default=HERE, help="checkout to measure")
    parser.add_argument("--python", default=sys.executable, help="interpreter (default: this)")
    parser.add_argument("--top", type=int, default=8, help="import rows per command (default 8)")
    args = parser.parse_args()
    root: Path = args.root.resolve()
    with tempfile.TemporaryDirectory() as tmp:
        simulate = ["simulate", "--preset", "none", "--duration", "0.01", "--no-figure"]
        simulate += ["--out", tmp]
        help_text = subprocess.run(
            [args.python, "-m", "omnid", "simulate", "--help"],
            env=_env(root),
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        rows = [
            ("omnid --help", ["--help"]),
            ("omnid simulate --duration 0.01 --no-figure", simulate),
        ]
        if "--no-mcap" in help_text:
            rows.append(("  ... --no-mcap", [*simulate, "--no-mcap"]))
        timed(args.python, root, simulate, 1)  # numba's cache and the bytecode are warm
        print(f"omnid start-up, {root} ({args.python}), median of {args.repeat}: wall, CPU")
        for label, argv in rows:
            wall, cpu = timed(args.python, root, argv, args.repeat)
            print(f"{label:<48} {wall:6.3f} s {cpu:6.3f} s")
        bare = statistics.median(_time_python(args.python, root) for _ in range(args.repeat))
        print(f"{'python -c pass (the interpreter alone)':<48} {bare:6.3f} s")
        for label, argv in rows[:2]:
            costs = import_costs(args.python, root, argv)
            total = sum(s for _, s in costs)
            top = ", ".join(f"{name} {s * 1e3:.0f}" for name, s in costs[: args.top])
            print(f"imports of {label}: {total * 1e3:.0f} ms; top (ms): {top}")
    return 0


def _time_python(python: str, root: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([python, "-c", "pass"], env=_env(root), cwd=root, check=True)
    return time.perf_counter() - t0


if __name__ == "__main__":
    sys.exit(main())
