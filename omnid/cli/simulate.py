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
from omnid.errors import ConfigurationError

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
        'foxglove extra, DIR/trace.mcap. On a field (field.preset = "msl", docs/field.md) '
        "the robot plays with the ball: --kick fires its kicker once when the ball is on the "
        "plate, and DIR/ball.csv and DIR/events.csv hold the ball and the world's events.",
        [
            "omnid simulate --preset paper --duration 5 --out out/",
            "omnid simulate --command 0,1,0.5 --set friction.mu_max=0.4 --out out/side/",
            "omnid simulate --set field.preset='\"msl\"' --set robot.start_x_m=7 "
            "--set ball.start_x_m=8 --command 1,0,0 --kick 8 --out out/kick/",
        ],
    )
    add_config_args(parser)
    add_command_args(parser)
    parser.add_argument("--out", metavar="DIR", required=True, type=Path, help="output folder")
    parser.add_argument("--no-figure", action="store_true", help="do not draw figure.png")
    parser.add_argument("--no-mcap", action="store_true", help="do not write trace.mcap")
    parser.add_argument(
        "--kick",
        type=float,
        metavar="PULSE_MS",
        help="on a field: fire the kicker with this pulse once, when the ball is on the plate",
    )
    parser.add_argument("--chip", action="store_true", help="with --kick: a chip kick")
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

    from omnid.physics.world_params import FieldParams

    field = cfg.build(FieldParams)
    if args.kick is not None and not field.enabled:
        raise UsageError("--kick needs a field: --set field.preset='\"msl\"' (docs/field.md)")
    with TraceWriter(trace_path) as writer:
        if field.enabled:
            _play(cfg, params, command, sampling, args, on_block, out)
        else:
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


def _play(
    cfg: Any,
    params: Any,
    command: BodyCommand,
    sampling: Any,
    args: argparse.Namespace,
    on_block: Any,
    out: Path,
) -> None:
    """The robot on its field: trace rows to ``on_block``, DIR/ball.csv and DIR/events.csv."""
    import numpy as np

    from omnid.offline.world_play import BALL_COLUMNS, Play, run_play
    from omnid.physics.world import WorldError
    from omnid.physics.world_params import BallParams, FieldParams, KickerParams

    kicker = cfg.build(KickerParams)
    pulse_s = None if args.kick is None else args.kick * 1e-3
    play = Play(command, pulse_s, bool(args.chip))
    try:
        play.check(kicker)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    balls: list[np.ndarray] = []
    events: list[Any] = []

    def on_sample(rows: np.ndarray, ball: np.ndarray) -> None:
        on_block(rows[np.newaxis])
        balls.append(ball[0])

    try:
        (outcome,) = run_play(
            [params],
            [cfg.build(FieldParams)],
            [cfg.build(BallParams)],
            [kicker],
            play,
            sampling,
            on_sample,
            events,
        )
    except WorldError as exc:
        raise ConfigurationError(str(exc)) from None
    with (out / "ball.csv").open("w", encoding="utf-8") as f:
        f.write(",".join(BALL_COLUMNS) + "\n")
        for row in balls:
            f.write(",".join(f"{v:.9g}" for v in row) + "\n")
    with (out / "events.csv").open("w", encoding="utf-8") as f:
        f.write("t_s,kind,a,b,value\n")
        for e in events:
            f.write(f"{e.t_s:.9g},{e.kind},{e.a},{e.b},{e.value:.9g}\n")
    print(f"wrote {out / 'ball.csv'} and {out / 'events.csv'} ({len(events)} events)")
    kick = (
        "no kick"
        if outcome.kick_t_s != outcome.kick_t_s
        else (f"kick at t = {outcome.kick_t_s:.3f} s, {outcome.kick_speed_mps:.2f} m/s")
    )
    goal = (
        "no goal" if not outcome.goal else f"goal {outcome.goal:+.0f} at {outcome.goal_t_s:.3f} s"
    )
    print(f"world: {kick}; {goal}; the ball travelled {outcome.ball_travel_m:.2f} m")
