"""``omnid sweep``: a grid of parameter variants simulated as one batch -> sweep.csv (+ plot)."""

from __future__ import annotations

import argparse
import dataclasses
import os
import shlex
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from omnid.cli.commands import SUMMARIES
from omnid.cli.options import (
    UsageError,
    add_command,
    add_command_args,
    add_config_args,
    config_from_args,
)
from omnid.config import Config
from omnid.offline.chunks import (
    DEFAULT_CHUNK,
    ChunkFailed,
    ChunkResult,
    Job,
    chunk_jobs,
    run_local,
)
from omnid.offline.dask_run import dask_client, run_dask, worker_threads
from omnid.offline.figure import PLOT_HINT, PlotUnavailable, sweep_figure
from omnid.offline.grid import Axis, parse_axis, split_sets, typed_axis
from omnid.offline.metrics import METRIC_COLUMNS, BodyCommand
from omnid.offline.progress import Progress
from omnid.offline.run import parse_command, plan_sampling
from omnid.offline.sweep_csv import SweepCsvWriter
from omnid.offline.variants import (
    SweepPlan,
    check_plan,
    grid_plan,
    parse_sampler,
    parse_span,
    sampled_plan,
)


def add_parser(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "sweep",
        SUMMARIES["sweep"],
        "Simulate every combination of the varied keys (--set section.key=START:STOP:COUNT, "
        "evenly spaced, repeat for more axes) as ONE batch of robots, each from rest under the "
        "same command. Writes DIR/sweep.csv (one row per variant: varied values and metrics) and "
        "DIR/sweep.png when one or two keys vary. Other --set items are fixed overrides. On a "
        'field (field.preset = "msl", docs/field.md) each variant is a world of its own with '
        "its ball: ball.*, kicker.* and field.* keys may vary too, --kick fires the kicker once "
        "when the ball is on the plate, and sweep.csv holds the kick, the ball's travel and "
        "the goal per variant.",
        [
            "omnid sweep --set friction.mu_max=0.1:0.5:9 --duration 3 --out out/mu/",
            "omnid sweep --set controller.kp=0.02:0.2:10 --set controller.ki=0:2:10 --out out/pid/",
            "omnid sweep --set field.preset='\"msl\"' --set robot.start_x_m=7.5 "
            "--set ball.start_x_m=8 --command 1,0,0 --kick 8 "
            "--set kicker.efficiency=0.02:0.08:4 --set ball.rolling_resistance=0.01:0.05:3 "
            "--out out/kick/",
        ],
    )
    add_config_args(parser)
    add_command_args(parser)
    parser.add_argument("--out", metavar="DIR", required=True, type=Path, help="output folder")
    parser.add_argument("--no-figure", action="store_true", help="write only the CSV")
    parser.add_argument(
        "--kick",
        type=float,
        metavar="PULSE_MS",
        help="on a field: each robot fires its kicker once, with this pulse, when the ball is "
        "on its plate",
    )
    parser.add_argument("--chip", action="store_true", help="with --kick: chip kicks")
    parser.add_argument(
        "--sample",
        metavar="KIND:N",
        help="instead of the full grid, N variants in the box of --set key=START:STOP ranges: "
        "lhs (Latin hypercube) or random (uniform)",
    )
    parser.add_argument(
        "--sample-seed", metavar="SEED", type=int, default=0, help="seed of --sample (default 0)"
    )
    parser.add_argument(
        "--dask",
        metavar="ADDRESS",
        help="run the chunks on a Dask cluster: a scheduler address (tcp://host:8786), or "
        "local[:WORKERS] for a local cluster (needs the omnid[dask] extra)",
    )
    parser.add_argument(
        "--chunk-size",
        metavar="N",
        type=int,
        help=f"variants per chunk (one batch each; default {DEFAULT_CHUNK}, with --dask "
        "about four chunks per worker, at most that)",
    )
    parser.set_defaults(handler=run)


def _axes(cfg: Config, raw_axes: list[Axis]) -> list[Axis]:
    """Check each varied key exists, is a physics key (or on a field a world key: ball,
    kicker, field), and has numeric values of its type."""
    physics = {f.name for f in dataclasses.fields(type(cfg.robot_params()))}
    if _on_field(cfg):
        physics |= {"ball", "kicker", "field"}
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


