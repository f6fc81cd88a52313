"""``omnid simulate``: one robot from rest under a command -> trace.csv and figure.png."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from omnid.cli.commands import SUMMARIES
from omnid.cli.options import (
    UsageError,
    add_command,
    add_command_args,
    add_config_args,
    config_from_args,
)

if TYPE_CHECKING:
    from omnid.offline.metrics import BodyCommand


def add_parser(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "simulate",
        SUMMARIES["simulate"],
        "Simulate one robot from rest under a constant body-velocity command (turned into motor "
        "set speeds by the inverse kinematics, as the robot's software does). Writes "
        "DIR/trace.csv (see docs/offline.md for the columns), DIR/figure.png and, with the "
        "foxglove extra, DIR/trace.mcap.",
        [
            "omnid simulate --preset paper --duration 5 --out out/",
            "omnid simulate --command 0,1,0.5 --set friction.mu_max=0.4 --out out/side/",
        ],
    )
    add_config_args(parser)
    add_command_args(parser)
    parser.add_argument("--out", metavar="DIR", required=True, type=Path, help="output folder")
    parser.add_argument("--no-figure", action="store_true", help="do not draw figure.png")
    parser.add_argument("--no-mcap", action="store_true", help="do not write trace.mcap")
    parser.set_defaults(handler=run)


def _figure_title(command: BodyCommand, preset: str | None) -> str:
    return (
        f"omnid simulate: command (vx, vy, omega) = ({command.vx_mps:g} m/s, "
        f"{command.vy_mps:g} m/s, {command.omega_radps:g} rad/s), preset {preset or 'none'}"
    )


def run(args: argparse.Namespace) -> int:
    import numpy as np  # here, not at import: `omnid --help` need not load the physics

    from omnid.offline.progress import Progress
    from omnid.offline.run import parse_command, plan_sampling, run_batch
    from omnid.trace import TRACE_COLUMNS, TraceWriter

    cfg = config_from_args(args)
    params = cfg.robot_params()
    try:
        command = parse_command(args.command)
        sampling = plan_sampling(params.controller.rate_hz, args.duration, args.sample_period)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    trace_path = out / "trace.csv"
    progress = Progress("simulate", sampling.samples * sampling.period_s)
    keep = not (args.no_mcap and args.no_figure)
    blocks: list[np.ndarray] = []

    def on_block(block: np.ndarray) -> None:
        writer.write(block)
        if keep:
            blocks.append(block[:, 0])  # the one robot's rows, kept for the MCAP and the figure

    with TraceWriter(trace_path) as writer:
        run_batch([params], command, sampling, on_block, progress)
    print(f"wrote {trace_path} ({writer.rows_written} rows)")
    if not keep:
        return 0
    table = np.concatenate(blocks)
    columns = {name: table[:, k] for k, name in enumerate(TRACE_COLUMNS)}
    if not args.no_mcap:
        from omnid.foxglove.offline import write_trace_mcap

        mcap_path = write_trace_mcap(columns, out / "trace.mcap", cfg, command)
        if mcap_path is not None:  # None: the foxglove extra is not installed
            print(f"wrote {mcap_path}")
    if args.no_figure:
        return 0
    from omnid.offline.figure import PLOT_HINT, PlotUnavailable, trace_figure

    figure_path = out / "figure.png"
    try:
        trace_figure(
            columns,
            figure_path,
            _figure_title(command, cfg.preset),
            (command.vx_mps, command.vy_mps, command.omega_radps),
        )
    except PlotUnavailable:
        print(
            f"omnid simulate: no figure: {PLOT_HINT}, then run `omnid plot {trace_path}`",
            file=sys.stderr,
        )
        return 0
    print(f"wrote {figure_path}")
    return 0
