"""Speed of lockstep HIL tests: simulated seconds per wall second, in-process and child process.

    .venv/bin/python scripts/bench_hil.py [--seconds 10] [--skip-child]

Each row runs the worked example's drive program (examples/drive: 100 Hz commands, odometry
from 1 kHz feedback) for ``--seconds`` of simulated time in lockstep, 10 ms per step, and
prints wall time and simulated seconds per wall second; "emulator only" advances without any
software. Start-up (booting the emulator) is shown on its own row. Figures, not assertions.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples" / "drive"))

from drive import CYCLE_S, DriveProgram  # noqa: E402

from omnid.testing.factory import EmulatorFactory  # noqa: E402


def run(factory: EmulatorFactory, seconds: float, software: bool, **options: object) -> dict:
    t0 = time.perf_counter()
    emu = factory(**options)
    boot_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    if software:
        with emu.open_bus() as bus:
            drive = DriveProgram(bus, clock=lambda: emu.time_s)
            drive.drive_to(100.0)  # keeps driving for the whole run
            for _ in range(round(seconds / CYCLE_S)):
                drive.step()
                emu.advance(CYCLE_S)
    else:
        emu.advance(seconds)
    wall_s = time.perf_counter() - t0
    sim_s = emu.time_s
    emu.close()
    return {"boot_s": boot_s, "wall_s": wall_s, "sim_s": sim_s}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per row")
    ap.add_argument("--skip-child", action="store_true", help="in-process rows only")
    args = ap.parse_args()
    logging.getLogger("can").setLevel(logging.ERROR)  # python-can socketcand: partial reads
    factory = EmulatorFactory()
    rows = [
        ("in-process, emulator only", dict(software=False)),
        ("in-process, drive program", dict(software=True)),
    ]
    if not args.skip_child:
        rows += [
            ("child process (socketcand), emulator only", dict(software=False, process=True)),
            ("child process (socketcand), drive program", dict(software=True, process=True)),
        ]
    print(f"lockstep, {args.seconds:g} s simulated per row, 1 kHz feedback, 100 Hz commands")
    print(f"{'':44} {'boot s':>7} {'wall s':>7} {'sim s / wall s':>15}")
    for label, spec in rows:
        software = bool(spec.pop("software"))
        r = run(factory, args.seconds, software, **spec)
        print(f"{label:44} {r['boot_s']:7.2f} {r['wall_s']:7.2f} {r['sim_s'] / r['wall_s']:15.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