def _plan(args: argparse.Namespace, cfg: Config) -> SweepPlan:
    """The sweep's variants: the grid of the range items, or --sample over START:STOP spans."""
    try:
        if args.sample is None:
            raw_axes, fixed = split_sets(args.set)
            for item in fixed:
                if parse_span(item) is not None:
                    raise ValueError(f"--set {item}: a range needs :COUNT (or use --sample)")
            axes = _axes(cfg, raw_axes)
            return grid_plan(axes, [_is_int(cfg, a.key) for a in axes])
        sampler = parse_sampler(args.sample)
        spans = _spans(args.set)
        typed = _axes(cfg, spans)
        return sampled_plan(typed, [_is_int(cfg, a.key) for a in typed], sampler, args.sample_seed)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _spans(sets: list[str]) -> list[Axis]:
    spans = []
    for item in sets:
        if parse_axis(item) is not None:
            raise ValueError(f"--set {item}: with --sample give key=START:STOP (no COUNT)")
        span = parse_span(item)
        if span is not None:
            spans.append(span)
    return spans


def _fixed_sets(args: argparse.Namespace) -> list[str]:
    """The --set items that are ordinary overrides (not ranges)."""
    return [s for s in args.set if parse_axis(s) is None and parse_span(s) is None]


def _on_field(cfg: Config) -> bool:
    from omnid.physics.world_params import FieldParams

    return bool(cfg.build(FieldParams).enabled)


def _is_int(cfg: Config, key: str) -> bool:
    default = cfg.index.keys[key].default
    return isinstance(default, int) and not isinstance(default, bool)


def run(args: argparse.Namespace) -> int:
    try:
        command = parse_command(args.command)
        fixed = _fixed_sets(args)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    cfg = config_from_args(argparse.Namespace(**{**vars(args), "set": fixed}))
    plan = _plan(args, cfg)
    if not plan.keys:
        raise UsageError("give at least one --set section.key=START:STOP:COUNT to vary")
    base = cfg.robot_params()
    if _on_field(cfg):
        return _world_sweep(args, cfg, plan, command)
    if args.kick is not None:
        raise UsageError("--kick needs a field: --set field.preset='\"msl\"' (docs/field.md)")
    try:
        check_plan(base, plan)
        sampling = plan_sampling(base.controller.rate_hz, args.duration, args.sample_period)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.chunk_size is not None and args.chunk_size < 1:
        raise UsageError(f"--chunk-size {args.chunk_size}: at least 1")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "sweep.csv"
    failed = _execute(
        args,
        len(plan),
        plan.keys,
        METRIC_COLUMNS,
        lambda chunk, threads: chunk_jobs(base, plan, command, sampling, chunk, threads),
        csv_path,
    )
    if failed:
        return _report_failures(failed, plan.keys, out / "sweep_failed.csv")
    keys = list(plan.keys)
    if args.no_figure or len(keys) > 2 or args.sample is not None:
        if len(keys) > 2:
            print("no sweep.png: a plot is drawn when one or two keys vary", file=sys.stderr)
        elif args.sample is not None and not args.no_figure:
            print("no sweep.png: sampled variants are not on a grid", file=sys.stderr)
        return 0
    return _plot(csv_path, out / "sweep.png", _command_line(args))


