"""The round trip through the daemon: ``omnid excite`` records a robot with planted parameters
(``omnid run`` in-process, lockstep), ``omnid identify`` fits the log, the daemon is started
again with nothing but ``--config fitted.toml`` and the same manoeuvre is driven: its feedback
reproduces the recorded feedback within the error the fit reported, and much closer than the
preset's daemon does. This checks the daemon against identify's own replay, not a double."""

from __future__ import annotations

import struct
import uuid
from collections.abc import Iterator, Sequence
from pathlib import Path

import can
import numpy as np
import pytest

from omnid.cli import main
from omnid.config import Config, load_config
from omnid.daemon.runner import setup_from_config
from omnid.identify.report import FITTED, write_outputs
from omnid.identify.session import identify
from tests.daemon.daemon_harness import FEEDBACK_IDS, RunningDaemon, make_setup
from tests.support import leak_check

#: the robot on the floor: each wheel's winding its own, a slippery carpet
PLANTED = ["motor.resistance_ohm=[0.36, 0.42, 0.48]", "friction.mu_max=0.35"]
KEYS = ["motor.resistance_ohm[*]", "friction.mu_max"]
#: steps on each wheel and body direction, 0.15 s each, then 0.3 s at rest
MANOEUVRE = ["--patterns", "step", "--duration-s", "1.8", "--stop-s", "0.3"]


@pytest.fixture(autouse=True)
def no_bus_left_open() -> Iterator[None]:
    with leak_check.nothing_left_open(("omnid-can-rx",), join_s=0.5):
        yield


def excite(log: Path, sets: Sequence[str] = (), files: Sequence[Path] = ()) -> None:
    """Start the daemon (lockstep, virtual bus) with ``sets`` or config ``files``, record the
    manoeuvre into ``log``."""
    ch = f"trip-{uuid.uuid4().hex[:8]}"
    if files:
        base = ['bus.interface="virtual"', f'bus.channel="{ch}"', "daemon.lockstep=true"]
        cfg = load_config(preset=None, files=list(files), env={}, sets=base)
        setup = setup_from_config(cfg)
    else:
        setup = make_setup(ch, ["daemon.lockstep=true", *sets])
    with RunningDaemon(setup):
        argv = ["excite", "--interface", "virtual", "--channel", ch, "--lockstep", *MANOEUVRE]
        assert main([*argv, "--log", str(log)]) == 0


def windowed(log: Path) -> dict[str, np.ndarray]:
    """Each wheel's Feedback fields (literal layout of omnid.dbc's MCn_Feedback: encoder
    count, rpm, mA) as means of 10 consecutive frames (10 ms), labelled as identify's report."""
    frames = [m for m in can.io.CanutilsLogReader(log) if m.arbitration_id in FEEDBACK_IDS]
    out = {}
    for wheel, can_id in enumerate(FEEDBACK_IDS, start=1):
        rows = [struct.unpack_from("<ihh", bytes(m.data)) for m in frames
                if m.arbitration_id == can_id]  # fmt: skip
        values = np.array(rows, dtype=float)[: len(rows) // 10 * 10]
        means = values.reshape(-1, 10, 3).mean(axis=1)
        out[f"counts wheel {wheel}"] = means[:, 0]
        out[f"speed wheel {wheel}"] = means[:, 1]
        out[f"current wheel {wheel}"] = means[:, 2] / 1000.0
    return out


def rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)))


@pytest.fixture(scope="module")
def trip(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    folder = tmp_path_factory.mktemp("trip")
    recorded, replayed, preset = folder / "robot.log", folder / "fitted.log", folder / "preset.log"
    excite(recorded, PLANTED)
    config: Config = load_config(preset=None, files=[], env={})
    ident = identify([recorded], config, keys=KEYS)
    out = folder / "fit"
    write_outputs(ident, out, draw=False)
    excite(replayed, files=[out / FITTED])
    excite(preset)
    logs = {p.stem: windowed(p) for p in (recorded, replayed, preset)}
    reported = ident.runs[0].signals.rms_errors(ident.runs[0].trace([ident.fitted]))
    return {"ident": ident, "logs": logs, "reported": reported, "out": out}


def test_the_fit_recovers_the_planted_robot(trip) -> None:
    values = trip["ident"].result.values
    for n, true in zip((1, 2, 3), (0.36, 0.42, 0.48), strict=True):
        assert values[f"motor.resistance_ohm[{n}]"] == pytest.approx(true, rel=0.05)
    assert values["friction.mu_max"] == pytest.approx(0.35, rel=0.05)


def test_the_fitted_daemon_reproduces_the_log_within_the_reported_error(trip) -> None:
    logs, reported = trip["logs"], trip["reported"]
    robot, fitted, preset = (logs[k] for k in ("robot", "fitted", "preset"))
    assert len(robot) == 9
    off_fit, off_preset = {}, {}
    for label, measured in robot.items():
        assert fitted[label].shape == measured.shape == (210,), label  # lockstep: same frames
        off_fit[label] = rms(fitted[label], measured)
        off_preset[label] = rms(preset[label], measured)
        # the daemon differs from the log as identify's replay of the fit does (the replay's
        # speed carries its own floor against the firmware's reported speed), plus one
        # frame field's quantisation (1 count, 1 rpm, 1 mA)
        floor = {"speed": 1.0, "current": 0.001, "counts": 1.0}
        assert off_fit[label] <= 1.5 * reported[label] + floor[label.split()[0]], (
            label, off_fit[label], reported[label])  # fmt: skip
        if not label.startswith("speed"):  # and it is no smaller: the report is honest
            assert off_fit[label] >= 0.5 * reported[label] - floor[label.split()[0]], label
    # and the fit is what moved the daemon: the preset's is 19 to 540 times further (measured)
    closer = {k: off_preset[k] / off_fit[k] for k in robot}
    assert min(closer.values()) > 10, closer


def test_fitted_toml_alone_configures_the_daemon(trip) -> None:
    cfg = load_config(preset=None, files=[trip["out"] / FITTED], env={})
    assert cfg.source("friction.mu_max").startswith("file:")
    assert cfg.value("friction.mu_max") == pytest.approx(
        trip["ident"].result.values["friction.mu_max"], rel=1e-6
    )
