"""One identification from logs to a fit: read, decode, replay, estimate the delay, fit, and
hold a log out."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from omnid.config import Config
from omnid.errors import UsageError
from omnid.identify.decoded import LogData
from omnid.identify.fit import FitResult, Fitter, Problem
from omnid.identify.keys import DEFAULT_KEYS, FitKey, fit_keys
from omnid.identify.logs import read_log
from omnid.identify.pose_clock import on_log_clock
from omnid.identify.pose_files import DEFAULT_POSE_OPTIONS, PoseOptions, read_poses
from omnid.identify.readers import LogReader, log_reader
from omnid.identify.replay import ModelTrace, Replay
from omnid.identify.residuals import Signals
from omnid.nodes import FirmwareParams
from omnid.physics.robot_params import RobotParams
from omnid.protocol import Protocol


@dataclass(frozen=True)
class Run:
    """One log ready to replay: its data, replay and signals."""

    path: Path
    data: LogData
    replay: Replay
    signals: Signals
    pose_source: str = ""
    pose_warnings: tuple[str, ...] = ()

    def trace(self, params: Sequence[RobotParams]) -> ModelTrace:
        """The model trace of ``params`` on this log."""
        return self.replay.run(params)


@dataclass(frozen=True)
class Identification:
    """Everything the report needs."""

    config: Config
    base: RobotParams
    fitted: RobotParams
    runs: tuple[Run, ...]
    holdout: Run | None
    result: FitResult
    delay_s: float
    warnings: tuple[str, ...]
    problem_keys: tuple[FitKey, ...] = ()

    def error(self, run: Run, params: RobotParams) -> float:
        """The cost of ``params`` on ``run`` (sum of the blocks' mean squared normalised errors)."""
        r = run.signals.residuals(run.trace([params]))
        return float((r**2).sum())


#: a delay shorter than this many controller periods is within the model's own lag: not applied
MIN_DELAY_TICKS = 2


def _delay(runs: Sequence[Run], params: RobotParams) -> float:
    estimates = [r.signals.estimate_delay(r.trace([params])) for r in runs]
    return sum(estimates) / len(estimates)


def drive_reader(config: Config) -> LogReader:
    """The reader of the configured drive's logs (``protocol.profile``: DBC or CiA 402)."""
    from omnid.physics.params import per_wheel
    from omnid.profiles import configured_drive

    kt = per_wheel(config.robot_params().motor.torque_constant_nm_per_a)
    return log_reader(configured_drive(config), kt)


def drive_protocol(config: Config) -> Protocol:
    """The configured DBC protocol (to generate DBC logs); UsageError for another profile."""
    from omnid.profiles import configured_drive

    protocol = configured_drive(config).frame_decoder()
    if not isinstance(protocol, Protocol):
        raise UsageError(
            f"protocol.profile = {config.value('protocol.profile')!r} has no DBC protocol"
        )
    return protocol


def load_run(
    path: Path,
    pose_path: Path | None,
    config: Config,
    reader: LogReader,
    pose_options: PoseOptions = DEFAULT_POSE_OPTIONS,
) -> Run:
    """Read, decode and prepare one log (and its poses, put on the log's clock)."""
    base = config.robot_params()
    log = read_log(path)
    data = reader.decode(log)
    t0 = float(log.times_s[0])
    pose = None
    if pose_path is not None:
        raw = read_poses(pose_path, pose_options)
        pose = on_log_clock(raw, t0, t0 + data.duration_s, pose_options.offset_s, pose_path.name)
    replay = Replay(
        data,
        reader.replay_drive(data),
        config.build(FirmwareParams),
        base.controller.rate_hz,
        reader.service_period_s,
    )
    signals = Signals(data, pose, t0, base.encoder.counts_per_rev)
    if pose is None:
        return Run(path, data, replay, signals)
    return Run(path, data, replay, signals, pose.source, pose.warnings)


def _pose_delays(runs: Sequence[Run], params: RobotParams) -> list[str]:
    """Estimate and apply each run's pose measurement delay; a progress line per run."""
    lines = []
    for r in runs:
        if r.signals.pose_blocks:
            r.signals.pose_delay_s = r.signals.estimate_pose_delay(r.trace([params]))
            lines.append(
                f"{r.path.name}: pose measurement delay {r.signals.pose_delay_s * 1e3:.3g} ms "
                "(cross-correlation of the pose accelerations at the preset)"
            )
    return lines


def identify(
    logs: Sequence[Path],
    config: Config,
    poses: Sequence[Path] = (),
    keys: Sequence[str] = DEFAULT_KEYS,
    holdout: Path | None = None,
    progress: Callable[[str], None] | None = None,
    samples: int = 8,
    starts: int = 2,
    max_evaluations: int = 12,
    fit_delay: bool = True,
    pose_options: PoseOptions = DEFAULT_POSE_OPTIONS,
) -> Identification:
    """Fit ``keys`` of ``config``'s robot to ``logs``; ``poses[i]`` belongs to ``logs[i]``."""
    if not logs:
        raise UsageError("no log given")
    if len(poses) > len(logs):
        raise UsageError(f"{len(poses)} pose files for {len(logs)} logs (one per log, in order)")
    reader = drive_reader(config)
    base = config.robot_params()
    pose_for = list(poses) + [None] * (len(logs) - len(poses))
    runs = [
        load_run(p, q, config, reader, pose_options) for p, q in zip(logs, pose_for, strict=True)
    ]
    warnings = [w for r in runs for w in (*r.data.warnings, *r.pose_warnings)]
    delay = 0.0
    period = 1.0 / base.controller.rate_hz
    if fit_delay:
        estimate = _delay(runs, base)
        delay = estimate if estimate >= MIN_DELAY_TICKS * period else 0.0
        for r in runs:
            r.signals.delay_s = delay
        if progress is not None:
            progress(
                f"command-to-effect delay {estimate * 1e3:.3g} ms (cross-correlation at the "
                f"preset){'' if delay else ': below 2 controller periods, not applied'}"
            )
        for line in _pose_delays(runs, base):
            if progress is not None:
                progress(line)
    problem = Problem(
        [(r.replay, r.signals) for r in runs],
        base,
        fit_keys(config.index, base, keys),
        progress,
    )
    result = Fitter(problem, samples, starts, max_evaluations).run()
    fitted = problem.params(result.x)
    if fit_delay:
        after = _delay(runs, fitted)
        if abs(after - delay) >= MIN_DELAY_TICKS * period:
            warnings.append(
                f"the delay estimated with the fitted model ({after * 1e3:.3g} ms) differs from "
                f"the one applied ({delay * 1e3:.3g} ms): the dynamics and the delay trade; "
                "record sharper steps"
            )
    held = None
    if holdout is not None:
        held = load_run(holdout, None, config, reader)
        held.signals.delay_s = delay
        warnings += list(held.data.warnings)
    if not math.isfinite(result.cost):
        raise UsageError("the fit found no finite cost")
    return Identification(
        config,
        base,
        fitted,
        tuple(runs),
        held,
        result,
        delay,
        tuple(warnings),
        tuple(problem.keys),
    )
