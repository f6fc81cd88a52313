"""``omnid sweep``: a grid of parameter variants simulated as one batch -> sweep.csv (+ plot)."""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import sys
from pathlib import Path
from typing import Any

from omnid.cli.options import (
    UsageError,
    add_command,
    add_command_args,
    add_config_args,
    config_from_args,
)
from omnid.config import Config
from omnid.offline.figure import PLOT_HINT, PlotUnavailable, sweep_figure
from omnid.offline.grid import Axis, grid, split_sets, typed_axis
from omnid.offline.metrics import METRIC_COLUMNS, MetricsAccumulator
from omnid.offline.progress import Progress
from omnid.offline.run import common_rate_hz, parse_command, plan_sampling, run_batch
from omnid.offline.sweep_csv import write_sweep_csv


def add_parser(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "sweep",
        "simulate a parameter grid as one batch and write sweep.csv",
        "Simulate every combination of the varied keys (--set section.key=START:STOP:COUNT, "
        "evenly spaced, repeat for more axes) as ONE batch of robots, each from rest under the "
        "same command. Writes DIR/sweep.csv (one row per variant: varied values and metrics) and "
        "DIR/sweep.png when one or two keys vary. Other --set items are fixed overrides.",
        [
            "omnid sweep --set friction.mu_max=0.1:0.5:9 --duration 3 --out out/mu/",
            "omnid sweep --set controller.kp=0.02:0.2:10 --set controller.ki=0:2:10 --out out/pid/",
        ],
    )
    add_config_args(parser)
    add_command_args(parser)
    parser.add_argument("--out", metavar="DIR", required=True, type=Path, help="output folder")
    parser.add_argument("--no-figure", action="store_true", help="write only the CSV")
    parser.set_defaults(handler=run)


def _axes(cfg: Config, raw_axes: list[Axis]) -> list[Axis]:
    """Check each varied key exists, is a physics key, and has numeric values of its type."""
    physics = {f.name for f in dataclasses.fields(type(cfg.robot_params()))}
    axes = []
    for axis in raw_axes:
        if axis.key not in cfg.index.keys:
            section, _, name = axis.key.partition(".")
            known = section in cfg.index.sections
            hint = (
                cfg.index.suggest_key(section, name)
                if known
                else cfg.index.suggest_section(section)
            )
            raise UsageError(f"--set {axis.key}: unknown key{hint}")
        if axis.key.partition(".")[0] not in physics:
            raise UsageError(
                f"--set {axis.key}: only physics keys can vary ({', '.join(sorted(physics))})"
            )
        if axis.key == "controller.rate_hz":
            raise UsageError("--set controller.rate_hz: the controller rate cannot vary in a batch")
        try:
            axes.append(typed_axis(axis, cfg.index.keys[axis.key].default))
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    return axes


def run(args: argparse.Namespace) -> int:
    try:
        raw_axes, fixed = split_sets(args.set)
        command = parse_command(args.command)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if not raw_axes:
        raise UsageError("give at least one --set section.key=START:STOP:COUNT to vary")
    cfg = config_from_args(argparse.Namespace(**{**vars(args), "set": fixed}))
    axes = _axes(cfg, raw_axes)
    try:
        variants = grid(axes)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    params = [cfg.override(v, "sweep").robot_params() for v in variants]
    try:
        sampling = plan_sampling(common_rate_hz(params), args.duration, args.sample_period)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    metrics = MetricsAccumulator(command, len(params))
    label = f"sweep of {len(params)} variants"
    run_batch(params, command, sampling, metrics.update, Progress(label, args.duration))
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "sweep.csv"
    keys = [a.key for a in axes]
    write_sweep_csv(csv_path, keys, variants, metrics.result())
    print(f"wrote {csv_path} ({len(variants)} variants)")
    if args.no_figure or len(keys) > 2:
        if len(keys) > 2:
            print("no sweep.png: a plot is drawn when one or two keys vary", file=sys.stderr)
        return 0
    return _plot(csv_path, out / "sweep.png", _command_line(args))


def _command_line(args: argparse.Namespace) -> str:
    """The sweep's command line (without --out), for the figure's title."""
    words = ["omnid", "sweep", "--preset", args.preset]
    for name in args.config:
        words += ["--config", str(name)]
    for item in args.set:
        words += ["--set", item]
    words += ["--command", args.command, "--duration", f"{args.duration:g}"]
    words += ["--sample-period", f"{args.sample_period:g}"]
    return shlex.join(words)


def _plot(csv_path: Path, png: Path, title: str) -> int:
    from omnid.offline.sweep_csv import read_sweep_csv

    keys, columns = read_sweep_csv(csv_path)
    try:
        sweep_figure(keys, columns, [m for m in METRIC_COLUMNS if m in columns], png, title)
    except PlotUnavailable:
        print(f"omnid sweep: no figure: {PLOT_HINT}, then `omnid plot {csv_path}`", file=sys.stderr)
        return 0
    print(f"wrote {png}")
    return 0