def _execute(
    args: argparse.Namespace,
    total: int,
    keys: tuple[str, ...],
    columns: tuple[str, ...],
    make_jobs: Callable[[int, int], Iterator[Job]],
    csv_path: Path,
    on_failure: Callable[[ChunkFailed], None] | None = None,
) -> list[ChunkFailed]:
    """Run every chunk (here or on Dask), streaming rows to ``csv_path``; the failed chunks.

    ``make_jobs(chunk, threads)`` cuts the sweep into jobs of ``chunk`` variants, each running
    on ``threads`` numba threads (0: all); ``on_failure`` may raise for a failure that is the
    user's (a placement that does not fit) rather than the chunk's."""
    failed: list[ChunkFailed] = []
    with SweepCsvWriter(csv_path, keys, columns) as writer:
        progress = Progress(f"sweep of {total} variants", total, unit="variants")
        done = [0]

        def on_result(result: ChunkResult) -> None:
            writer.add(result.start, result.values, result.metrics)
            done[0] += result.values.shape[0]
            progress.update(done[0])

        def on_failed(failure: ChunkFailed) -> None:
            if on_failure is not None:
                on_failure(failure)
            failed.append(failure)
            writer.skip(failure.job.start, failure.job.values.shape[0])
            done[0] += failure.job.values.shape[0]
            progress.update(done[0])

        try:
            if args.dask is None:
                run_local(make_jobs(args.chunk_size or DEFAULT_CHUNK, 0), on_result, on_failed)
            else:
                with dask_client(args.dask) as client:
                    threads = worker_threads(client)
                    chunk = args.chunk_size or max(
                        1, min(DEFAULT_CHUNK, -(-total // (4 * threads)))
                    )
                    per_thread = max(1, (os.cpu_count() or 1) // threads)
                    run_dask(client, make_jobs(chunk, per_thread), on_result, on_failed)
        finally:
            progress.close()
    print(f"wrote {csv_path} ({writer.rows_written} of {total} variants)")
    return failed


def _report_failures(failed: list[ChunkFailed], keys: tuple[str, ...], path: Path) -> int:
    """Name each failed chunk and write its parameter rows to ``path``; exit status 1."""
    with SweepCsvWriter(path, keys, (), ordered=False) as writer:
        for failure in failed:
            print(f"omnid sweep: chunk failed twice: {failure}", file=sys.stderr)
            writer.add(
                failure.job.start, failure.job.values, np.empty((len(failure.job.values), 0))
            )
    print(f"omnid sweep: parameters of the failed variants: {path}", file=sys.stderr)
    return 1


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


def _world_sweep(
    args: argparse.Namespace, cfg: Config, plan: SweepPlan, command: BodyCommand
) -> int:
    """Every variant a world of its own, in chunks of one batch each (here or on Dask);
    sweep.csv: the variant, its values and its outcomes."""
    from omnid.errors import ConfigurationError
    from omnid.offline.world_play import OUTCOME_COLUMNS, Play, WorldChunkJob, variant_sections
    from omnid.physics.world import WorldError
    from omnid.physics.world_params import BallParams, FieldParams, KickerParams
    from omnid.schema import ParameterError

    base = cfg.robot_params()
    world = (cfg.build(FieldParams), cfg.build(BallParams), cfg.build(KickerParams))
    total = len(plan)
    if args.chunk_size is not None and args.chunk_size < 1:
        raise UsageError(f"--chunk-size {args.chunk_size}: at least 1")
    try:  # every variant's values are checked here, before a chunk runs anywhere
        _params, _fields, _balls, kickers = variant_sections(
            base, world, plan.keys, plan.integer, plan.values(0, total)
        )
        sampling = plan_sampling(base.controller.rate_hz, args.duration, args.sample_period)
        play = Play(command, None if args.kick is None else args.kick * 1e-3, bool(args.chip))
        for k in kickers:
            play.check(k)
    except ParameterError as exc:
        raise UsageError(f"sweep: {exc}") from None
    except ValueError as exc:
        raise UsageError(str(exc)) from None

    def jobs(chunk: int, threads: int) -> Iterator[Job]:
        for start in range(0, total, chunk):
            values = plan.values(start, min(start + chunk, total))
            yield WorldChunkJob(
                base=base,
                keys=plan.keys,
                integer=plan.integer,
                values=values,
                sampling=sampling,
                start=start,
                threads=threads,
                world=world,
                play=play,
            )

    def placement(failure: ChunkFailed) -> None:
        if isinstance(failure.error, WorldError):
            raise ConfigurationError(str(failure.error)) from None

    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    path = out / "sweep.csv"
    failed = _execute(args, total, plan.keys, OUTCOME_COLUMNS, jobs, path, placement)
    if failed:
        return _report_failures(failed, plan.keys, out / "sweep_failed.csv")
    from omnid.offline.sweep_csv import read_sweep_csv

    _keys, columns = read_sweep_csv(path)
    print(f"{total} variants, {int(np.sum(columns['goal'] > 0))} with a goal")
    if not args.no_figure:
        print("no sweep.png: a sweep on a field writes the CSV only", file=sys.stderr)
    return 0
